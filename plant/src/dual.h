#pragma once
// Forward-mode dual numbers with N derivative components (private to plant).
//
// The rig's right-hand side is written once, as a template; evaluated with
// Dual<n> seeded with the unit vectors it yields the exact Jacobian of the
// same expressions (no second hand-written copy of the model to drift).

#include <array>
#include <cmath>

namespace qcar::plant::detail {

template <int N>
struct Dual {
  double v = 0.0;
  std::array<double, N> d{};

  Dual() = default;
  Dual(double value) : v(value) {}  // NOLINT: implicit, constants mix freely

  static Dual variable(double value, int i) {
    Dual x(value);
    x.d[i] = 1.0;
    return x;
  }
  Dual& operator+=(const Dual& o) { v += o.v; for (int i = 0; i < N; ++i) d[i] += o.d[i]; return *this; }
  Dual& operator-=(const Dual& o) { v -= o.v; for (int i = 0; i < N; ++i) d[i] -= o.d[i]; return *this; }
  Dual& operator*=(const Dual& o) {
    for (int i = 0; i < N; ++i) d[i] = d[i] * o.v + v * o.d[i];
    v *= o.v;
    return *this;
  }
  Dual& operator/=(const Dual& o) {
    const double inv = 1.0 / o.v;
    for (int i = 0; i < N; ++i) d[i] = (d[i] - v * inv * o.d[i]) * inv;
    v *= inv;
    return *this;
  }
};

template <int N> Dual<N> operator-(Dual<N> a) { a.v = -a.v; for (auto& x : a.d) x = -x; return a; }
template <int N> Dual<N> operator+(Dual<N> a, const Dual<N>& b) { return a += b; }
template <int N> Dual<N> operator-(Dual<N> a, const Dual<N>& b) { return a -= b; }
template <int N> Dual<N> operator*(Dual<N> a, const Dual<N>& b) { return a *= b; }
template <int N> Dual<N> operator/(Dual<N> a, const Dual<N>& b) { return a /= b; }
template <int N> Dual<N> operator+(Dual<N> a, double b) { a.v += b; return a; }
template <int N> Dual<N> operator+(double b, Dual<N> a) { a.v += b; return a; }
template <int N> Dual<N> operator-(Dual<N> a, double b) { a.v -= b; return a; }
template <int N> Dual<N> operator-(double b, const Dual<N>& a) { return -a + b; }
template <int N> Dual<N> operator*(Dual<N> a, double b) { a.v *= b; for (auto& x : a.d) x *= b; return a; }
template <int N> Dual<N> operator*(double b, Dual<N> a) { return a * b; }
template <int N> Dual<N> operator/(Dual<N> a, double b) { return a * (1.0 / b); }
template <int N> Dual<N> operator/(double b, const Dual<N>& a) { return Dual<N>(b) / a; }

/// y = f(x) with f'(x) = df.
template <int N> Dual<N> chain(const Dual<N>& x, double f, double df) {
  Dual<N> y(f);
  for (int i = 0; i < N; ++i) y.d[i] = df * x.d[i];
  return y;
}
template <int N> Dual<N> exp(const Dual<N>& x) { const double e = std::exp(x.v); return chain(x, e, e); }
template <int N> Dual<N> sqrt(const Dual<N>& x) {
  const double r = std::sqrt(x.v);
  return chain(x, r, 0.5 / r);
}
template <int N> Dual<N> sin(const Dual<N>& x) { return chain(x, std::sin(x.v), std::cos(x.v)); }
template <int N> Dual<N> cos(const Dual<N>& x) { return chain(x, std::cos(x.v), -std::sin(x.v)); }
template <int N> Dual<N> tan(const Dual<N>& x) {
  const double t = std::tan(x.v);
  return chain(x, t, 1.0 + t * t);
}
template <int N> Dual<N> tanh(const Dual<N>& x) {
  const double t = std::tanh(x.v);
  return chain(x, t, 1.0 - t * t);
}
template <int N> Dual<N> atan2(const Dual<N>& y, const Dual<N>& x) {
  const double r2 = x.v * x.v + y.v * y.v;
  Dual<N> out(std::atan2(y.v, x.v));
  for (int i = 0; i < N; ++i) out.d[i] = (x.v * y.d[i] - y.v * x.d[i]) / r2;
  return out;
}

inline double value(double x) { return x; }
template <int N> double value(const Dual<N>& x) { return x.v; }

/// sign(x) sqrt(|x|) (convention 5). The derivative 1/(2 sqrt|x|) is capped
/// at |x| = floor (only the Jacobian sees it; the value is exact).
inline double signed_sqrt(double x, double /*floor*/) {
  return x >= 0 ? std::sqrt(x) : -std::sqrt(-x);
}
template <int N> Dual<N> signed_sqrt(const Dual<N>& x, double floor) {
  const double a = std::abs(x.v);
  const double r = std::sqrt(a);
  const double f = x.v >= 0 ? r : -r;
  return chain(x, f, 0.5 / std::sqrt(a > floor ? a : floor));
}

}  // namespace qcar::plant::detail
