// The appendix's design (eqs. 40-54) against the paper's printed numbers,
// Ackermann's formula, eig(A - BK), random controllable pairs and
// uncontrollable ones.
#include <algorithm>
#include <cmath>
#include <complex>
#include <random>
#include <string>

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include "qcar/config/load.h"
#include "qcar/controller/pole_assignment.h"
#include "qcar/plant/linear_model.h"

namespace {

using qcar::controller::PaDesign;
using Mat5 = Eigen::Matrix<double, 5, 5>;
using Vec5 = Eigen::Matrix<double, 5, 1>;
using cd = std::complex<double>;

qcar::config::Params paper_params() {
  return qcar::config::apply_preset(qcar::config::reference_params(), qcar::config::Preset::PaperDesign);
}

// (Not "a" + std::to_string(i): GCC 12 warns falsely, -Wrestrict, PR 105329.)
std::string indexed(const char* name, int i) {
  std::string s(name);
  s += std::to_string(i);
  return s;
}

void expect_rel(double got, double want, double rel, const std::string& what) {
  EXPECT_NEAR(got, want, rel * std::abs(want)) << what;
}

std::array<double, 6> poly_of_eigenvalues(const Mat5& M) {
  const Eigen::EigenSolver<Mat5> es(M, false);
  std::array<cd, 6> c{};
  c[0] = 1.0;
  for (int k = 0; k < 5; ++k) {
    const cd mu = es.eigenvalues()(k);
    for (int i = k + 1; i >= 1; --i) c[i] = c[i - 1] - mu * c[i];
    c[0] = -mu * c[0];
  }
  std::array<double, 6> r{};
  for (int i = 0; i < 6; ++i) r[i] = c[i].real();
  return r;
}

TEST(PaperAppendix, StepIControllability) {
  const PaDesign d = qcar::controller::design_pole_assignment(paper_params());
  EXPECT_TRUE(d.paper_design_set);
  EXPECT_EQ(d.controllability_rank, 5);
  expect_rel(d.controllability_det, -8.5978e23, 0.005, "|Mc|");
  // Mc's columns are B, AB, ..., A^4 B.
  const auto m = qcar::plant::active_linear_model(paper_params());
  EXPECT_EQ(d.Mc.col(0), m.B);
  EXPECT_LT((d.Mc.col(3) - m.A * m.A * m.A * m.B).norm(), 1e-12 * d.Mc.col(3).norm());
}

TEST(PaperAppendix, StepIIOpenLoopPolynomial) {
  const PaDesign d = qcar::controller::design_pole_assignment(paper_params());
  const auto& a = d.open_loop_poly;
  EXPECT_NEAR(a[0], 0.0, 1e-12 * a[1]);  // no s^0 term: Xb - Xw does not feed back in A
  expect_rel(a[1], 10817345.3, 0.001, "a1");
  expect_rel(a[2], 351225.5, 0.001, "a2");
  expect_rel(a[3], 20608.27, 0.001, "a3");
  expect_rel(a[4], 133.38, 0.001, "a4");
  EXPECT_EQ(a[5], 1.0);
}

TEST(PaperAppendix, StepsIVAndVDesiredPolesAndPolynomial) {
  const PaDesign d = qcar::controller::design_pole_assignment(paper_params());
  // Printed to 3 digits: -7.45 +- 6.37j, -74.5 (triple).
  EXPECT_NEAR(d.desired_poles[0].real(), -7.45, 0.005);
  EXPECT_NEAR(d.desired_poles[0].imag(), 6.37, 0.005);
  EXPECT_EQ(d.desired_poles[1], std::conj(d.desired_poles[0]));
  for (int i = 2; i < 5; ++i) {
    EXPECT_NEAR(d.desired_poles[i].real(), -74.5, 0.05);
    EXPECT_EQ(d.desired_poles[i].imag(), 0.0);
  }
  const std::array<double, 5> alpha{3.97e7, 7.76e6, 6.83e5, 2.01e4, 2.38e2};
  for (int i = 0; i < 5; ++i) expect_rel(d.desired_poly[i], alpha[i], 0.005, indexed("alpha", i));
  EXPECT_EQ(d.desired_poly[5], 1.0);
}

TEST(PaperAppendix, StepVIGains) {
  const PaDesign d = qcar::controller::design_pole_assignment(paper_params());
  const std::array<double, 5> K{-2.27, 6.45, 0.0014, 19.8, 230.7};
  const std::array<double, 5> K1{-0.0035, 0.0098, 0.21, 785.33, 2608.34};
  for (int i = 0; i < 5; ++i) {
    if (i == 2) {
      // Printed with 2 significant digits (0.0014 = 0.00135..0.00145): 2 %
      // plus the half unit of the last printed digit, 5e-5.
      EXPECT_NEAR(d.K[i], K[i], 0.02 * K[i] + 5e-5) << "K[2]";
      EXPECT_NEAR(d.K1[i], K1[i], 0.02 * K1[i] + 5e-3) << "K1[2] (0.21: 2 digits)";
    } else {
      expect_rel(d.K[i], K[i], 0.02, indexed("K", i));
      expect_rel(d.K1[i], K1[i], 0.02, indexed("K1 ", i));
    }
  }
}

TEST(PaperAppendix, AckermannAndClosedLoopPolesAgree) {
  const PaDesign d = qcar::controller::design_pole_assignment(paper_params());
  double kmax = 0;
  for (double k : d.K) kmax = std::max(kmax, std::abs(k));
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(d.K_ackermann[i], d.K[i], 1e-8 * kmax) << i;
  // eig(A - BK): the characteristic polynomial is the desired one ...
  const Eigen::Matrix<double, 1, 5> K = Eigen::Map<const Eigen::Matrix<double, 1, 5>>(d.K.data());
  const auto cl = qcar::controller::characteristic_polynomial(d.A - d.B * K);
  for (int i = 0; i < 5; ++i) expect_rel(cl[i], d.desired_poly[i], 1e-9, "closed-loop coefficient");
  // ... and the eigenvalues are the desired poles. The complex pair to 1e-6;
  // the triple pole -10 sigma is a defective eigenvalue (perturbations grow
  // like eps^(1/3)), so each of the three to 1e-4 and their mean to 1e-8.
  for (int i = 0; i < 2; ++i)
    EXPECT_LT(std::abs(d.closed_loop_poles[i] - d.desired_poles[i]), 1e-6 * std::abs(d.desired_poles[i])) << i;
  cd mean = 0;
  for (int i = 2; i < 5; ++i) {
    EXPECT_LT(std::abs(d.closed_loop_poles[i] - d.desired_poles[i]), 1e-4 * std::abs(d.desired_poles[i])) << i;
    mean += d.closed_loop_poles[i] / 3.0;
  }
  EXPECT_LT(std::abs(mean - d.desired_poles[2]), 1e-8 * std::abs(d.desired_poles[2]));
}

TEST(PaperAppendix, TableSetPlacesTheSamePolesWithOtherGains) {
  const PaDesign d = qcar::controller::design_pole_assignment(qcar::config::reference_params());
  EXPECT_FALSE(d.paper_design_set);
  EXPECT_EQ(d.controllability_rank, 5);
  // The table set does not reproduce the appendix (s^4 coefficient 268.48, not 133.38).
  EXPECT_NEAR(d.open_loop_poly[4], 268.48, 0.01);
  for (int i = 0; i < 2; ++i)
    EXPECT_LT(std::abs(d.closed_loop_poles[i] - d.desired_poles[i]), 1e-6 * std::abs(d.desired_poles[i]));
  // Mc spans ~15 decades here: Ackermann must still agree (no rank-threshold solve).
  double kmax = 0;
  for (double k : d.K) kmax = std::max(kmax, std::abs(k));
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(d.K_ackermann[i], d.K[i], 1e-8 * kmax) << i;
  const Eigen::Matrix<double, 1, 5> K = Eigen::Map<const Eigen::Matrix<double, 1, 5>>(d.K.data());
  const auto cl = qcar::controller::characteristic_polynomial(d.A - d.B * K);
  for (int i = 0; i < 5; ++i) expect_rel(cl[i], d.desired_poly[i], 1e-9, "closed-loop coefficient");
}

TEST(CharacteristicPolynomial, MatchesEigenvalueExpansion) {
  for (const auto& p : {paper_params(), qcar::config::reference_params()}) {
    const Mat5 A = qcar::plant::active_linear_model(p).A;
    const auto a = qcar::controller::characteristic_polynomial(A);
    const auto b = poly_of_eigenvalues(A);
    for (int i = 1; i < 6; ++i) expect_rel(a[i], b[i], 1e-10, indexed("a", i));
    EXPECT_EQ(a[0], 0.0);  // det A = 0 exactly (a zero column)
    EXPECT_NEAR(a[4], -A.trace(), 1e-12 * std::abs(a[4]));
  }
}

// Portable uniform in [-1, 1) from a seeded generator.
double uniform(std::mt19937_64& g) { return 2.0 * (static_cast<double>(g() >> 11) * 0x1.0p-53) - 1.0; }

TEST(PoleAssignment, RandomControllablePairs) {
  std::mt19937_64 g(20240601);
  const std::array<cd, 5> poles{cd{-1, 2}, cd{-1, -2}, cd{-3, 0}, cd{-4.5, 0}, cd{-6, 0}};
  const std::array<double, 5> K2{1, 2, 3, 4, 5};
  for (int trial = 0; trial < 5; ++trial) {
    Mat5 A;
    Vec5 B;
    for (int i = 0; i < 5; ++i) {
      B(i) = uniform(g);
      for (int j = 0; j < 5; ++j) A(i, j) = 3 * uniform(g);
    }
    const PaDesign d = qcar::controller::design_pole_assignment(A, B, poles, K2, 2.0);
    EXPECT_EQ(d.controllability_rank, 5);
    double kmax = 0;
    for (double k : d.K) kmax = std::max(kmax, std::abs(k));
    for (int i = 0; i < 5; ++i) {
      EXPECT_NEAR(d.K_ackermann[i], d.K[i], 1e-7 * kmax) << trial;
      EXPECT_DOUBLE_EQ(d.K1[i], d.K[i] * K2[i] / 2.0);  // eq. 54
      EXPECT_LT(std::abs(d.closed_loop_poles[i] - poles[i]), 1e-7 * std::abs(poles[i])) << trial << " " << i;
    }
    // The open-loop polynomial of a random A against its eigenvalues.
    const auto b = poly_of_eigenvalues(A);
    for (int i = 0; i < 6; ++i) EXPECT_NEAR(d.open_loop_poly[i], b[i], 1e-9 * (1 + std::abs(b[i])));
  }
}

TEST(PoleAssignment, UncontrollablePairsThrow) {
  const auto poles = qcar::controller::desired_poles(paper_params().pole_assignment);
  const std::array<double, 5> K2{1, 1, 1, 1, 1};
  auto expect_refused = [&](const Mat5& A, const Vec5& B, const char* what) {
    try {
      qcar::controller::design_pole_assignment(A, B, poles, K2, 1.0);
      ADD_FAILURE() << what << ": accepted";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("not controllable"), std::string::npos) << e.what();
    }
  };
  Mat5 A = Eigen::Vector<double, 5>(-1, -2, -3, -4, -5).asDiagonal();
  expect_refused(A, Vec5(1, 1, 1, 1, 0), "a mode the input does not reach");
  A = Eigen::Vector<double, 5>(-1, -1, -2, -3, -4).asDiagonal();
  expect_refused(A, Vec5(1, 1, 1, 1, 1), "a repeated eigenvalue with two eigenvectors");
  expect_refused(qcar::plant::active_linear_model(paper_params()).A, Vec5::Zero(), "no input");
  // The rig with the actuator decoupled from the body and wheel (Ac = 0,
  // cos(alpha) = 0 -> alpha = 90 deg) cannot be steered from the valve.
  auto p = paper_params();
  p.actuator.angle = 90.0;
  p.actuator.area = 1e-300;
  auto m = qcar::plant::active_linear_model(p);
  m.A(0, 2) = m.A(1, 2) = 0.0;  // cos(90 deg) rounds to 6e-17: make it exact
  expect_refused(m.A, m.B, "actuator force reaching no mass");
}

TEST(PoleAssignment, BadDesignParametersThrow) {
  auto p = paper_params();
  p.pole_assignment.damping_ratio = 1.2;
  EXPECT_THROW(qcar::controller::design_pole_assignment(p), std::invalid_argument);
  p = paper_params();
  p.pole_assignment.natural_frequency = 0;
  EXPECT_THROW(qcar::controller::design_pole_assignment(p), std::invalid_argument);
  const std::array<cd, 5> not_conjugate{cd{-1, 1}, cd{-1, 1}, cd{-2, 0}, cd{-3, 0}, cd{-4, 0}};
  const auto m = qcar::plant::active_linear_model(paper_params());
  EXPECT_THROW(qcar::controller::design_pole_assignment(m.A, m.B, not_conjugate, {1, 1, 1, 1, 1}, 1.0),
               std::invalid_argument);
}

TEST(DesignForLaw, FollowsDesignSet) {
  auto p = qcar::config::reference_params();
  p.pole_assignment.design_set = qcar::config::DesignSet::PaperDesign;
  const PaDesign a = qcar::controller::design_for_law(p);
  EXPECT_TRUE(a.paper_design_set);
  EXPECT_EQ(a.K, qcar::controller::design_pole_assignment(paper_params()).K);
  p.pole_assignment.design_set = qcar::config::DesignSet::Table;
  const PaDesign b = qcar::controller::design_for_law(p);
  EXPECT_FALSE(b.paper_design_set);
  EXPECT_EQ(b.K, qcar::controller::design_pole_assignment(qcar::config::reference_params()).K);
  EXPECT_GT(std::abs(a.K[4] - b.K[4]), 1.0);
}

}  // namespace
