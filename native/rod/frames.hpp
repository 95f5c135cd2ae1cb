// Frames along a discrete rod: parallel transport, signed angles, material frames.
// All vectors are in world coordinates; tangents are unit vectors.
#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>

namespace bendit {

template <class T> using Vec3T = Eigen::Matrix<T, 3, 1>;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

// Rotate v by the minimal rotation taking unit vector a to unit vector b
// (Rodrigues without normalising the axis, smooth at a == b; undefined at a == -b).
template <class T>
Vec3T<T> parallel_transport(const Vec3T<T>& v, const Vec3T<T>& a, const Vec3T<T>& b) {
  const Vec3T<T> axis = a.cross(b);
  const T c = a.dot(b);
  return c * v + axis.cross(v) + (axis.dot(v) / (T(1) + c)) * axis;
}

// Angle that rotates u onto v about the unit axis n (right hand), in (-pi, pi].
template <class T>
T signed_angle(const Vec3T<T>& u, const Vec3T<T>& v, const Vec3T<T>& n) {
  using std::atan2;
  return atan2(n.dot(u.cross(v)), u.dot(v));
}

// Any unit vector normal to unit vector t.
inline Vec3 any_normal(const Vec3& t) {
  const Vec3 trial = std::abs(t.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
  return (trial - trial.dot(t) * t).normalized();
}

// Material frame from the reference frame (d1, d2) and the edge angle theta.
template <class T>
void material_frame(const Vec3T<T>& d1, const Vec3T<T>& d2, const T& theta, Vec3T<T>& m1,
                    Vec3T<T>& m2) {
  using std::cos;
  using std::sin;
  const T c = cos(theta), s = sin(theta);
  m1 = c * d1 + s * d2;
  m2 = -s * d1 + c * d2;
}

// The representative of `angle` (mod 2 pi) closest to `previous`.
inline double unwrap_near(double angle, double previous) {
  constexpr double two_pi = 6.283185307179586;
  return angle + two_pi * std::round((previous - angle) / two_pi);
}

inline Mat3 cross_matrix(const Vec3& a) {
  Mat3 m;
  m << 0, -a.z(), a.y(), a.z(), 0, -a.x(), -a.y(), a.x(), 0;
  return m;
}

}  // namespace bendit
