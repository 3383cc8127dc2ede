// Road-to-body frequency responses (convention 12) and the helper itself.
#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "qcar/config/load.h"
#include "qcar/controller/frequency_response.h"
#include "qcar/controller/pole_assignment.h"
#include "qcar/plant/linear_model.h"

namespace {

using qcar::controller::gain_peak;

TEST(FrequencyResponse, SecondOrderPeakIsFound) {
  // H = wn^2 / (s^2 + 2 zeta wn s + wn^2): peak 1 / (2 zeta sqrt(1 - zeta^2)) at wn sqrt(1 - 2 zeta^2).
  const double wn = 2 * std::numbers::pi * 3.0, zeta = 0.1;
  auto H = [&](double f) {
    const std::complex<double> s{0, 2 * std::numbers::pi * f};
    return wn * wn / (s * s + 2 * zeta * wn * s + wn * wn);
  };
  const auto pk = gain_peak(H, 0.1, 20.0);
  EXPECT_NEAR(pk.gain, 1 / (2 * zeta * std::sqrt(1 - zeta * zeta)), 1e-9);
  EXPECT_NEAR(pk.f_hz, 3.0 * std::sqrt(1 - 2 * zeta * zeta), 1e-5);
  const auto fr = qcar::controller::frequency_response(H, 0.1, 20.0, 50);
  ASSERT_EQ(fr.size(), 50u);
  EXPECT_NEAR(fr.front().f_hz, 0.1, 1e-12);
  EXPECT_NEAR(fr.back().f_hz, 20.0, 1e-9);
  EXPECT_NEAR(fr.front().gain, std::abs(H(0.1)), 1e-15);
  EXPECT_NEAR(fr.front().phase_rad, std::arg(H(0.1)), 1e-15);
  EXPECT_THROW(gain_peak(H, 1.0, 0.5), std::invalid_argument);
}

TEST(FrequencyResponse, ActiveOpenLoopAtLowFrequencyFollowsTheRoad) {
  const auto m = qcar::plant::active_linear_model(qcar::config::reference_params());
  // Without the valve the leaking actuator is a damper: at very low
  // frequency the body follows the road (|Xb/Xr| -> 1).
  const auto h = qcar::controller::body_transfer_active(m, {0, 0, 0, 0, 0}, 1e-4);
  EXPECT_NEAR(std::abs(h), 1.0, 1e-3);
}

TEST(FrequencyResponse, Convention12RoadToBodyGains) {
  const auto table = qcar::config::reference_params();
  const auto nominal = qcar::plant::active_linear_model(table);  // the nominal (table) plant
  const auto paper_gains =
      qcar::controller::design_pole_assignment(
          qcar::config::apply_preset(table, qcar::config::Preset::PaperDesign)).K;
  const auto table_gains = qcar::controller::design_pole_assignment(table).K;

  // Default gains (designed on [paper_design]) on the nominal plant: |Xb/Xr| <= ~1.02.
  const auto pd = gain_peak([&](double f) { return qcar::controller::body_transfer_active(nominal, paper_gains, f); },
                            0.1, 20.0);
  EXPECT_LE(pd.gain, 1.025) << "at " << pd.f_hz << " Hz";
  EXPECT_GT(pd.gain, 0.98);

  // The table-set design: the same poles, yet a peak of ~9.8 near 1.5 Hz.
  const auto td = gain_peak([&](double f) { return qcar::controller::body_transfer_active(nominal, table_gains, f); },
                            0.1, 20.0);
  EXPECT_NEAR(td.gain, 9.8, 0.3);
  EXPECT_NEAR(td.f_hz, 1.5, 0.15);

  // The passive rig: 10.6 at 1.7 Hz.
  const auto pm = qcar::plant::passive_linear_model(table);
  const auto ps = gain_peak([&](double f) { return qcar::controller::body_transfer_passive(pm, f); }, 0.1, 20.0);
  EXPECT_NEAR(ps.gain, 10.6, 0.3);
  EXPECT_NEAR(ps.f_hz, 1.7, 0.15);
}

}  // namespace
