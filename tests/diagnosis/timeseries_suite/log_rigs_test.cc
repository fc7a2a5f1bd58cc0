// The suite's logs are what its physics says: a linear rig's steady-state log, transformed by a
// plain DFT sum at the excited lines, is the drive's analytic response times the effect's
// factor (written here from the formulas, not from the simulator); friction only brakes.
#include "log_rigs.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <functional>

namespace timeseries_suite {
namespace {

using Complex = std::complex<double>;

Excitation TestExcitation() {
  Excitation x;
  x.period = 400;
  x.periods = 3;
  for (int k = 1; k <= 39; k += 2) {
    x.lines.push_back(k);
    x.phases.push_back(0.37 * k * k);
  }
  double peak = 0.0;
  for (int n = 0; n < x.period; ++n) peak = std::max(peak, std::abs(x.At(n * x.sample_time, 1.0)));
  x.peak = peak;  // samples within +-1 V
  return x;
}

LogRig TestRig(const std::string& label) {
  LogRig rig;
  rig.label = label;
  rig.nominal.velocity_output = rig.plant.velocity_output = true;
  rig.plant.R = 1.2;
  rig.plant.L = 1.5e-3;
  rig.plant.KT = rig.plant.Ke = 0.05;
  rig.plant.J = 1e-4;
  rig.plant.b = 2e-5;
  return rig;
}

Complex Drive(const physical_suite::DcDrive& d, double w) {
  const Complex s(0.0, w);
  return d.KT / ((d.L * s + d.R) * (d.J * s + d.b) + d.KT * d.Ke);
}

// Y/U at line k over the last period (a plain DFT sum).
Complex LineRatio(const Log& log, const Excitation& x, int k) {
  Complex u = 0.0, y = 0.0;
  const Eigen::Index first = log.u.size() - x.period;
  for (int n = 0; n < x.period; ++n) {
    const Complex w = std::polar(1.0, -2.0 * M_PI * k * n / x.period);
    u += log.u[first + n] * w;
    y += log.y[first + n] * w;
  }
  return y / u;
}

void ExpectResponse(const LogRig& rig, const std::function<Complex(double)>& truth) {
  const Excitation x = TestExcitation();
  const Log log = SimulateLog(rig, x, 1.0, 16, 1);
  for (int k : x.lines) {
    const double w = 2.0 * M_PI * k / (x.period * x.sample_time);
    const Complex h = truth(w);
    EXPECT_LT(std::abs(LineRatio(log, x, k) - h), 2e-3 * std::abs(h)) << "line " << k;
  }
}

TEST(TimeseriesSuiteRig, ADelayedDriveIsTheDriveTimesItsPhase) {
  LogRig rig = TestRig("delay");
  rig.delay = 0.004;
  ExpectResponse(rig, [&](double w) { return Drive(rig.plant, w) * std::polar(1.0, -w * rig.delay); });
}

TEST(TimeseriesSuiteRig, ALaggingDriveIsTheDriveThroughAFirstOrderLag) {
  LogRig rig = TestRig("actuator_lag");
  rig.lag = 0.003;
  ExpectResponse(rig, [&](double w) { return Drive(rig.plant, w) / Complex(1.0, w * rig.lag); });
}

TEST(TimeseriesSuiteRig, AShaftBetweenMotorAndSensedLoadIsTheTwoMassResponse) {
  LogRig rig = TestRig("resonance");
  rig.motor_fraction = 0.4;
  rig.mode = 200.0;
  rig.shaft_damping = 0.05;
  rig.sensor_on_motor = false;
  const physical_suite::DcDrive& d = rig.plant;
  const double jm = 0.4 * d.J, jl = d.J - jm, bm = 0.4 * d.b, bl = d.b - bm;
  const double red = jm * jl / d.J, k = 200.0 * 200.0 * red, c = 2.0 * 0.05 * std::sqrt(k * red);
  ExpectResponse(rig, [&](double w) {
    // Motor: (jm s + bm + c s' ) wm - (c + k/s) wl = KT i; load: (jl s + bl + c + k/s) wl = (c + k/s) wm;
    // circuit: (L s + R) i = u - Ke wm.
    const Complex s(0.0, w), shaft = c + k / s;
    const Complex load = jl * s + bl + shaft;               // wl = shaft wm / load
    const Complex motor = jm * s + bm + shaft - shaft * shaft / load;  // motor = KT i / wm
    const Complex wm = d.KT / (motor * (d.L * s + d.R) + d.KT * d.Ke);
    return wm * shaft / load;
  });
}

TEST(TimeseriesSuiteRig, StictionHoldsTheDriveWhileTheTorqueStaysBelowIt) {
  LogRig rig = TestRig("coulomb_friction");
  rig.coulomb = 0.5 * rig.plant.KT / rig.plant.R;  // half the stall torque of the 1 V peak
  rig.stiction = 2.0 * rig.plant.KT / rig.plant.R;  // above the stall torque of any 1 V sample
  rig.stribeck_velocity = 1.0;
  const Log log = SimulateLog(rig, TestExcitation(), 1.0, 16, 1);
  EXPECT_LT(log.y.cwiseAbs().maxCoeff(), 1e-12);  // stuck (rounding only)
  rig.stiction = 0.6 * rig.plant.KT / rig.plant.R;
  const Log moving = SimulateLog(rig, TestExcitation(), 1.0, 16, 1);
  LogRig free = rig;
  free.label = "none";
  const Log linear = SimulateLog(free, TestExcitation(), 1.0, 16, 1);
  EXPECT_GT(moving.y.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_LT(moving.y.squaredNorm(), 0.8 * linear.y.squaredNorm());
}

}  // namespace
}  // namespace timeseries_suite
