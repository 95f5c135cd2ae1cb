// Kinematics of one bend-twist stencil (an interior node with its two edges), after
// Bergou et al. 2010 and the closed forms of Jawed, Novelia & O'Reilly's DER primer.
//
// Local variables: [x0 (0..2), x1 (3..5), x2 (6..8), theta_e (9), theta_f (10)], with edges
// e = x1 - x0 and f = x2 - x1. Frames are the reference frames of the two edges as seen
// along the stencil; derivatives are in the time-parallel chart at this configuration.
#pragma once
#include <Eigen/Core>
#include <array>

#include "rod/frames.hpp"

namespace bendit {

using Vec11 = Eigen::Matrix<double, 11, 1>;
using Mat11 = Eigen::Matrix<double, 11, 11>;

struct StencilConfig {
  Vec3 x0, x1, x2;
  Vec3 d1e, d2e, d1f, d2f;  // reference frames (unit, normal to their edges)
  double theta_e = 0, theta_f = 0;
  double ref_twist = 0;
};

struct StencilKinematics {
  Eigen::Vector2d kappa;  // material curvature (kb . m2~, -kb . m1~)
  double twist = 0;       // theta_f - theta_e + reference twist
  std::array<Vec11, 2> dkappa;
  Vec11 dtwist;
  std::array<Mat11, 2> d2kappa;
  Mat11 d2twist;
};

StencilKinematics stencil_kinematics(const StencilConfig& c, bool with_hessian);

// Curvature and twist only (no derivatives), for energies and stresses.
void stencil_strains(const StencilConfig& c, Eigen::Vector2d& kappa, double& twist);

// Derivatives of the stencil energy E = 1/2 (s - rest)^T W (s - rest) over the strains
// s = (kappa_1, kappa_2, twist), W symmetric, in the local variables (the same quantities as combining
// stencil_kinematics by hand, computed on the edges e, f and the two angles and mapped to
// the nodes once). The Hessian is exact, or with `gauss_newton` only its positive semi-definite
// part grad s W grad s^T; `hessian` may be null.
void stencil_energy_derivatives(const StencilConfig& c, const Eigen::Matrix3d& w, const Eigen::Vector3d& rest,
                                Vec11* gradient, Mat11* hessian, bool gauss_newton = false);

}  // namespace bendit
