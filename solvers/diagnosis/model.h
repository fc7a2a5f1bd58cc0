// Internal: the measured data as the fits see them, a model made of terms on the nominal, and
// the Ceres fit of such a model on one fold of the data.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <functional>
#include <vector>

#include "diagnosis/terms.h"

namespace rdesign::diagnosis::internal {

// One measurement the fits use: the medoid of one amplitude group at one frequency.
struct Point {
  int frequency = 0;
  int group = 0;
};

// The data of one diagnosis, immutable once prepared (shared by concurrent fits).
struct Dataset {
  const NominalModel* nominal = nullptr;
  int rows = 0;
  int cols = 0;
  std::vector<double> omega;
  std::vector<double> group_amplitude;                  // NaN: not stated
  // Per frequency: the nominal as the data see it (the closed loop for closed-loop data) and
  // its model set, and the plant the terms act on.
  std::vector<Eigen::MatrixXcd> nominal_response;
  std::vector<Eigen::MatrixXd> allowance;
  std::vector<Eigen::MatrixXcd> plant_response;
  // The drives' impedance at zero frequency (inputs <= outputs; describing_functions.h).
  DrivesAtRest drives_at_rest;
  // Closed-loop data: the controller per frequency (empty: the data are the plant's).
  std::vector<Eigen::MatrixXcd> controller;
  std::vector<std::vector<Eigen::MatrixXcd>> measured;  // [group][frequency], the medoid
  std::vector<std::vector<Eigen::MatrixXd>> noise;      // [group][frequency], sigma per component
  double min_snr = 3.0;
  double huber_scale_sigma = 3.0;
  double excess_scale = 36.0;  // C of the Cauchy loss of Score::excess
};

// 1 / (j omega) for an output that measures its drive's velocity, 1 otherwise: what turns the
// output into the drive's position, which friction and gears are written in.
inline std::complex<double> ToPosition(const Dataset& data, int output, double omega) {
  return data.nominal != nullptr && data.nominal->VelocityOutput(output)
             ? std::complex<double>(0.0, -1.0 / omega)
             : std::complex<double>(1.0, 0.0);
}

// The distance of a model value from a measurement beyond the model set and the noise floor,
// as a residual vector in noise units (2 components): the part of H - M outside the allowance;
// at a measurement below min_snr noise sigmas, only a model above it (magnitudes) counts.
// This is the gap measure (what the model set cannot explain).
void ExcessResidual(cd measured, cd model, double allowance, double noise, double min_snr,
                    double* residual);

// The residual the fits and the cross-validation use: H - M over the noise widened by the
// model set, sqrt(sigma^2 + (allowance / 2)^2), so that a deviation the model set allows costs
// little but a closer model still fits better (a dead zone would make effects that both stay
// inside the set indistinguishable); the same noise-floor rule as ExcessResidual.
void FitResidual(cd measured, cd model, double allowance, double noise, double min_snr,
                 double* residual);

// Reference -> output of the unity-feedback loop around `plant`: P C (I + P C)^-1, computed as
// (I + P C)^-1 P C (the two commute). Not finite when I + P C is singular.
SmallMatrix ClosedLoop(const SmallMatrix& plant, const Eigen::MatrixXcd& controller);

// Nominal x terms; parameters are the terms' internal coordinates one after another.
class Model {
 public:
  Model(const Dataset* data, std::vector<TermPtr> terms);
  const std::vector<TermPtr>& terms() const { return terms_; }
  int num_parameters() const { return num_parameters_; }
  int offset(size_t term) const { return offsets_[term]; }
  // The model at each point; false when it is not finite somewhere.
  bool Evaluate(const double* theta, const std::vector<Point>& points,
                std::vector<SmallMatrix>* out) const;
  // The same, handed to `visit(k, value)` point by point without storing them; stops with false
  // at the first value that is not finite.
  using PointVisitor = std::function<void(size_t, const SmallMatrix&)>;
  bool ForEachPoint(const double* theta, const std::vector<Point>& points,
                    const PointVisitor& visit) const;
  // The model at any frequency, as the data see it (through the loop for closed-loop data),
  // from the nominal's own functions and `varied` (VariedPlant(theta)); amplitude NaN: linear.
  // Not finite where it is not.
  Eigen::MatrixXcd ResponseAt(const double* theta, const PlantResponse& varied, double omega,
                              double amplitude) const;
  PlantResponse VariedPlant(const double* theta) const;  // empty when no kPlant term

 private:
  // `controller`: close the unity-feedback loop around the plant with the effects (null: the
  // data are the plant's).
  SmallMatrix Compose(const double* theta, const SmallMatrix& plant, double omega,
                      double amplitude, const Eigen::MatrixXcd* controller) const;
  bool NeedsVariedPlant() const;
  const Dataset* data_;
  std::vector<TermPtr> terms_;
  std::vector<int> offsets_;
  int num_parameters_ = 0;
};

// Where `terms` hold friction or backlash: per amplitude group and frequency, `tolerance` times
// the size of what their first-harmonic models add to the rest of the model with `theta`
// (empty otherwise). Within it, what a model leaves is the describing functions' own error.
std::vector<std::vector<Eigen::MatrixXd>> FirstHarmonicMargin(const Dataset& data,
                                                              const std::vector<TermPtr>& terms,
                                                              const std::vector<double>& theta,
                                                              double tolerance);

// A model with its parameters as a response at any frequency and amplitude, valid after the
// diagnosis' data are gone (it holds a copy of the nominal).
ModelResponse MakeModelResponse(const Dataset& data, std::vector<TermPtr> terms,
                                std::vector<double> theta);

struct FitSettings {
  int max_iterations = 60;
  int threads = 1;
};

struct FitOutcome {
  std::vector<double> theta;                               // every parameter
  double chi2 = std::numeric_limits<double>::infinity();  // robust chi^2 on the fitted points
  int residuals = 0;
  int iterations = 0;
  bool converged = false;
  Eigen::MatrixXd covariance;  // of the free parameters, in internal coordinates
  bool success = false;        // a finite optimum was found (the nominal alone: always)
  bool ok() const { return success; }
};

// Fits the parameters marked free (others stay at `theta`) on `points`, from `theta`; robust
// (Huber per point) chi^2 of the excess residuals. Covariance: the sandwich (J^T J)^-1 J^T C J
// (J^T J)^-1 at the optimum, C with the model set's share correlated over frequency (model.cc),
// scaled by max(1, reduced chi^2).
FitOutcome Fit(const Model& model, const Dataset& data, const std::vector<Point>& points,
               std::vector<double> theta, const std::vector<bool>& free,
               const FitSettings& settings);

// Scores of `model` at `theta` on `points`: the fit's objective (robust chi^2 of FitResidual),
// the gap beyond the model set (ExcessResidual) under a Cauchy loss, C ln(1 + s / C) per point
// with C = (2 x the gap threshold)^2 (what the search's cross-validation asks an effect to
// shrink: quadratic within a few sigma, logarithmic beyond, so that a few unpredictable points,
// a sharp peak between grid frequencies or a wild repeat, cannot hide what the model gets
// right, while a gap of hundreds of sigma that an effect cuts tenfold still counts (a loss
// bounded at C would charge such a point C before and after), and the plain sum of squared fit
// residuals.
struct Score {
  double robust = 0.0;
  double excess = 0.0;
  double squared = 0.0;
  int residuals = 0;
};
Score Evaluate(const Model& model, const Dataset& data, const std::vector<Point>& points,
               const std::vector<double>& theta);

}  // namespace rdesign::diagnosis::internal
