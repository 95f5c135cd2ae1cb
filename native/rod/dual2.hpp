// Second-order forward-mode dual numbers: value, gradient and Hessian with respect to N inputs.
// Used where a small function's exact Hessian is needed (cable standoff arms in the
// time-parallel chart) and as an independent oracle for hand-derived Hessians in tests.
#pragma once
#include <Eigen/Core>
#include <cmath>

namespace bendit {

template <int N>
struct Dual2 {
  using Grad = Eigen::Matrix<double, N, 1>;
  using Hess = Eigen::Matrix<double, N, N>;
  double v = 0;
  Grad g = Grad::Zero();
  Hess h = Hess::Zero();

  Dual2() = default;
  Dual2(double value) : v(value) {}  // NOLINT: constants promote implicitly
  static Dual2 variable(double value, int index) {
    Dual2 d(value);
    d.g[index] = 1;
    return d;
  }
  // f(this) given f, f', f'' at v.
  Dual2 chain(double f, double df, double ddf) const {
    Dual2 r(f);
    r.g = df * g;
    r.h = df * h + ddf * g * g.transpose();
    return r;
  }
  Dual2& operator+=(const Dual2& o) { v += o.v; g += o.g; h += o.h; return *this; }
  Dual2& operator-=(const Dual2& o) { v -= o.v; g -= o.g; h -= o.h; return *this; }
  Dual2& operator*=(const Dual2& o) { *this = *this * o; return *this; }
  Dual2& operator/=(const Dual2& o) { *this = *this / o; return *this; }
  Dual2 operator-() const { Dual2 r; r.v = -v; r.g = -g; r.h = -h; return r; }

  friend Dual2 operator+(Dual2 a, const Dual2& b) { return a += b; }
  friend Dual2 operator-(Dual2 a, const Dual2& b) { return a -= b; }
  friend Dual2 operator*(const Dual2& a, const Dual2& b) {
    Dual2 r(a.v * b.v);
    r.g = a.v * b.g + b.v * a.g;
    r.h = a.v * b.h + b.v * a.h + a.g * b.g.transpose() + b.g * a.g.transpose();
    return r;
  }
  friend Dual2 operator/(const Dual2& a, const Dual2& b) {
    const double inv = 1.0 / b.v;
    return a * b.chain(inv, -inv * inv, 2 * inv * inv * inv);
  }
  friend bool operator<(const Dual2& a, const Dual2& b) { return a.v < b.v; }
  friend bool operator>(const Dual2& a, const Dual2& b) { return a.v > b.v; }
};

template <int N> Dual2<N> sqrt(const Dual2<N>& a) {
  const double s = std::sqrt(a.v);
  return a.chain(s, 0.5 / s, -0.25 / (s * a.v));
}
template <int N> Dual2<N> sin(const Dual2<N>& a) {
  return a.chain(std::sin(a.v), std::cos(a.v), -std::sin(a.v));
}
template <int N> Dual2<N> cos(const Dual2<N>& a) {
  return a.chain(std::cos(a.v), -std::sin(a.v), -std::cos(a.v));
}
template <int N> Dual2<N> atan(const Dual2<N>& a) {
  const double q = 1.0 / (1.0 + a.v * a.v);
  return a.chain(std::atan(a.v), q, -2 * a.v * q * q);
}
// Half-angle form, smooth everywhere except on the negative x axis.
template <int N> Dual2<N> atan2(const Dual2<N>& y, const Dual2<N>& x) {
  return Dual2<N>(2.0) * atan(y / (sqrt(x * x + y * y) + x));
}

}  // namespace bendit

namespace Eigen {
template <int N>
struct NumTraits<bendit::Dual2<N>> : NumTraits<double> {
  using Real = bendit::Dual2<N>;
  using NonInteger = bendit::Dual2<N>;
  using Nested = bendit::Dual2<N>;
  enum { IsComplex = 0, IsInteger = 0, IsSigned = 1, RequireInitialization = 1,
         ReadCost = 1, AddCost = 3, MulCost = 3 };
};
}  // namespace Eigen
