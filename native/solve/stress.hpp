// Von Mises stress from the internal moments (issue 2): sigma_b = r |M_b| / I,
// tau_t = r |M_t| / J, sigma_v = sqrt(sigma_b^2 + 3 tau_t^2), with the round wire's I and J,
// so a softened region reports the stress of a template carrying the same moment.
#pragma once
#include <Eigen/Core>

#include "model/model.hpp"

namespace bendit {

// sigma_v / sigma_yield per stencil.
Eigen::VectorXd stencil_stress_ratio(const Model& m, const State& s, const PoseParams& p);
// The largest stencil ratio at each node (0 where no stencil is centred); at a clamp node, its
// wall's (model.hpp, ClampWall).
Eigen::VectorXd node_stress_ratio(const Model& m, const State& s, const PoseParams& p);

}  // namespace bendit
