// Internal: the pole-design NLP and its Ipopt TNLP adapter. Not installed, not included by any
// public header (Ipopt and Ceres stay out of the public API).
#pragma once

#include <ceres/jet.h>

#include <limits>
#include <string>
#include <vector>

#include "IpTNLP.hpp"
#include "rdesign/core/run_control.h"
#include "rdesign/placement/design.h"

namespace rdesign::placement::internal {

constexpr int kMaxModes = 10;
constexpr int kMaxVariables = 2 * (kMaxModes + 1) + 2;
// Jets are sized to the problem (2r + 4 variables, design.cc); first derivatives give the
// gradient and Jacobian, nested Jets the exact Hessian of the Lagrangian.

// Variables, the logarithms of quantities divided by `scale`: per pair n, complex: (log a,
// log b) with poles -a +- j b; real: (log c1, log c2) with poles -c1, -c2; then the real
// pole's log c, then log sigma. Logarithms keep poles five decades apart equally well scaled.
struct PoleLayout {
  std::vector<bool> complex_pair;
  double scale = 1.0;
  int pairs() const { return static_cast<int>(complex_pair.size()); }
  int variables() const { return 2 * pairs() + 2; }
  int sigma_index() const { return 2 * pairs() + 1; }
};

// The NLP: f(x) and g(x) >= 0, templated for double, Jet and nested Jet.
class PoleDesignNlp {
 public:
  // `reference` (a pole set satisfying i-ii) fixes each phase's window.
  PoleDesignNlp(const DesignProblem& problem, PoleLayout layout, const PoleSet& reference,
                double max_modulus, double sigma_lower, double objective_scale);
  const PoleLayout& layout() const { return layout_; }
  int constraints() const { return constraints_; }
  double max_modulus() const { return max_modulus_; }
  double sigma_lower() const { return sigma_lower_; }

  template <typename T>
  void Evaluate(const T* x, T* objective, T* g) const;

  // Adds `weight` times the squared distance from `poles` in the pole variables (logarithms of
  // decays and frequencies) to the max_margin objective, -log sigma: strictly convex, it pins
  // the directions sigma does not depend on (docs/placement.md).
  void SetAnchor(const PoleSet& poles, double weight);

  // x from a pole set (sigma = -max Re) and back.
  std::vector<double> FromPoles(const PoleSet& poles) const;
  PoleSet ToPoles(const double* x) const;

 private:
  const DesignProblem& problem_;
  PoleLayout layout_;
  double max_modulus_;      // physical, rad/s
  double sigma_lower_;      // physical
  double objective_scale_;  // multiplies the min_gain objective (keeps it O(1))
  std::vector<InterlacingPoint> points_;
  std::vector<double> phase_base_;  // per point: the start of its window for Theta(w_k)
  int constraints_ = 0;
  // The regularising term's reference point (scaled variables) and weight; empty: none.
  std::vector<double> anchor_;
  double anchor_weight_ = 0.0;
};

// Ipopt adapter: dense Jacobian from Jets, exact dense Hessian from nested Jets.
class PoleDesignTnlp : public Ipopt::TNLP {
 public:
  PoleDesignTnlp(const PoleDesignNlp& nlp, std::vector<double> start, const RunControl& control,
                 int max_iterations);

  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac_g,
                    Ipopt::Index& nnz_h_lag, IndexStyleEnum& index_style) override;
  bool get_bounds_info(Ipopt::Index n, Ipopt::Number* x_l, Ipopt::Number* x_u, Ipopt::Index m,
                       Ipopt::Number* g_l, Ipopt::Number* g_u) override;
  bool get_starting_point(Ipopt::Index n, bool init_x, Ipopt::Number* x, bool init_z,
                          Ipopt::Number* z_L, Ipopt::Number* z_U, Ipopt::Index m, bool init_lambda,
                          Ipopt::Number* lambda) override;
  bool eval_f(Ipopt::Index n, const Ipopt::Number* x, bool new_x,
              Ipopt::Number& obj_value) override;
  bool eval_grad_f(Ipopt::Index n, const Ipopt::Number* x, bool new_x,
                   Ipopt::Number* grad_f) override;
  bool eval_g(Ipopt::Index n, const Ipopt::Number* x, bool new_x, Ipopt::Index m,
              Ipopt::Number* g) override;
  bool eval_jac_g(Ipopt::Index n, const Ipopt::Number* x, bool new_x, Ipopt::Index m,
                  Ipopt::Index nele_jac, Ipopt::Index* iRow, Ipopt::Index* jCol,
                  Ipopt::Number* values) override;
  bool eval_h(Ipopt::Index n, const Ipopt::Number* x, bool new_x, Ipopt::Number obj_factor,
              Ipopt::Index m, const Ipopt::Number* lambda, bool new_lambda, Ipopt::Index nele_hess,
              Ipopt::Index* iRow, Ipopt::Index* jCol, Ipopt::Number* values) override;
  bool intermediate_callback(Ipopt::AlgorithmMode mode, Ipopt::Index iter, Ipopt::Number obj_value,
                             Ipopt::Number inf_pr, Ipopt::Number inf_du, Ipopt::Number mu,
                             Ipopt::Number d_norm, Ipopt::Number regularization_size,
                             Ipopt::Number alpha_du, Ipopt::Number alpha_pr, Ipopt::Index ls_trials,
                             const Ipopt::IpoptData* ip_data,
                             Ipopt::IpoptCalculatedQuantities* ip_cq) override;
  void finalize_solution(Ipopt::SolverReturn status, Ipopt::Index n, const Ipopt::Number* x,
                         const Ipopt::Number* z_L, const Ipopt::Number* z_U, Ipopt::Index m,
                         const Ipopt::Number* g, const Ipopt::Number* lambda,
                         Ipopt::Number obj_value, const Ipopt::IpoptData* ip_data,
                         Ipopt::IpoptCalculatedQuantities* ip_cq) override;

  const std::vector<double>& solution() const { return solution_; }
  // The best (lowest objective) point seen that satisfied every constraint to 1e-9; empty if
  // none. Ipopt's iterates stay inside the variable bounds, so this is a genuine design.
  const std::vector<double>& best_feasible() const { return best_x_; }
  int iterations() const { return iterations_; }
  const Status& interrupted() const { return interrupted_; }

 private:
  void EvaluateJets(const double* x);

  const PoleDesignNlp& nlp_;
  std::vector<double> start_;
  const RunControl& control_;
  int max_iterations_;
  std::vector<double> solution_;
  int iterations_ = 0;
  Status interrupted_;
  // Cache of the last first-derivative evaluation: x, f and its gradient, g and its Jacobian
  // (row-major, m x n).
  std::vector<double> cached_x_;
  double cached_f_ = 0.0;
  std::vector<double> cached_gradient_, cached_g_, cached_jacobian_;
  std::vector<double> best_x_;
  double best_f_ = std::numeric_limits<double>::infinity();
};

}  // namespace rdesign::placement::internal
