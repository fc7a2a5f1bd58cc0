#include "diagnosis/model.h"

#include <ceres/ceres.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace rdesign::diagnosis::internal {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Huber on the squared norm s of one point's residual vector: s below c^2, 2 c sqrt(s) - c^2
// above. Scaling the residual by sqrt(rho(s) / s) makes the sum of squares the robust cost,
// so one residual block over all points can be robust per point.
double HuberScale(double squared_norm, double c) {
  if (squared_norm <= c * c || squared_norm <= 0.0) return 1.0;
  const double norm = std::sqrt(squared_norm);
  return std::sqrt((2.0 * c * norm - c * c) / squared_norm);
}

// The Huber scale of one point from its unscaled residuals (2 per channel).
double PointHuberScale(const double* residuals, const Dataset& data) {
  const int per_point = 2 * data.rows * data.cols;
  const double c = data.huber_scale_sigma * std::sqrt(static_cast<double>(data.rows * data.cols));
  double squared = 0.0;
  for (int i = 0; i < per_point; ++i) squared += residuals[i] * residuals[i];
  return HuberScale(squared, c);
}

// The noise a fit residual is divided by: sigma widened by the model set, as if the allowance
// were noise of standard deviation allowance / 2 (FitResidual).
double WidenedNoise(double noise, double allowance) {
  return std::sqrt(noise * noise + 0.25 * allowance * allowance);
}

// Residuals of every point (2 per channel), Huber-scaled per point when `robust`.
bool PointResiduals(const Model& model, const Dataset& data, const std::vector<Point>& points,
                    const double* theta, bool robust, double* residuals) {
  const int per_point = 2 * data.rows * data.cols;
  return model.ForEachPoint(theta, points, [&](size_t k, const SmallMatrix& value) {
    const Point& p = points[k];
    double* r = residuals + k * per_point;
    int q = 0;
    for (int row = 0; row < data.rows; ++row) {
      for (int col = 0; col < data.cols; ++col, q += 2) {
        FitResidual(data.measured[p.group][p.frequency](row, col), value(row, col),
                    data.allowance[p.frequency](row, col),
                    data.noise[p.group][p.frequency](row, col), data.min_snr, r + q);
      }
    }
    if (!robust) return;
    const double scale = PointHuberScale(r, data);
    for (int i = 0; i < per_point; ++i) r[i] *= scale;
  });
}

// The fit's residual block: every point at once (a kPlant term is rebuilt once per parameter
// vector, not once per frequency), only the free parameters exposed to Ceres.
struct FreeParameterResiduals {
  const Model* model;
  const Dataset* data;
  const std::vector<Point>* points;
  std::vector<double> fixed;
  std::vector<int> free_index;

  bool operator()(double const* const* parameters, double* residuals) const {
    std::vector<double> theta = fixed;
    for (size_t k = 0; k < free_index.size(); ++k) theta[free_index[k]] = parameters[0][k];
    if (!PointResiduals(*model, *data, *points, theta.data(), true, residuals)) return false;
    const int n = static_cast<int>(points->size()) * 2 * data->rows * data->cols;
    for (int i = 0; i < n; ++i) {
      if (!std::isfinite(residuals[i])) return false;
    }
    return true;
  }
};

Eigen::MatrixXd Dense(const ceres::CRSMatrix& m) {
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(m.num_rows, m.num_cols);
  for (int row = 0; row < m.num_rows; ++row) {
    for (int i = m.rows[row]; i < m.rows[row + 1]; ++i) out(row, m.cols[i]) = m.values[i];
  }
  return out;
}

}  // namespace

void ExcessResidual(cd measured, cd model, double allowance, double noise, double min_snr,
                    double* residual) {
  const double magnitude = Magnitude(measured);
  if (magnitude < min_snr * noise) {
    residual[0] = std::max(0.0, Magnitude(model) - magnitude - allowance) / noise;
    residual[1] = 0.0;
    return;
  }
  const cd d = measured - model;
  const double distance = Magnitude(d);
  const double kept = distance > allowance ? 1.0 - allowance / distance : 0.0;
  residual[0] = d.real() * kept / noise;
  residual[1] = d.imag() * kept / noise;
}

void FitResidual(cd measured, cd model, double allowance, double noise, double min_snr,
                 double* residual) {
  const double magnitude = Magnitude(measured);
  const double widened = WidenedNoise(noise, allowance);
  if (magnitude < min_snr * noise) {
    residual[0] = std::max(0.0, Magnitude(model) - magnitude) / widened;
    residual[1] = 0.0;
    return;
  }
  const cd d = (measured - model) / widened;
  residual[0] = d.real();
  residual[1] = d.imag();
}

Model::Model(const Dataset* data, std::vector<TermPtr> terms)
    : data_(data), terms_(std::move(terms)) {
  for (const auto& t : terms_) {
    offsets_.push_back(num_parameters_);
    num_parameters_ += t->num_parameters();
  }
}

SmallMatrix ClosedLoop(const SmallMatrix& plant, const Eigen::MatrixXcd& controller) {
  const SmallMatrix loop = plant * controller;
  const SmallMatrix return_difference = SmallMatrix::Identity(loop.rows(), loop.cols()) + loop;
  Eigen::PartialPivLU<
      Eigen::Matrix<cd, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxChannels, kMaxChannels>>
      lu(return_difference);
  if (!(std::abs(lu.determinant()) > 0.0)) {
    return SmallMatrix::Constant(loop.rows(), loop.cols(), cd(kNaN, kNaN));
  }
  return lu.solve(loop);
}

SmallMatrix Model::Compose(const double* theta, const SmallMatrix& plant, double omega,
                           double amplitude, const Eigen::MatrixXcd* controller) const {
  Composition c(data_->rows, data_->cols);
  for (size_t k = 0; k < terms_.size(); ++k) terms_[k]->Apply(theta + offsets_[k], omega, &c);
  SmallMatrix p = plant;
  const AmplitudeDependence* n = c.nonlinear();
  // Friction and gears act on positions: velocity outputs are integrated for them and back.
  const bool to_position = ((n != nullptr && std::isfinite(amplitude)) || c.splits()) &&
                           !data_->nominal->velocity_outputs.empty();
  for (int i = 0; to_position && i < data_->rows; ++i) p.row(i) *= ToPosition(*data_, i, omega);
  if (n != nullptr && std::isfinite(amplitude)) {
    SmallMatrix driven = p;
    for (int j = 0; j < data_->cols; ++j) {
      const double a = amplitude * Magnitude(c.input_factor(j));
      driven.col(j) *= BacklashDescribingFunction(a, n->play(j));
    }
    for (int j = 0; j < data_->cols; ++j) {
      const double a = amplitude * Magnitude(c.input_factor(j));
      p.col(j) = FrictionColumn(driven, j, a, omega, n->friction);
    }
  }
  if (c.splits()) {
    SmallReals amplitudes(data_->cols);
    for (int j = 0; j < data_->cols; ++j) amplitudes(j) = amplitude * Magnitude(c.input_factor(j));
    p = SplitDrivesResponse(p, amplitudes, omega, *c.splits(), data_->drives_at_rest);
  }
  for (int i = 0; to_position && i < data_->rows; ++i) p.row(i) /= ToPosition(*data_, i, omega);
  for (int j = 0; j < data_->cols; ++j) p.col(j) *= c.input_factor(j);
  for (int i = 0; i < data_->rows; ++i) p.row(i) *= c.output_factor(i);
  if (c.channel_factor()) p = p.cwiseProduct(*c.channel_factor());
  if (c.output_mix()) p = *c.output_mix() * p;
  if (c.input_mix()) p = p * *c.input_mix();
  if (controller == nullptr) return p;
  return ClosedLoop(p, *controller);
}

PlantResponse Model::VariedPlant(const double* theta) const {
  PlantResponse varied;
  for (size_t k = 0; k < terms_.size(); ++k) {
    PlantResponse prepared = terms_[k]->PreparePlant(theta + offsets_[k]);
    if (prepared) varied = std::move(prepared);
  }
  return varied;
}

bool Model::NeedsVariedPlant() const {
  return std::any_of(terms_.begin(), terms_.end(),
                     [](const TermPtr& t) { return t->location().side == Side::kPlant; });
}

Eigen::MatrixXcd Model::ResponseAt(const double* theta, const PlantResponse& varied, double omega,
                                   double amplitude) const {
  if (NeedsVariedPlant() && !varied) {
    return Eigen::MatrixXcd::Constant(data_->rows, data_->cols, cd(kNaN, kNaN));
  }
  const SmallMatrix plant(varied ? varied(omega) : data_->nominal->response(omega));
  if (!data_->nominal->loop) return Compose(theta, plant, omega, amplitude, nullptr);
  const Eigen::MatrixXcd controller = data_->nominal->loop->controller(omega);
  return Compose(theta, plant, omega, amplitude, &controller);
}

std::vector<std::vector<Eigen::MatrixXd>> FirstHarmonicMargin(const Dataset& data,
                                                              const std::vector<TermPtr>& terms,
                                                              const std::vector<double>& theta,
                                                              double tolerance) {
  const bool nonlinear = std::any_of(terms.begin(), terms.end(), [](const TermPtr& t) {
    return IsAmplitudeDependent(t->effect());
  });
  if (!nonlinear || !(tolerance > 0.0)) return {};
  const Model model(&data, terms);
  const PlantResponse varied = model.VariedPlant(theta.data());
  std::vector<std::vector<Eigen::MatrixXd>> margin(data.measured.size());
  for (size_t i = 0; i < data.omega.size(); ++i) {
    const Eigen::MatrixXcd linear = model.ResponseAt(theta.data(), varied, data.omega[i],
                                                     std::numeric_limits<double>::quiet_NaN());
    for (size_t g = 0; g < margin.size(); ++g) {
      const Eigen::MatrixXcd curve =
          model.ResponseAt(theta.data(), varied, data.omega[i], data.group_amplitude[g]);
      // The describing functions' error grows with the effect: mild, it is `tolerance` of it;
      // as large as the linear response itself (a gear past its engagement rattling, a drive
      // that sticks), the first harmonic can lie anywhere between the two models.
      const Eigen::MatrixXd effect = (curve - linear).cwiseAbs();
      const Eigen::MatrixXd relative =
          effect.cwiseQuotient(linear.cwiseAbs().cwiseMax(1e-300)).cwiseMin(1.0);
      Eigen::MatrixXd m = effect.cwiseProduct(
          (tolerance + (1.0 - tolerance) * relative.array()).matrix());
      margin[g].push_back(m.allFinite() ? m : Eigen::MatrixXd::Zero(m.rows(), m.cols()));
    }
  }
  return margin;
}

ModelResponse MakeModelResponse(const Dataset& data, std::vector<TermPtr> terms,
                                std::vector<double> theta) {
  // The diagnosis' Dataset is gone when this is called: a copy of the nominal and a shell of
  // the data (channel counts, the drives at rest) keep the model valid.
  auto nominal = std::make_shared<const NominalModel>(*data.nominal);
  auto shell = std::make_shared<Dataset>();
  shell->nominal = nominal.get();
  shell->rows = data.rows;
  shell->cols = data.cols;
  shell->drives_at_rest = data.drives_at_rest;
  auto model = std::make_shared<const Model>(shell.get(), std::move(terms));
  PlantResponse varied = model->VariedPlant(theta.data());  // built once, not per frequency
  return [nominal, shell, model, theta, varied](double omega, double amplitude) {
    return model->ResponseAt(theta.data(), varied, omega, amplitude);
  };
}

bool Model::Evaluate(const double* theta, const std::vector<Point>& points,
                     std::vector<SmallMatrix>* out) const {
  out->resize(points.size());
  return ForEachPoint(theta, points, [out](size_t k, const SmallMatrix& v) { (*out)[k] = v; });
}

bool Model::ForEachPoint(const double* theta, const std::vector<Point>& points,
                         const PointVisitor& visit) const {
  const PlantResponse varied = VariedPlant(theta);
  if (NeedsVariedPlant() && !varied) return false;
  // Frequencies repeat across amplitude groups: the varied plant is computed once each.
  int last_frequency = -1;
  SmallMatrix plant;
  for (size_t k = 0; k < points.size(); ++k) {
    const Point& p = points[k];
    if (p.frequency != last_frequency) {
      plant = varied ? SmallMatrix(varied(data_->omega[p.frequency]))
                     : SmallMatrix(data_->plant_response[p.frequency]);
      last_frequency = p.frequency;
    }
    const SmallMatrix value =
        Compose(theta, plant, data_->omega[p.frequency], data_->group_amplitude[p.group],
                data_->controller.empty() ? nullptr : &data_->controller[p.frequency]);
    if (!value.allFinite()) return false;
    visit(k, value);
  }
  return true;
}

namespace {

// J^T C J for the fit's whitened residuals, C their errors' covariance. Each residual is H - M
// over w = sqrt(sigma^2 + (allowance / 2)^2), as if the allowance were noise drawn afresh at
// every point; but a nominal off within its stated set (a plant parameter off within its range)
// moves the whole curve, so that share is correlated over frequency: exp(-|ln w_i - ln w_j| /
// ln 10) (about the decade one moving pole or zero reaches), per channel and component, alike
// across amplitude groups (one plant). The noise share stays diagonal. The kernel is Markov
// along sorted log frequency, so each channel's sum runs in one forward pass.
Eigen::MatrixXd ResidualErrorMoment(const Model& model, const Dataset& data,
                                    const std::vector<Point>& points, const double* theta,
                                    const Eigen::MatrixXd& j) {
  const int per_point = 2 * data.rows * data.cols;
  const int k_free = static_cast<int>(j.cols());
  std::vector<double> unscaled(points.size() * per_point);
  Eigen::MatrixXd moment = Eigen::MatrixXd::Zero(k_free, k_free);
  if (!PointResiduals(model, data, points, theta, false, unscaled.data())) return moment;
  std::vector<double> huber(points.size());
  for (size_t k = 0; k < points.size(); ++k) {
    huber[k] = PointHuberScale(unscaled.data() + k * per_point, data);
  }
  std::vector<size_t> order(points.size());
  for (size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return data.omega[points[a].frequency] < data.omega[points[b].frequency];
  });
  // R between each point and the one before it in that order, the same for every channel.
  const double reach = std::log(10.0);
  std::vector<double> decay(order.size(), 0.0);
  for (size_t n = 1; n < order.size(); ++n) {
    decay[n] = std::exp(-std::log(data.omega[points[order[n]].frequency] /
                                  data.omega[points[order[n - 1]].frequency]) /
                        reach);
  }
  for (int row = 0; row < data.rows; ++row) {
    for (int col = 0; col < data.cols; ++col) {
      for (int part = 0; part < 2; ++part) {
        const int offset = 2 * (row * data.cols + col) + part;
        Eigen::VectorXd forward = Eigen::VectorXd::Zero(k_free);
        for (size_t n = 0; n < order.size(); ++n) {
          const Point& p = points[order[n]];
          const double sigma = data.noise[p.group][p.frequency](row, col);
          const double half_allowance = 0.5 * data.allowance[p.frequency](row, col);
          const double widened = WidenedNoise(sigma, data.allowance[p.frequency](row, col));
          const Eigen::VectorXd g = j.row(order[n] * per_point + offset).transpose();
          const double noise_share = huber[order[n]] * sigma / widened;
          moment += noise_share * noise_share * g * g.transpose();
          const Eigen::VectorXd shared = huber[order[n]] * half_allowance / widened * g;
          forward = decay[n] * forward + shared;
          // sum_{m <= n} R_nm s_m s_n^T, both triangles: the diagonal counted once.
          moment += shared * forward.transpose() + forward * shared.transpose() -
                    shared * shared.transpose();
        }
      }
    }
  }
  return moment;
}

}  // namespace

FitOutcome Fit(const Model& model, const Dataset& data, const std::vector<Point>& points,
               std::vector<double> theta, const std::vector<bool>& free,
               const FitSettings& settings) {
  FitOutcome outcome;
  auto* functor = new FreeParameterResiduals{&model, &data, &points, theta, {}};
  for (size_t k = 0; k < free.size(); ++k) {
    if (free[k]) functor->free_index.push_back(static_cast<int>(k));
  }
  const int k_free = static_cast<int>(functor->free_index.size());
  const int n_residuals = static_cast<int>(points.size()) * 2 * data.rows * data.cols;
  std::vector<double> x;
  for (int i : functor->free_index) x.push_back(theta[i]);
  auto* cost =
      new ceres::DynamicNumericDiffCostFunction<FreeParameterResiduals, ceres::FORWARD>(functor);
  cost->AddParameterBlock(k_free);
  cost->SetNumResiduals(n_residuals);
  ceres::Problem problem;
  problem.AddResidualBlock(cost, nullptr, x.data());
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = settings.max_iterations;
  options.logging_type = ceres::SILENT;
  options.num_threads = settings.threads;
  options.function_tolerance = 1e-10;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  if (!std::isfinite(summary.final_cost)) return outcome;
  for (int k = 0; k < k_free; ++k) theta[functor->free_index[k]] = x[k];
  outcome.theta = theta;
  outcome.success = true;
  outcome.chi2 = 2.0 * summary.final_cost;
  outcome.residuals = n_residuals;
  outcome.iterations = static_cast<int>(summary.iterations.size());
  outcome.converged = summary.termination_type == ceres::CONVERGENCE;
  ceres::CRSMatrix jacobian;
  double unused = 0.0;
  problem.Evaluate(ceres::Problem::EvaluateOptions(), &unused, nullptr, nullptr, &jacobian);
  const Eigen::MatrixXd j = Dense(jacobian);
  const double dof = std::max(1, n_residuals - k_free);
  const double reduced = std::max(1.0, outcome.chi2 / dof);
  Eigen::FullPivLU<Eigen::MatrixXd> lu(j.transpose() * j);
  if (lu.isInvertible()) {
    const Eigen::MatrixXd bread = lu.inverse();
    const Eigen::MatrixXd meat = ResidualErrorMoment(model, data, points, theta.data(), j);
    outcome.covariance = reduced * bread * meat * bread;
  } else {
    outcome.covariance = Eigen::MatrixXd::Constant(k_free, k_free, kNaN);
  }
  return outcome;
}

Score Evaluate(const Model& model, const Dataset& data, const std::vector<Point>& points,
               const std::vector<double>& theta) {
  Score score;
  score.residuals = static_cast<int>(points.size()) * 2 * data.rows * data.cols;
  std::vector<SmallMatrix> values;
  if (!model.Evaluate(theta.data(), points, &values)) {
    score.robust = score.excess = score.squared = std::numeric_limits<double>::infinity();
    return score;
  }
  const double c = data.huber_scale_sigma * std::sqrt(static_cast<double>(data.rows * data.cols));
  auto robust = [c](double s) {
    const double scale = HuberScale(s, c);
    return s * scale * scale;
  };
  for (size_t k = 0; k < points.size(); ++k) {
    const Point& p = points[k];
    double fit = 0.0;
    double excess = 0.0;
    for (int row = 0; row < data.rows; ++row) {
      for (int col = 0; col < data.cols; ++col) {
        const cd h = data.measured[p.group][p.frequency](row, col);
        const double a = data.allowance[p.frequency](row, col);
        const double sigma = data.noise[p.group][p.frequency](row, col);
        double r[2];
        FitResidual(h, values[k](row, col), a, sigma, data.min_snr, r);
        fit += r[0] * r[0] + r[1] * r[1];
        ExcessResidual(h, values[k](row, col), a, sigma, data.min_snr, r);
        excess += r[0] * r[0] + r[1] * r[1];
      }
    }
    score.squared += fit;
    score.robust += robust(fit);
    score.excess += data.excess_scale * std::log1p(excess / data.excess_scale);
  }
  return score;
}

}  // namespace rdesign::diagnosis::internal
