#include "design/stress_sensitivity.hpp"

#include <cmath>
#include <vector>

#include "model/stencil_config.hpp"
#include "solve/stress.hpp"
#include "rod/bend_twist_energy.hpp"
#include "rod/bend_twist_stencil.hpp"

namespace bendit {

namespace {

double ks_of(const Eigen::VectorXd& ratio, double rho) {
  const double max = ratio.maxCoeff();
  return max + std::log((rho * (ratio.array() - max)).exp().sum()) / rho;
}

// The KS entries' loads: one per section load row (two per stencil, a junction's summed), then
// one per clamp wall (its extrapolated load).
Eigen::MatrixX4d entry_loads(const Model& m, const Eigen::MatrixX4d& load) {
  const int ns = static_cast<int>(load.rows());
  const auto& walls = m.clamp_walls();
  Eigen::MatrixX4d entry(ns + static_cast<int>(walls.size()), 4);
  entry.topRows(ns) = junction_sums(m, load);
  for (size_t i = 0; i < walls.size(); ++i) entry.row(ns + static_cast<int>(i)) = walls[i].load(load).transpose();
  return entry;
}

Eigen::VectorXd ratios_of(const VonMises& vm, const Eigen::MatrixX4d& entry) {
  Eigen::VectorXd ratio(entry.rows());
  for (int e = 0; e < entry.rows(); ++e) ratio[e] = vm.ratio(entry.row(e).transpose());
  return ratio;
}

}  // namespace

double stress_ks_of_loads(const Model& m, const Eigen::MatrixX4d& load, double rho) {
  if (load.rows() == 0) return 0;
  return ks_of(ratios_of(VonMises(m.material()), entry_loads(m, load)), rho);
}

Eigen::MatrixX4d stress_ks_load_gradient(const Model& m, const Eigen::MatrixX4d& load, double rho) {
  const VonMises vm(m.material());
  const int ns = static_cast<int>(load.rows());
  const Eigen::MatrixX4d entry = entry_loads(m, load);
  const Eigen::VectorXd ratio = ratios_of(vm, entry);
  const Eigen::ArrayXd w = (rho * (ratio.array() - ratio.maxCoeff())).exp();
  const Eigen::ArrayXd share = w / w.sum();  // d KS / d ratio
  Eigen::MatrixX4d out(entry.rows(), 4);
  for (int e = 0; e < entry.rows(); ++e) out.row(e) = share[e] * vm.gradient(entry.row(e).transpose()).transpose();
  out.topRows(ns) = junction_sums(m, out.topRows(ns));  // to the stencils' own rows
  return out;
}

StressAggregate stress_aggregate(const Model& m, const State& s, const PoseParams& p, double rho) {
  const VonMises vm(m.material());
  const int ns = static_cast<int>(m.stencils().size());
  StressAggregate out;
  out.d_q = Eigen::VectorXd::Zero(m.num_dofs());
  out.d_stiffness = Eigen::MatrixX4d::Zero(m.num_edges(), 4);
  if (ns == 0) return out;

  std::vector<StencilKinematics> kin(ns);
  std::vector<StencilAxial> axial(ns);
  std::vector<Eigen::Matrix3d> weight(ns);
  Eigen::MatrixX4d load(2 * ns, 4);  // two rows per stencil, its half edges' (section_loads)
  Eigen::MatrixX3d strain(ns, 3);     // from rest
  for (int k = 0; k < ns; ++k) {
    kin[k] = stencil_kinematics(stencil_config(m, s, k), false);
    strain.row(k) = (Eigen::Vector3d(kin[k].kappa[0], kin[k].kappa[1], kin[k].twist) - m.rest_strain(k)).transpose();
    weight[k] = stencil_weight(m, p, k);
    axial[k] = stencil_axial(m, s, p, k);
    load.middleRows<2>(2 * k) = half_loads(m, k, weight[k] * strain.row(k).transpose(), axial[k].force);
  }
  const Eigen::VectorXd ratio = ratios_of(vm, entry_loads(m, load));
  out.max_ratio = ratio.maxCoeff();
  out.ks = ks_of(ratio, rho);
  // d ks / d (stencil k's moment M, its halves' axial forces N_h) = (g, gn): a half edge's row
  // is (G_h^T M, N_h). The moments S strain chain to q (via kappa, twist) and to the stiffness
  // through S; an axial force k_s (|e| / |e_rest| - 1) to its edge's nodes and k_s.
  const Eigen::MatrixX4d slope = stress_ks_load_gradient(m, load, rho);
  Eigen::MatrixX3d g = Eigen::MatrixX3d::Zero(ns, 3);
  Eigen::MatrixX2d gn = Eigen::MatrixX2d::Zero(ns, 2);
  const auto to_stencil = [&](int row, const Eigen::Vector4d& d) {
    const StencilHalves& h = m.stencil_halves(row / 2);
    g.row(row / 2) += ((row % 2 ? h.gf : h.ge) * d.head<3>()).transpose();
    gn(row / 2, row % 2) += d[3];
  };
  for (int row = 0; row < 2 * ns; ++row) to_stencil(row, slope.row(row).transpose());
  const auto& walls = m.clamp_walls();
  for (size_t i = 0; i < walls.size(); ++i) {  // a wall's load extrapolates two half edges'
    const Eigen::Vector4d d = slope.row(2 * ns + static_cast<int>(i)).transpose();
    to_stencil(walls[i].near, walls[i].a * d);
    to_stencil(walls[i].next, walls[i].next_slope(d));
  }
  for (int k = 0; k < ns; ++k) {
    const BendTwistStencil& st = m.stencils()[k];
    const Eigen::Vector3d gs = weight[k] * g.row(k).transpose();  // S symmetric
    Vec11 local = gs[0] * kin[k].dkappa[0] + gs[1] * kin[k].dkappa[1] + gs[2] * kin[k].dtwist;
    apply_angle_signs(st, local);
    const auto dofs = stencil_dofs(m, st);
    for (int i = 0; i < 11; ++i) out.d_q[dofs[i]] += local[i];
    for (int c = 0; c < 3; ++c) {
      const double d = g.row(k).dot(stencil_weight_slope(m, p, k, weight[k], c) * strain.row(k).transpose());
      out.d_stiffness(st.e.edge, 1 + c) += d;
      out.d_stiffness(st.f.edge, 1 + c) += d;
    }
    for (int half = 0; half < 2; ++half) {
      const int e = axial[k].edge[half];
      if (e < 0) continue;
      const double share = gn(k, half);
      const auto& n = m.edge_nodes()[e];
      const Vec3 d = s.q.segment<3>(3 * n[1]) - s.q.segment<3>(3 * n[0]);
      const double rest = m.rest_edge_length()[e];
      const Vec3 dn = share * p.edge_stiffness(e, 0) / rest * d.normalized();  // d N / d x of its second node
      out.d_q.segment<3>(3 * n[1]) += dn;
      out.d_q.segment<3>(3 * n[0]) -= dn;
      out.d_stiffness(e, 0) += share * (d.norm() / rest - 1);
    }
  }
  return out;
}

}  // namespace bendit
