// A physical rig as a case simulates it: the input chain (controller, amplifiers, drives), the
// core (the electromechanical plant with its nonlinear elements) and the output chain
// (sensors). Measured the way a frequency-response analyser does: one input excited at a
// time with a sine of the stated amplitude, first harmonics of every output.
#pragma once

#include <memory>
#include <optional>
#include <vector>

#include <Eigen/Dense>

#include "chain_effects.h"
#include "electromechanical.h"
#include "nonlinear_elements.h"
#include "time_domain.h"

namespace physical_suite {

struct Rig {
  ElectroMechanical core;
  // Nonlinear elements on the core, each on the direction it acts along (over the dofs that
  // existed when it was attached; later dofs are appended and not part of it).
  struct Element {
    Eigen::VectorXd direction;
    std::shared_ptr<NonlinearElement> element;
  };
  std::vector<Element> elements;
  std::vector<std::shared_ptr<ChainBlock>> input_chain, output_chain;
  DwellOptions dwell;
  // A digital controller generates the excitation (sampled every Ts, zero-order hold, applied
  // t_c after the sample) and samples the outputs: the measured response is the discrete-time
  // one, H_d(e^{jwTs}) = (1/Ts) sum_k H(j nu_k) (1 - e^{-j nu_k Ts}) / (j nu_k) e^{-j nu_k t_c},
  // nu_k = w + 2 pi k / Ts (aliases included). Linear rigs only.
  struct Digital {
    double sample_time = 0.0, computation_delay = 0.0;
    int alias_terms = 40;
  };
  std::optional<Digital> digital;

  bool linear_core() const { return elements.empty(); }
  // H (outputs x inputs) at w: column j is the response to input j alone at `amplitude`.
  std::vector<Eigen::MatrixXcd> Measure(const std::vector<double>& w, double amplitude) const;
  // The continuous-time response of a linear rig (chains included) at any real w.
  Eigen::MatrixXcd LinearResponse(double w) const;
};

}  // namespace physical_suite
