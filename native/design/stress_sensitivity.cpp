#include "design/stress_sensitivity.hpp"

#include <cmath>
#include <vector>

#include "model/stencil_config.hpp"
#include "solve/stress.hpp"
#include "rod/bend_twist_stencil.hpp"

namespace bendit {

namespace {

// Stencil k's strains (bending per length, twist per length) from its curvature and twist.
Eigen::Vector3d stencil_strain(const Model& m, int k, const Eigen::Vector2d& kappa, double twist) {
  const double l = m.voronoi_length()[k];
  return Eigen::Vector3d(kappa[0] - m.rest_curvature()(k, 0), kappa[1] - m.rest_curvature()(k, 1),
                         twist - m.rest_twist()[k]) / l;
}

// Stencil k's bending and twisting stiffness: the mean of its two edges'.
Eigen::Vector3d stencil_stiffness(const Model& m, const PoseParams& p, int k) {
  const BendTwistStencil& st = m.stencils()[k];
  Eigen::Vector3d out;
  for (int c = 0; c < 3; ++c) out[c] = 0.5 * (p.edge_stiffness(st.e.edge, 1 + c) + p.edge_stiffness(st.f.edge, 1 + c));
  return out;
}

double ks_of(const Eigen::VectorXd& ratio, double rho) {
  const double max = ratio.maxCoeff();
  return max + std::log((rho * (ratio.array() - max)).exp().sum()) / rho;
}

// The KS entries: one ratio per stencil, then one per clamp wall (its extrapolated moment).
Eigen::VectorXd entry_ratios(const Model& m, const VonMises& vm, const Eigen::MatrixX3d& moment) {
  const int ns = static_cast<int>(moment.rows());
  const auto& walls = m.clamp_walls();
  Eigen::VectorXd ratio(ns + static_cast<int>(walls.size()));
  for (int k = 0; k < ns; ++k) ratio[k] = vm.ratio(moment.row(k).transpose());
  for (size_t i = 0; i < walls.size(); ++i)
    ratio[ns + static_cast<int>(i)] = vm.ratio(walls[i].moment(moment));
  return ratio;
}

}  // namespace

Eigen::Vector3d stress_moment(const Model& m, const State& s, const PoseParams& p, int k) {
  Eigen::Vector2d kappa;
  double twist = 0;
  stencil_strains(stencil_config(m, s, k), kappa, twist);
  return stencil_stiffness(m, p, k).cwiseProduct(stencil_strain(m, k, kappa, twist));
}

Eigen::MatrixX3d stress_moments(const Model& m, const State& s, const PoseParams& p) {
  Eigen::MatrixX3d moment(static_cast<int>(m.stencils().size()), 3);
  for (int k = 0; k < moment.rows(); ++k) moment.row(k) = stress_moment(m, s, p, k).transpose();
  return moment;
}

double stress_ks_of_moments(const Model& m, const Eigen::MatrixX3d& moment, double rho) {
  if (moment.rows() == 0) return 0;
  return ks_of(entry_ratios(m, VonMises(m.material()), moment), rho);
}

Eigen::MatrixX3d stress_ks_moment_gradient(const Model& m, const Eigen::MatrixX3d& moment, double rho) {
  const VonMises vm(m.material());
  const auto& walls = m.clamp_walls();
  const int ns = static_cast<int>(moment.rows());
  Eigen::MatrixX3d entry(ns + static_cast<int>(walls.size()), 3);
  entry.topRows(ns) = moment;
  for (size_t i = 0; i < walls.size(); ++i) entry.row(ns + static_cast<int>(i)) = walls[i].moment(moment).transpose();
  const Eigen::VectorXd ratio = entry_ratios(m, vm, moment);
  const Eigen::ArrayXd w = (rho * (ratio.array() - ratio.maxCoeff())).exp();
  const Eigen::ArrayXd share = w / w.sum();  // d KS / d ratio
  Eigen::MatrixX3d out = Eigen::MatrixX3d::Zero(entry.rows(), 3);
  for (int e = 0; e < entry.rows(); ++e)
    if (ratio[e] > 0)  // d ratio / d moment = (a M1, a M2, b M3) / ratio
      out.row(e) = share[e] / ratio[e] * Eigen::RowVector3d(vm.a * entry(e, 0), vm.a * entry(e, 1), vm.b * entry(e, 2));
  return out;
}

double stress_ks(const Model& m, const State& s, const PoseParams& p, double rho) {
  return stress_ks_of_moments(m, stress_moments(m, s, p), rho);
}

StressAggregate stress_aggregate(const Model& m, const State& s, const PoseParams& p, double rho) {
  const VonMises vm(m.material());
  const int ns = static_cast<int>(m.stencils().size());
  StressAggregate out;
  out.d_q = Eigen::VectorXd::Zero(m.num_dofs());
  out.d_stiffness = Eigen::MatrixX4d::Zero(m.num_edges(), 4);
  if (ns == 0) return out;

  std::vector<StencilKinematics> kin(ns);
  Eigen::MatrixX3d moment(ns, 3), strain(ns, 3), stiff(ns, 3);
  for (int k = 0; k < ns; ++k) {
    kin[k] = stencil_kinematics(stencil_config(m, s, k), false);
    strain.row(k) = stencil_strain(m, k, kin[k].kappa, kin[k].twist).transpose();
    stiff.row(k) = stencil_stiffness(m, p, k).transpose();
    moment.row(k) = stiff.row(k).cwiseProduct(strain.row(k));
  }
  const Eigen::VectorXd ratio = entry_ratios(m, vm, moment);
  out.max_ratio = ratio.maxCoeff();
  out.ks = ks_of(ratio, rho);
  // d ks / d M_k = g (per moment component): chain to q (via kappa, twist) and to B_c.
  const auto add = [&](int k, const Eigen::Vector3d& g) {
    const BendTwistStencil& st = m.stencils()[k];
    const double l = m.voronoi_length()[k];
    Vec11 local = (g[0] * stiff(k, 0) * kin[k].dkappa[0] + g[1] * stiff(k, 1) * kin[k].dkappa[1] +
                   g[2] * stiff(k, 2) * kin[k].dtwist) / l;
    apply_angle_signs(st, local);
    const auto dofs = stencil_dofs(m, st);
    for (int i = 0; i < 11; ++i) out.d_q[dofs[i]] += local[i];
    for (int c = 0; c < 3; ++c) {
      out.d_stiffness(st.e.edge, 1 + c) += 0.5 * g[c] * strain(k, c);
      out.d_stiffness(st.f.edge, 1 + c) += 0.5 * g[c] * strain(k, c);
    }
  };
  const Eigen::MatrixX3d slope = stress_ks_moment_gradient(m, moment, rho);
  for (int k = 0; k < ns; ++k) add(k, slope.row(k).transpose());
  const auto& walls = m.clamp_walls();
  for (size_t i = 0; i < walls.size(); ++i) {  // a wall's moment extrapolates two stencils'
    const Eigen::Vector3d g = slope.row(ns + static_cast<int>(i)).transpose();
    add(walls[i].near, walls[i].a * g);
    add(walls[i].next, walls[i].b * g);
  }
  return out;
}

}  // namespace bendit
