#include "design/stress_sensitivity.hpp"

#include <cmath>

#include "model/stencil_config.hpp"
#include "rod/bend_twist_stencil.hpp"

namespace bendit {

namespace {

// ratio^2 = a (M1^2 + M2^2) + b Mt^2 with the round wire's I and J = 2I.
struct VonMises {
  double a, b;
  explicit VonMises(const Material& mat) {
    const double inertia = 3.141592653589793 * std::pow(mat.radius, 4) / 4;
    a = std::pow(mat.radius / inertia / mat.yield_strength, 2);
    b = 3 * std::pow(mat.radius / (2 * inertia) / mat.yield_strength, 2);
  }
  double ratio(const Eigen::Vector3d& moment) const {
    return std::sqrt(a * (moment[0] * moment[0] + moment[1] * moment[1]) + b * moment[2] * moment[2]);
  }
};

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

}  // namespace

double stress_ks(const Model& m, const State& s, const PoseParams& p, double rho) {
  const VonMises vm(m.material());
  const int ns = static_cast<int>(m.stencils().size());
  if (ns == 0) return 0;
  Eigen::VectorXd ratio(ns);
  for (int k = 0; k < ns; ++k) {
    Eigen::Vector2d kappa;
    double twist = 0;
    stencil_strains(stencil_config(m, s, k), kappa, twist);
    ratio[k] = vm.ratio(stencil_stiffness(m, p, k).cwiseProduct(stencil_strain(m, k, kappa, twist)));
  }
  return ks_of(ratio, rho);
}

StressAggregate stress_aggregate(const Model& m, const State& s, const PoseParams& p, double rho) {
  const VonMises vm(m.material());
  const double a = vm.a, b = vm.b;
  const int ns = static_cast<int>(m.stencils().size());
  StressAggregate out;
  out.d_q = Eigen::VectorXd::Zero(m.num_dofs());
  out.d_stiffness = Eigen::MatrixX4d::Zero(m.num_edges(), 4);
  if (ns == 0) return out;

  std::vector<StencilKinematics> kin(ns);
  Eigen::VectorXd ratio(ns);
  Eigen::MatrixX3d moment(ns, 3), strain(ns, 3), stiff(ns, 3);
  for (int k = 0; k < ns; ++k) {
    kin[k] = stencil_kinematics(stencil_config(m, s, k), false);
    strain.row(k) = stencil_strain(m, k, kin[k].kappa, kin[k].twist).transpose();
    stiff.row(k) = stencil_stiffness(m, p, k).transpose();
    moment.row(k) = stiff.row(k).cwiseProduct(strain.row(k));
    ratio[k] = vm.ratio(moment.row(k).transpose());
  }
  out.max_ratio = ratio.maxCoeff();
  const Eigen::VectorXd w = (rho * (ratio.array() - out.max_ratio)).exp().matrix();
  const double sum = w.sum();
  out.ks = ks_of(ratio, rho);
  for (int k = 0; k < ns; ++k) {
    if (ratio[k] <= 0) continue;
    const BendTwistStencil& st = m.stencils()[k];
    const double wk = w[k] / sum;
    // d r / d M_c, then M_c = B_c strain_c: chain to q (via kappa, twist) and to B_c.
    const Eigen::Vector3d dr_dm(a * moment(k, 0) / ratio[k], a * moment(k, 1) / ratio[k],
                                b * moment(k, 2) / ratio[k]);
    const double l = m.voronoi_length()[k];
    Vec11 local = (dr_dm[0] * stiff(k, 0) * kin[k].dkappa[0] + dr_dm[1] * stiff(k, 1) * kin[k].dkappa[1] +
                   dr_dm[2] * stiff(k, 2) * kin[k].dtwist) / l;
    apply_angle_signs(st, local);
    const auto dofs = stencil_dofs(m, st);
    for (int i = 0; i < 11; ++i) out.d_q[dofs[i]] += wk * local[i];
    for (int c = 0; c < 3; ++c) {
      const double d_b = wk * dr_dm[c] * strain(k, c);
      out.d_stiffness(st.e.edge, 1 + c) += 0.5 * d_b;
      out.d_stiffness(st.f.edge, 1 + c) += 0.5 * d_b;
    }
  }
  return out;
}

}  // namespace bendit
