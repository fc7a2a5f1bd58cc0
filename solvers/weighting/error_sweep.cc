// e_i: the worst-case error over the perturbed models and the measured experiments.
//
// A perturbed model's inverse plant needs no division: P_k^-1 = jw A_k(jw) with
// A_k = diag(1/KV_k) Q_k, Q_k = G0_k^-1 the plant's matrix polynomial. So with M_i = jw P0(jw_i)
// computed once per frequency,
//   input inverse multiplicative   X = P_k^-1 (P0 - P_k) = A_k M_i - I,
//   output inverse multiplicative  X = (P0 - P_k) P_k^-1 = M_i A_k - I,
// and the two forms that need P_k itself invert the 2x2 A_k. Everything is fixed-size (2x2
// Eigen types on the stack, no allocation per model), and the models are split into contiguous
// blocks over threads whose envelopes are merged in model order, so the result (values and
// worst_source) is the serial one whatever the thread count.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <thread>

#include "rdesign/weighting/design.h"

namespace rdesign::weighting {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Below this many (model, frequency) pairs per thread a thread costs more than it saves.
constexpr long kMinPairsPerThread = 16384;

// What every model's error at w_i needs from the nominal, computed once.
struct NominalAt {
  double omega = 0.0;
  Eigen::Matrix2cd p0;               // P0(jw)
  Eigen::Matrix2cd jw_p0;            // jw P0(jw) = G0(jw) diag(KV0)
  Eigen::Matrix2cd inverse_over_jw;  // P0(jw)^-1 / (jw) = A_0(jw)
};

// A(s) = diag(1/KV) Q(s): P(jw)^-1 = jw A(jw).
stewart::InverseSpeedPolynomial InverseAnglePolynomial(const stewart::DidoPlant& plant) {
  stewart::InverseSpeedPolynomial a = stewart::InverseSpeedResponse(plant);
  for (int leg = 0; leg < 2; ++leg) {
    const double scale = 1.0 / plant.legs[leg].KV;
    a.q0.row(leg) *= scale;
    a.q1.row(leg) *= scale;
    a.q2.row(leg) *= scale;
  }
  return a;
}

// sigma_max(X)^2 for the two forms that need P_k itself (the 2x2 inverse of A_k).
template <ErrorForm kForm>
double ErrorSquared(const stewart::InverseSpeedPolynomial& model, const NominalAt& n) {
  Eigen::Matrix2cd a_inverse;  // jw P_k
  if (!Inverse2(model.At(n.omega), &a_inverse)) return kInf;
  Eigen::Matrix2cd x;
  if constexpr (kForm == ErrorForm::kInputMultiplicative) {
    x.noalias() = n.inverse_over_jw * a_inverse;
    x -= Eigen::Matrix2cd::Identity();
  } else {
    x = a_inverse / std::complex<double>(0.0, n.omega) - n.p0;
  }
  const double value = SigmaMax2Squared(x);
  return std::isnan(value) ? kInf : value;
}

// jw P0 at every frequency as real columns: the inner loop of the two inverse forms.
struct NominalColumns {
  std::vector<double> w, w2;
  std::vector<double> m[8];  // re, im of entries 00, 01, 10, 11
  explicit NominalColumns(const std::vector<NominalAt>& nominal) {
    for (const NominalAt& n : nominal) {
      w.push_back(n.omega);
      w2.push_back(n.omega * n.omega);
      for (int e = 0; e < 4; ++e) {
        m[2 * e].push_back(n.jw_p0(e / 2, e % 2).real());
        m[2 * e + 1].push_back(n.jw_p0(e / 2, e % 2).imag());
      }
    }
  }
};

// One model's X = A M - I (kOutput: M A - I) at every frequency, written out in real
// arithmetic; a frequency's maximum is replaced only when sigma_max^2 exceeds it, decided
// without the square root (sigma^2 = (s + sqrt(D)) / 2 > E  <=>  D > (2E - s)^2 or 2E < s).
template <bool kOutput>
void SweepInverseForm(const stewart::InverseSpeedPolynomial& a, const NominalColumns& n, int k,
                      double* e2, int* source) {
  const double* m[8];
  for (int e = 0; e < 8; ++e) m[e] = n.m[e].data();
  const size_t count = n.w.size();
  for (size_t i = 0; i < count; ++i) {
    const double w = n.w[i], w2 = n.w2[i];
    double ar[4], ai[4];
    for (int e = 0; e < 4; ++e) {
      ar[e] = a.q0(e / 2, e % 2) - w2 * a.q2(e / 2, e % 2);
      ai[e] = w * a.q1(e / 2, e % 2);
    }
    // Left factor L, right factor R: (A, M) or (M, A).
    double lr[4], li[4], rr[4], ri[4];
    for (int e = 0; e < 4; ++e) {
      lr[e] = kOutput ? m[2 * e][i] : ar[e];
      li[e] = kOutput ? m[2 * e + 1][i] : ai[e];
      rr[e] = kOutput ? ar[e] : m[2 * e][i];
      ri[e] = kOutput ? ai[e] : m[2 * e + 1][i];
    }
    double xr[4], xi[4];
    for (int row = 0; row < 2; ++row) {
      for (int col = 0; col < 2; ++col) {
        const int l0 = 2 * row, l1 = 2 * row + 1, r0 = col, r1 = 2 + col;
        xr[2 * row + col] = lr[l0] * rr[r0] - li[l0] * ri[r0] + lr[l1] * rr[r1] - li[l1] * ri[r1];
        xi[2 * row + col] = lr[l0] * ri[r0] + li[l0] * rr[r0] + lr[l1] * ri[r1] + li[l1] * rr[r1];
      }
    }
    xr[0] -= 1.0;
    xr[3] -= 1.0;
    const double p = xr[0] * xr[0] + xi[0] * xi[0] + xr[1] * xr[1] + xi[1] * xi[1];
    const double q = xr[2] * xr[2] + xi[2] * xi[2] + xr[3] * xr[3] + xi[3] * xi[3];
    // r = x00 conj(x10) + x01 conj(x11)
    const double r_re = xr[0] * xr[2] + xi[0] * xi[2] + xr[1] * xr[3] + xi[1] * xi[3];
    const double r_im = xi[0] * xr[2] - xr[0] * xi[2] + xi[1] * xr[3] - xr[1] * xi[3];
    const double sum = p + q, diff = p - q;
    const double disc = diff * diff + 4.0 * (r_re * r_re + r_im * r_im);
    const double gap = 2.0 * e2[i] - sum;
    if (gap < 0.0 || !(disc <= gap * gap)) {
      const double value = 0.5 * (sum + std::sqrt(disc));
      e2[i] = std::isnan(value) ? kInf : value;
      source[i] = k;
    }
  }
}

// The envelope of models [begin, end) as squared singular values.
struct Block {
  std::vector<double> e2;
  std::vector<int> source;
  Status status;
};

template <ErrorForm kForm>
void SweepBlock(const WeightingRequest& request, const std::vector<NominalAt>& nominal,
                const NominalColumns& columns, int begin, int end, bool report,
                const RunControl& control, std::atomic<bool>* stop, Block* block) {
  const size_t n = nominal.size();
  block->e2.assign(n, -1.0);
  block->source.assign(n, -1);
  const stewart::PerturbationSpec& spec = *request.perturbation;
  for (int k = begin; k < end; ++k) {
    if ((k - begin) % 64 == 0) {
      if (stop->load(std::memory_order_relaxed)) return;
      block->status = control.Check("the perturbed models");
      if (!block->status.ok()) {
        stop->store(true, std::memory_order_relaxed);
        return;
      }
      if (report) control.Report(static_cast<double>(k - begin) / (end - begin), "models");
    }
    const stewart::InverseSpeedPolynomial a =
        InverseAnglePolynomial(stewart::PerturbedPlant(request.plant, spec, k));
    if constexpr (kForm == ErrorForm::kInputInverseMultiplicative ||
                  kForm == ErrorForm::kOutputInverseMultiplicative) {
      SweepInverseForm<kForm == ErrorForm::kOutputInverseMultiplicative>(
          a, columns, k, block->e2.data(), block->source.data());
      continue;
    }
    for (size_t i = 0; i < n; ++i) {
      const double v = ErrorSquared<kForm>(a, nominal[i]);
      if (v > block->e2[i]) {
        block->e2[i] = v;
        block->source[i] = k;
      }
    }
  }
}

int SweepThreads(const WeightingRequest& request, size_t frequencies) {
  const int count = request.perturbation->count;
  if (request.options.threads > 0) return std::min(request.options.threads, count);
  const long cores = std::max(1u, std::thread::hardware_concurrency());
  const long pairs = static_cast<long>(count) * static_cast<long>(frequencies);
  return static_cast<int>(std::min(cores, std::max(1L, pairs / kMinPairsPerThread)));
}

// Models 0 .. count - 1 into `envelope` (source = model index).
Status SweepModels(const WeightingRequest& request, const std::vector<NominalAt>& nominal,
                   const RunControl& control, ErrorEnvelope* envelope) {
  const int count = request.perturbation->count;
  const int threads = SweepThreads(request, nominal.size());
  const NominalColumns columns(nominal);
  std::vector<Block> blocks(static_cast<size_t>(threads));
  std::atomic<bool> stop{false};
  auto run = [&](int t) {
    const int begin = static_cast<int>(static_cast<long>(count) * t / threads);
    const int end = static_cast<int>(static_cast<long>(count) * (t + 1) / threads);
    const bool report = t == 0;
    Block* block = &blocks[static_cast<size_t>(t)];
    switch (request.options.error_form) {
      case ErrorForm::kInputInverseMultiplicative:
        return SweepBlock<ErrorForm::kInputInverseMultiplicative>(
            request, nominal, columns, begin, end, report, control, &stop, block);
      case ErrorForm::kOutputInverseMultiplicative:
        return SweepBlock<ErrorForm::kOutputInverseMultiplicative>(
            request, nominal, columns, begin, end, report, control, &stop, block);
      case ErrorForm::kInputMultiplicative:
        return SweepBlock<ErrorForm::kInputMultiplicative>(request, nominal, columns, begin, end,
                                                           report, control, &stop, block);
      case ErrorForm::kAdditive:
        return SweepBlock<ErrorForm::kAdditive>(request, nominal, columns, begin, end, report,
                                                control, &stop, block);
    }
  };
  std::vector<std::thread> workers;
  for (int t = 1; t < threads; ++t) workers.emplace_back(run, t);
  run(0);  // the calling thread takes the first block (and reports progress)
  for (std::thread& worker : workers) worker.join();
  for (const Block& block : blocks) RDESIGN_RETURN_IF_ERROR(block.status);
  // Merge in model order: the first model reaching the maximum wins, as in one serial pass.
  for (const Block& block : blocks) {
    for (size_t i = 0; i < nominal.size(); ++i) {
      if (block.source[i] >= 0 && (envelope->worst_source[i] < 0 || block.e2[i] > envelope->e[i])) {
        envelope->e[i] = block.e2[i];
        envelope->worst_source[i] = block.source[i];
      }
    }
  }
  for (double& e : envelope->e) e = std::sqrt(e);
  return Status::Ok();
}

Status NonFiniteError(const WeightingRequest& request, const ErrorEnvelope& envelope) {
  const std::vector<double>& w = request.frequencies_rad_s;
  for (size_t i = 0; i < w.size(); ++i) {
    if (std::isfinite(envelope.e[i])) continue;
    const int s = envelope.worst_source[i];
    const int models = request.perturbation ? request.perturbation->count : 0;
    const std::string what =
        s < models ? "perturbed model " + std::to_string(s)
                   : "experiment \"" + request.experiments->experiments[s - models].id + "\"";
    return InvalidArgument(
        s < models ? "perturbation" : "experiments.experiments[" + std::to_string(s - models) + "]",
        "the error of " + what + " is not finite at " + std::to_string(w[i]) +
            " rad/s (the matrix the error form inverts is singular)");
  }
  return Status::Ok();
}

}  // namespace

StatusOr<ErrorEnvelope> ComputeErrorEnvelope(const WeightingRequest& request,
                                             const RunControl& control) {
  const std::vector<double>& w = request.frequencies_rad_s;
  ErrorEnvelope envelope(w.size());
  std::vector<NominalAt> nominal(w.size());
  const stewart::InverseSpeedPolynomial a0 = InverseAnglePolynomial(request.plant);
  for (size_t i = 0; i < w.size(); ++i) {
    nominal[i].omega = w[i];
    nominal[i].p0 = stewart::AngleResponse(request.plant, w[i]);
    nominal[i].jw_p0 = nominal[i].p0 * std::complex<double>(0.0, w[i]);
    nominal[i].inverse_over_jw = a0.At(w[i]);
  }
  if (request.perturbation) {
    RDESIGN_RETURN_IF_ERROR(SweepModels(request, nominal, control, &envelope));
  }
  if (request.experiments) {
    const int first = request.perturbation ? request.perturbation->count : 0;
    const auto& experiments = request.experiments->experiments;
    std::vector<Eigen::Matrix2cd> p0(w.size()), measured(w.size());
    for (size_t i = 0; i < w.size(); ++i) p0[i] = nominal[i].p0;
    for (size_t k = 0; k < experiments.size(); ++k) {
      for (size_t i = 0; i < w.size(); ++i) measured[i] = experiments[k].response[i];
      AccumulateError(p0, measured, request.options.error_form, first + static_cast<int>(k),
                      &envelope);
    }
  }
  RDESIGN_RETURN_IF_ERROR(NonFiniteError(request, envelope));
  return envelope;
}

}  // namespace rdesign::weighting
