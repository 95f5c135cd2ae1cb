#include "solve/stress.hpp"

#include <cmath>

#include "rod/bend_twist_energy.hpp"

namespace bendit {

namespace {

double moment_ratio(const Material& mat, const Eigen::Vector3d& moment) {
  const double r = mat.radius;
  const double inertia = 3.141592653589793 * std::pow(r, 4) / 4;
  const double sigma_b = r * std::hypot(moment[0], moment[1]) / inertia;
  const double tau_t = r * std::abs(moment[2]) / (2 * inertia);
  return std::sqrt(sigma_b * sigma_b + 3 * tau_t * tau_t) / mat.yield_strength;
}

}  // namespace

Eigen::VectorXd stencil_stress_ratio(const Model& m, const State& s, const PoseParams& p) {
  const Eigen::MatrixX3d moments = stencil_moments(m, s, p);
  Eigen::VectorXd ratio(moments.rows());
  for (int k = 0; k < moments.rows(); ++k) ratio[k] = moment_ratio(m.material(), moments.row(k).transpose());
  return ratio;
}

Eigen::VectorXd node_stress_ratio(const Model& m, const State& s, const PoseParams& p) {
  const Eigen::MatrixX3d moments = stencil_moments(m, s, p);
  Eigen::VectorXd node = Eigen::VectorXd::Zero(m.num_nodes());
  for (int k = 0; k < moments.rows(); ++k) {
    const int n = m.stencils()[k].nodes[1];
    node[n] = std::max(node[n], moment_ratio(m.material(), moments.row(k).transpose()));
  }
  for (const ClampWall& w : m.clamp_walls()) {
    const Eigen::Vector3d wall = w.a * moments.row(w.near).transpose() + w.b * moments.row(w.next).transpose();
    node[w.node] = std::max(node[w.node], moment_ratio(m.material(), wall));
  }
  return node;
}

}  // namespace bendit
