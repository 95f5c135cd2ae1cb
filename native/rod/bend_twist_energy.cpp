#include "rod/bend_twist_energy.hpp"

#include "model/stencil_config.hpp"
#include "rod/bend_twist_stencil.hpp"

namespace bendit {
namespace {

// A zero stiffness component is floored at this fraction of the stencil's largest, so the series
// weight tends to its limit (that strain weighing nothing) instead of dividing by zero.
constexpr double kStiffnessFloor = 1e-12;

Eigen::Vector3d floored(const Eigen::Vector3d& stiffness) {
  return stiffness.cwiseMax(kStiffnessFloor * stiffness.maxCoeff());
}

}  // namespace

Eigen::Vector3d stencil_stiffness(const Model& m, const PoseParams& p, int k) {
  const BendTwistStencil& st = m.stencils()[k];
  return 0.5 * (p.edge_stiffness.row(st.e.edge).tail<3>() + p.edge_stiffness.row(st.f.edge).tail<3>()).transpose();
}

Eigen::Matrix3d stencil_weight(const Model& m, const PoseParams& p, int k) {
  const StencilHalves& h = m.stencil_halves(k);
  const Eigen::Vector3d raw = stencil_stiffness(m, p, k);
  // Along a straight wire the halves add up to the stencil's lengths; a stencil without any
  // stiffness weighs nothing.
  if (h.straight || !(raw.maxCoeff() > 0)) return raw.cwiseQuotient(m.stencil_lengths(k)).asDiagonal();
  const Eigen::Vector3d stiffness = floored(raw);
  const Eigen::Matrix3d compliance = h.ge * h.len_e.cwiseQuotient(stiffness).asDiagonal() * h.ge.transpose() +
                                     h.gf * h.len_f.cwiseQuotient(stiffness).asDiagonal() * h.gf.transpose();
  return compliance.inverse();
}

Eigen::Matrix3d stencil_weight_slope(const Model& m, const PoseParams& p, int k, const Eigen::Matrix3d& weight,
                                     int c) {
  const StencilHalves& h = m.stencil_halves(k);
  const Eigen::Vector3d raw = stencil_stiffness(m, p, k);
  if (h.straight || !(raw.maxCoeff() > 0)) {  // stencil_weight's diagonal
    Eigen::Matrix3d d = Eigen::Matrix3d::Zero();
    d(c, c) = 0.5 / m.stencil_lengths(k)[c];
    return d;
  }
  const Eigen::Vector3d all = floored(raw);
  const double stiffness = all[c];
  // dS = -S dC S, dC = -sum_h len_h,c / k_c^2 g_h,c g_h,c^T (g_h,c: column c of G_h); each
  // edge's k_c enters the stencil's mean with 1/2.
  const Eigen::Matrix3d d_compliance = (h.len_e[c] * h.ge.col(c) * h.ge.col(c).transpose() +
                                        h.len_f[c] * h.gf.col(c) * h.gf.col(c).transpose()) /
                                       (stiffness * stiffness);
  return 0.5 * weight * d_compliance * weight;
}

double bend_twist_energy(const Model& m, const State& s, const PoseParams& p) {
  double energy = 0;
  for (int k = 0; k < static_cast<int>(m.stencils().size()); ++k) {
    Eigen::Vector2d kappa;
    double twist;
    stencil_strains(stencil_config(m, s, k), kappa, twist);
    const Eigen::Vector3d d = Eigen::Vector3d(kappa[0], kappa[1], twist) - m.rest_strain(k);
    energy += 0.5 * d.dot(stencil_weight(m, p, k) * d);
  }
  return energy;
}

void add_bend_twist_gradient(const Model& m, const State& s, const PoseParams& p, Eigen::VectorXd& g,
                             const std::vector<int>* only) {
  const int count = only ? static_cast<int>(only->size()) : static_cast<int>(m.stencils().size());
  for (int i = 0; i < count; ++i) {
    const int k = only ? (*only)[i] : i;
    const BendTwistStencil& st = m.stencils()[k];
    Vec11 local;
    stencil_energy_derivatives(stencil_config(m, s, k), stencil_weight(m, p, k), m.rest_strain(k), &local, nullptr);
    if (st.e.sign != 1 || st.f.sign != 1) apply_angle_signs(st, local);
    const auto dofs = stencil_dofs(m, st);
    for (int a = 0; a < 11; ++a) g[dofs[a]] += local[a];
  }
}

void add_bend_twist_hessian(const Model& m, const State& s, const PoseParams& p, HessianAssembler& h,
                            HessianKind kind) {
  Mat11 local;
  for (int k = 0; k < static_cast<int>(m.stencils().size()); ++k) {
    const BendTwistStencil& st = m.stencils()[k];
    stencil_energy_derivatives(stencil_config(m, s, k), stencil_weight(m, p, k), m.rest_strain(k), nullptr, &local,
                               kind == HessianKind::Convex);
    if (st.e.sign != 1 || st.f.sign != 1) apply_angle_signs(st, local);
    const auto dofs = stencil_dofs(m, st);
    h.add_block(dofs.data(), 11, local.data(), 11);
  }
}

void add_bend_twist_stiffness_jacobian(const Model& m, const State& s, const PoseParams& p,
                                       std::vector<Eigen::Triplet<double>>& out, int column0) {
  for (int k = 0; k < static_cast<int>(m.stencils().size()); ++k) {
    const BendTwistStencil& st = m.stencils()[k];
    const StencilKinematics kin = stencil_kinematics(stencil_config(m, s, k), false);
    const Eigen::Vector3d d = Eigen::Vector3d(kin.kappa[0], kin.kappa[1], kin.twist) - m.rest_strain(k);
    const Eigen::Matrix3d weight = stencil_weight(m, p, k);
    const auto dofs = stencil_dofs(m, st);
    for (int kind = 0; kind < 3; ++kind) {
      // The gradient sum_c alpha_c grad s_c with alpha = S d changes by (dS/dk d)_c grad s_c.
      const Eigen::Vector3d d_alpha = stencil_weight_slope(m, p, k, weight, kind) * d;
      Vec11 col = d_alpha[0] * kin.dkappa[0] + d_alpha[1] * kin.dkappa[1] + d_alpha[2] * kin.dtwist;
      apply_angle_signs(st, col);
      for (const int edge : {st.e.edge, st.f.edge})
        for (int a = 0; a < 11; ++a) out.emplace_back(dofs[a], column0 + 4 * edge + 1 + kind, col[a]);
    }
  }
}

StencilStrainGradient stencil_strain_gradient(const Model& m, const State& s, int k) {
  const BendTwistStencil& st = m.stencils()[k];
  const StencilKinematics kin = stencil_kinematics(stencil_config(m, s, k), false);
  StencilStrainGradient out{Eigen::Vector3d(kin.kappa[0], kin.kappa[1], kin.twist),
                            {kin.dkappa[0], kin.dkappa[1], kin.dtwist}, stencil_dofs(m, st)};
  for (Vec11& g : out.grad) apply_angle_signs(st, g);
  return out;
}

Eigen::Vector3d stencil_moment(const Model& m, const State& s, const PoseParams& p, int k) {
  Eigen::Vector2d kappa;
  double twist;
  stencil_strains(stencil_config(m, s, k), kappa, twist);
  return stencil_weight(m, p, k) * (Eigen::Vector3d(kappa[0], kappa[1], twist) - m.rest_strain(k));
}

}  // namespace bendit
