#include "solve/stress.hpp"

#include <cmath>

#include "rod/bend_twist_energy.hpp"

namespace bendit {

Eigen::VectorXd stencil_stress_ratio(const Model& m, const State& s, const PoseParams& p) {
  const Material& mat = m.material();
  const double r = mat.radius;
  const double inertia = 3.141592653589793 * std::pow(r, 4) / 4;
  const Eigen::MatrixX3d moments = stencil_moments(m, s, p);
  Eigen::VectorXd ratio(moments.rows());
  for (int k = 0; k < moments.rows(); ++k) {
    const double sigma_b = r * std::hypot(moments(k, 0), moments(k, 1)) / inertia;
    const double tau_t = r * std::abs(moments(k, 2)) / (2 * inertia);
    ratio[k] = std::sqrt(sigma_b * sigma_b + 3 * tau_t * tau_t) / mat.yield_strength;
  }
  return ratio;
}

Eigen::VectorXd node_stress_ratio(const Model& m, const State& s, const PoseParams& p) {
  const Eigen::VectorXd per_stencil = stencil_stress_ratio(m, s, p);
  Eigen::VectorXd node = Eigen::VectorXd::Zero(m.num_nodes());
  for (int k = 0; k < per_stencil.size(); ++k) {
    const int n = m.stencils()[k].nodes[1];
    node[n] = std::max(node[n], per_stencil[k]);
  }
  return node;
}

}  // namespace bendit
