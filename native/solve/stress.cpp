#include "solve/stress.hpp"

#include <cmath>

#include "rod/bend_twist_energy.hpp"

namespace bendit {

VonMises::VonMises(const Material& mat) {
  const double inertia = 3.141592653589793 * std::pow(mat.radius, 4) / 4;
  a = std::pow(mat.radius / inertia / mat.yield_strength, 2);
  b = 3 * std::pow(mat.radius / (2 * inertia) / mat.yield_strength, 2);
}

Eigen::VectorXd node_stress_ratio(const Model& m, const State& s, const PoseParams& p) {
  const VonMises vm(m.material());
  const Eigen::MatrixX3d moments = stencil_moments(m, s, p);
  Eigen::VectorXd node = Eigen::VectorXd::Zero(m.num_nodes());
  for (int k = 0; k < moments.rows(); ++k) {
    const int n = m.stencils()[k].nodes[1];
    node[n] = std::max(node[n], vm.ratio(moments.row(k).transpose()));
  }
  for (const ClampWall& w : m.clamp_walls()) node[w.node] = std::max(node[w.node], vm.ratio(w.moment(moments)));
  return node;
}

}  // namespace bendit
