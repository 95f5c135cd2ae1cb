// Von Mises stress from the internal moments (issue 2): sigma_b = r |M_b| / I,
// tau_t = r |M_t| / J, sigma_v = sqrt(sigma_b^2 + 3 tau_t^2), with the round wire's I and J,
// so a softened region reports the stress of a template carrying the same moment.
#pragma once
#include <Eigen/Core>
#include <cmath>

#include "model/model.hpp"

namespace bendit {

// sigma_v / sigma_yield of an internal moment (M_1, M_2, M_t):
// ratio^2 = a (M1^2 + M2^2) + b Mt^2 with the round wire's I and J = 2I.
struct VonMises {
  double a, b;
  explicit VonMises(const Material& mat);
  double ratio(const Eigen::Vector3d& moment) const {
    return std::sqrt(a * (moment[0] * moment[0] + moment[1] * moment[1]) + b * moment[2] * moment[2]);
  }
};

// The largest stencil ratio at each node (0 where no stencil is centred); at a clamp node, its
// wall's (model.hpp, ClampWall).
Eigen::VectorXd node_stress_ratio(const Model& m, const State& s, const PoseParams& p);

}  // namespace bendit
