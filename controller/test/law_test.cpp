// Control laws: PA arithmetic (eq. 36) and limit, passive law, make_law.
#include <gtest/gtest.h>

#include "qcar/config/load.h"
#include "qcar/controller/law.h"
#include "qcar/controller/pole_assignment.h"

namespace {

using qcar::controller::Measurement;

TEST(PoleAssignmentLaw, ComputesMinusKx) {
  qcar::controller::PoleAssignmentLaw law({-2.0, 3.0, 0.001, 20.0, 200.0}, 10.0);
  Measurement m;
  m.seq = 17;
  m.t = 0.017;
  m.vb = 0.1;
  m.vw = -0.2;
  m.fhyd = 500.0;
  m.xb = 0.010;
  m.xw = 0.004;
  m.xr = 0.001;
  const auto c = law.update(m);
  // x = [0.1, -0.2, 500, 0.006, 0.003]
  const double want = -(-2.0 * 0.1 + 3.0 * -0.2 + 0.001 * 500 + 20.0 * 0.006 + 200.0 * 0.003);
  EXPECT_NEAR(c.ua, want, 1e-15);
  EXPECT_EQ(c.seq, 17u);
  EXPECT_EQ(c.t, 0.017);
  EXPECT_EQ(law.name(), "pa");
}

TEST(PoleAssignmentLaw, LimitsToTheDaRange) {
  qcar::controller::PoleAssignmentLaw law({0, 0, 0, 100.0, 0}, 2.5);
  Measurement m;
  m.xb = 0.5;
  EXPECT_EQ(law.update(m).ua, -2.5);
  m.xb = -0.5;
  EXPECT_EQ(law.update(m).ua, 2.5);
  m.xb = 0.01;
  EXPECT_DOUBLE_EQ(law.update(m).ua, -1.0);
  EXPECT_THROW(qcar::controller::PoleAssignmentLaw({0, 0, 0, 0, 0}, 0.0), std::invalid_argument);
}

TEST(PassiveLaw, CommandsZero) {
  qcar::controller::PassiveLaw law;
  Measurement m;
  m.seq = 3;
  m.vb = 1;
  m.xb = 0.04;
  const auto c = law.update(m);
  EXPECT_EQ(c.ua, 0.0);
  EXPECT_EQ(c.seq, 3u);
  EXPECT_EQ(law.name(), "passive");
}

TEST(MakeLaw, BuildsPaWithTheConvention12GainsAndPassive) {
  const auto p = qcar::config::reference_params();
  auto pa = qcar::controller::make_law("pa", p);
  ASSERT_EQ(pa->name(), "pa");
  const auto* law = dynamic_cast<qcar::controller::PoleAssignmentLaw*>(pa.get());
  ASSERT_NE(law, nullptr);
  EXPECT_EQ(law->gains(), qcar::controller::design_for_law(p).K);
  Measurement m;
  m.xb = 1.0;  // a huge suspension deflection saturates at the voltage limit
  EXPECT_EQ(std::abs(pa->update(m).ua), p.servovalve.voltage_limit);
  EXPECT_EQ(qcar::controller::make_law("passive", p)->name(), "passive");
  EXPECT_THROW(qcar::controller::make_law("lqg", p), std::invalid_argument);
}

}  // namespace
