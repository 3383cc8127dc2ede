// Linear models: eq. 35 against the paper's appendix, eqs. 7-8 structure.
#include "qcar/plant/linear_model.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <complex>
#include <vector>

#include "qcar/config/load.h"

namespace qcar::plant {
namespace {

/// Coefficients a0..an (ascending) of the monic polynomial with roots `r`.
std::vector<double> poly_from_roots(const Eigen::VectorXcd& r) {
  std::vector<std::complex<double>> c{1.0};
  for (int i = 0; i < r.size(); ++i) {
    std::vector<std::complex<double>> n(c.size() + 1, 0.0);
    for (size_t k = 0; k < c.size(); ++k) {
      n[k + 1] += c[k];
      n[k] -= r(i) * c[k];
    }
    c = n;
  }
  std::vector<double> out;
  for (auto& v : c) out.push_back(v.real());
  return out;
}

TEST(ActiveLinearModel, PaperDesignReproducesAppendixPolynomial) {
  const auto p = config::apply_preset(config::reference_params(), config::Preset::PaperDesign);
  const auto m = active_linear_model(p);
  const auto a = poly_from_roots(m.A.eigenvalues());
  // Appendix step 2: |sI - A| = 10817345.3 s + 351225.5 s^2 + 20608.27 s^3 + 133.38 s^4 + s^5
  EXPECT_NEAR(a[5], 1.0, 1e-12);
  EXPECT_NEAR(a[4], 133.38, 133.38 * 1e-3);
  EXPECT_NEAR(a[3], 20608.27, 20608.27 * 1e-3);
  EXPECT_NEAR(a[2], 351225.5, 351225.5 * 1e-3);
  EXPECT_NEAR(a[1], 10817345.3, 10817345.3 * 1e-3);
  EXPECT_NEAR(a[0], 0.0, 1e-3);  // a free integrator (position states)
  EXPECT_NEAR(m.B(2), p.paper_design.input_gain, 1e-9);
}

TEST(ActiveLinearModel, TableSetGivesNotationCoefficient) {
  const auto p = config::reference_params();
  const auto m = active_linear_model(p);
  const auto a = poly_from_roots(m.A.eigenvalues());
  EXPECT_NEAR(a[4], 268.48, 268.48 * 1e-3);
  // B[3] = 2 ka Kfa sqrt(Psa/2) Ac G P beta / V, hand-computed from the table.
  const double ksa = 2.5e-5 * 5.825e-4 * std::sqrt(200e5 / 2.0);
  EXPECT_NEAR(m.B(2), 2.0 * ksa * 2.46e-4 * 1.42e9 / 7.13e-5, 1e-6 * m.B(2));
  EXPECT_DOUBLE_EQ(m.Gd(1), p.passive.tyre_damping / p.passive.wheel_mass);
  EXPECT_DOUBLE_EQ(m.Gd(4), -1.0);
}

TEST(PassiveLinearModel, ModesAreBodyAndWheelHop) {
  const auto p = config::reference_params();
  const auto m = passive_linear_model(p);
  const Eigen::Vector4cd ev = m.A.eigenvalues();
  std::vector<double> f;
  for (int i = 0; i < 4; ++i)
    if (ev(i).imag() > 0) f.push_back(std::abs(ev(i)) / (2 * M_PI));
  ASSERT_EQ(f.size(), 2u);
  std::sort(f.begin(), f.end());
  EXPECT_NEAR(f[0], 1.7, 0.15);  // body mode
  EXPECT_GT(f[1], 10.0);         // wheel hop
  // Static gain: a constant road offset moves body and wheel by the same amount.
  const Eigen::Vector4d x = -m.A.inverse() * m.B.col(0);
  EXPECT_NEAR(x(0), 1.0, 1e-12);
  EXPECT_NEAR(x(2), 1.0, 1e-12);
}

}  // namespace
}  // namespace qcar::plant
