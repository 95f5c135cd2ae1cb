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
  return Eigen::Vector3d(kappa[0] - m.rest_curvature()(k, 0), kappa[1] - m.rest_curvature()(k, 1),
                         twist - m.rest_twist()[k])
      .cwiseQuotient(m.stencil_lengths(k));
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

// The KS entries: one ratio per stencil, then one per clamp wall (its extrapolated load).
Eigen::VectorXd entry_ratios(const Model& m, const VonMises& vm, const Eigen::MatrixX4d& load) {
  const int ns = static_cast<int>(load.rows());
  const auto& walls = m.clamp_walls();
  Eigen::VectorXd ratio(ns + static_cast<int>(walls.size()));
  for (int k = 0; k < ns; ++k) ratio[k] = vm.ratio(load.row(k).transpose());
  for (size_t i = 0; i < walls.size(); ++i)
    ratio[ns + static_cast<int>(i)] = vm.ratio(walls[i].load(load));
  return ratio;
}

}  // namespace

double stress_ks_of_loads(const Model& m, const Eigen::MatrixX4d& load, double rho) {
  if (load.rows() == 0) return 0;
  return ks_of(entry_ratios(m, VonMises(m.material()), load), rho);
}

Eigen::MatrixX4d stress_ks_load_gradient(const Model& m, const Eigen::MatrixX4d& load, double rho) {
  const VonMises vm(m.material());
  const auto& walls = m.clamp_walls();
  const int ns = static_cast<int>(load.rows());
  Eigen::MatrixX4d entry(ns + static_cast<int>(walls.size()), 4);
  entry.topRows(ns) = load;
  for (size_t i = 0; i < walls.size(); ++i) entry.row(ns + static_cast<int>(i)) = walls[i].load(load).transpose();
  const Eigen::VectorXd ratio = entry_ratios(m, vm, load);
  const Eigen::ArrayXd w = (rho * (ratio.array() - ratio.maxCoeff())).exp();
  const Eigen::ArrayXd share = w / w.sum();  // d KS / d ratio
  Eigen::MatrixX4d out(entry.rows(), 4);
  for (int e = 0; e < entry.rows(); ++e) out.row(e) = share[e] * vm.gradient(entry.row(e).transpose()).transpose();
  return out;
}

double stress_ks(const Model& m, const State& s, const PoseParams& p, double rho) {
  return stress_ks_of_loads(m, section_loads(m, s, p), rho);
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
  Eigen::MatrixX4d load(ns, 4);
  Eigen::MatrixX3d strain(ns, 3), stiff(ns, 3);
  for (int k = 0; k < ns; ++k) {
    kin[k] = stencil_kinematics(stencil_config(m, s, k), false);
    strain.row(k) = stencil_strain(m, k, kin[k].kappa, kin[k].twist).transpose();
    stiff.row(k) = stencil_stiffness(m, p, k).transpose();
    axial[k] = stencil_axial(m, s, p, k);
    load.row(k) << stiff.row(k).cwiseProduct(strain.row(k)), axial[k].force;
  }
  const Eigen::VectorXd ratio = entry_ratios(m, vm, load);
  out.max_ratio = ratio.maxCoeff();
  out.ks = ks_of(ratio, rho);
  // d ks / d load_k = g (per component): the moments chain to q (via kappa, twist) and to B_c,
  // the axial force, a mean of k_s (|e| / |e_rest| - 1) over its edges, to their nodes and k_s.
  const auto add = [&](int k, const Eigen::Vector4d& g) {
    const BendTwistStencil& st = m.stencils()[k];
    const Eigen::Vector3d l = m.stencil_lengths(k);
    Vec11 local = g[0] * stiff(k, 0) / l[0] * kin[k].dkappa[0] + g[1] * stiff(k, 1) / l[1] * kin[k].dkappa[1] +
                  g[2] * stiff(k, 2) / l[2] * kin[k].dtwist;
    apply_angle_signs(st, local);
    const auto dofs = stencil_dofs(m, st);
    for (int i = 0; i < 11; ++i) out.d_q[dofs[i]] += local[i];
    for (int c = 0; c < 3; ++c) {
      out.d_stiffness(st.e.edge, 1 + c) += 0.5 * g[c] * strain(k, c);
      out.d_stiffness(st.f.edge, 1 + c) += 0.5 * g[c] * strain(k, c);
    }
    for (int i = 0; i < axial[k].count; ++i) {
      const int e = axial[k].edges[i];
      const double share = g[3] / axial[k].count;
      const auto& n = m.edge_nodes()[e];
      const Vec3 d = s.q.segment<3>(3 * n[1]) - s.q.segment<3>(3 * n[0]);
      const double rest = m.rest_edge_length()[e];
      const Vec3 dn = share * p.edge_stiffness(e, 0) / rest * d.normalized();  // d N / d x of its second node
      out.d_q.segment<3>(3 * n[1]) += dn;
      out.d_q.segment<3>(3 * n[0]) -= dn;
      out.d_stiffness(e, 0) += share * (d.norm() / rest - 1);
    }
  };
  const Eigen::MatrixX4d slope = stress_ks_load_gradient(m, load, rho);
  for (int k = 0; k < ns; ++k) add(k, slope.row(k).transpose());
  const auto& walls = m.clamp_walls();
  for (size_t i = 0; i < walls.size(); ++i) {  // a wall's load extrapolates two stencils'
    const Eigen::Vector4d g = slope.row(ns + static_cast<int>(i)).transpose();
    add(walls[i].near, walls[i].a * g);
    add(walls[i].next, walls[i].b * g);
  }
  return out;
}

}  // namespace bendit
