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

// -max Re over the poles.
double SigmaOf(const PoleSet& poles);

// The NLP: f(x) and g(x) >= 0, each a constant plus a sum of weighted terms; a term is a smooth
// function of a few variables (the min_gain norm: of every pole variable).
class PoleDesignNlp {
 public:
  // `reference` (a pole set satisfying i-ii) fixes each phase's window.
  PoleDesignNlp(const DesignProblem& problem, PoleLayout layout, const PoleSet& reference,
                double max_modulus, double sigma_lower, double objective_scale);
  const PoleLayout& layout() const { return layout_; }
  int constraints() const { return constraints_; }
  double max_modulus() const { return max_modulus_; }
  double sigma_lower() const { return sigma_lower_; }
  // The Jacobian's nonzeros (row-major, each row's columns ascending).
  const std::vector<int>& jacobian_rows() const { return jacobian_rows_; }
  const std::vector<int>& jacobian_columns() const { return jacobian_columns_; }

  void Evaluate(const double* x, double* objective, double* g) const;
  // The objective's dense gradient and the Jacobian's nonzeros.
  void Derivatives(const double* x, double* gradient, double* jacobian) const;
  // The lower triangle (row-major) of objective_factor * Hess f + sum multipliers_c Hess g_c.
  void LagrangianHessian(const double* x, double objective_factor, const double* multipliers,
                         double* lower) const;

  // Adds `weight` times the squared distance from `poles` in the pole variables (logarithms of
  // decays and frequencies) to the max_margin objective, -log sigma, replacing any earlier
  // anchor: strictly convex, it pins the directions sigma does not depend on
  // (docs/placement.md).
  void SetAnchor(const PoleSet& poles, double weight);

  // x from a pole set (sigma = -max Re) and back.
  std::vector<double> FromPoles(const PoleSet& poles) const;
  PoleSet ToPoles(const double* x) const;

 private:
  static constexpr int kObjectiveRow = -1;
  struct Term {
    enum class Kind {
      kVariable,         // x
      kSquaredDistance,  // (x - parameter)^2
      kPhase,            // arg(j w - lambda) summed over a pole or pair, w = parameter
      kLogModulus,       // log |lambda| of a complex pair
      kSeparation,       // |la - lb|^2 / ((|la|^2 + |lb|^2) / 2)
      kGainNorm,         // ||coefficients||^2 (min_gain)
    };
    Term(Kind kind_, int row_, double weight_, std::vector<int> vars_, double parameter_ = 0.0,
         bool first_complex_ = false)
        : kind(kind_),
          row(row_),
          weight(weight_),
          vars(std::move(vars_)),
          parameter(parameter_),
          first_complex(first_complex_) {}
    Kind kind;
    int row;  // constraint row, or kObjectiveRow
    double weight;
    std::vector<int> vars;  // the variables the term reads, in order
    double parameter = 0.0;
    bool first_complex = false;   // the (first) pole is a complex pair: (log a, log b)
    bool second_complex = false;  // kSeparation: the second pole is a complex pair
    bool conjugate = false;       // kSeparation: against the second's conjugate
    int count = 0;                // vars.size()
    std::vector<int> jacobian_position;  // per var, its index among the Jacobian's nonzeros
  };
  // A representative pole: an upper complex pole (u = log a, v = log b) or a real (v = -1).
  struct Rep {
    int u, v;
    bool complex() const { return v >= 0; }
  };
  static std::vector<int> RepVariables(const Rep& rep);
  void AddTerm(Term term);
  void BuildConstraints(const PoleSet& reference);
  void BuildObjective();
  void BuildJacobianStructure();
  template <typename T>
  T TermValue(const Term& term, const T* y) const;
  template <typename T>
  T GainNorm(const T* poles) const;

  const DesignProblem& problem_;
  PoleLayout layout_;
  double max_modulus_;      // physical, rad/s
  double sigma_lower_;      // physical
  double objective_scale_;  // multiplies the min_gain objective (keeps it O(1))
  std::vector<InterlacingPoint> points_;
  std::vector<Rep> reps_;
  std::vector<Term> terms_;
  std::vector<double> constant_;  // per constraint row
  int constraints_ = 0;
  std::vector<int> jacobian_rows_, jacobian_columns_;
};

// A primal-dual point of the NLP: where a solve ended, to warm-start the next solve of the
// same constraints (x only: a cold start from x).
struct PrimalDual {
  std::vector<double> x, z_lower, z_upper, lambda;
  bool has_duals() const { return !lambda.empty(); }
  static PrimalDual Cold(std::vector<double> x) {
    PrimalDual point;
    point.x = std::move(x);
    return point;
  }
};

// Ipopt adapter: sparse Jacobian, exact dense Hessian of the Lagrangian.
class PoleDesignTnlp : public Ipopt::TNLP {
 public:
  PoleDesignTnlp(const PoleDesignNlp& nlp, PrimalDual start, const RunControl& control,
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

  const std::vector<double>& solution() const { return solution_.x; }
  const PrimalDual& primal_dual_solution() const { return solution_; }
  // The best (lowest objective) point seen that satisfied every constraint to 1e-9; empty if
  // none. Ipopt's iterates stay inside the variable bounds, so this is a genuine design.
  const std::vector<double>& best_feasible() const { return best_x_; }
  int iterations() const { return iterations_; }
  const Status& interrupted() const { return interrupted_; }

 private:
  void EvaluateAt(const double* x);

  const PoleDesignNlp& nlp_;
  PrimalDual start_;
  const RunControl& control_;
  int max_iterations_;
  PrimalDual solution_;
  int iterations_ = 0;
  Status interrupted_;
  // Cache of the last first-derivative evaluation: x, f and its gradient, g and the Jacobian's
  // nonzeros.
  std::vector<double> cached_x_;
  double cached_f_ = 0.0;
  std::vector<double> cached_gradient_, cached_g_, cached_jacobian_;
  std::vector<double> best_x_;
  double best_f_ = std::numeric_limits<double>::infinity();
};

}  // namespace rdesign::placement::internal
