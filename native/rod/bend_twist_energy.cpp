#include "rod/bend_twist_energy.hpp"

#include "model/stencil_config.hpp"
#include "rod/bend_twist_stencil.hpp"

namespace bendit {
namespace {

struct StencilStiffness {
  double b1, b2, t;
};

StencilStiffness stencil_stiffness(const PoseParams& p, const BendTwistStencil& st) {
  const auto ke = p.edge_stiffness.row(st.e.edge), kf = p.edge_stiffness.row(st.f.edge);
  return {0.5 * (ke[1] + kf[1]), 0.5 * (ke[2] + kf[2]), 0.5 * (ke[3] + kf[3])};
}

// The stencil's energy weights: stiffness over the length each strain is spread over.
Eigen::Vector3d weights(const Model& m, const StencilStiffness& ks, int k) {
  return Eigen::Vector3d(ks.b1, ks.b2, ks.t).cwiseQuotient(m.stencil_lengths(k));
}

Eigen::Vector3d stencil_rest(const Model& m, int k) {
  return Eigen::Vector3d(m.rest_curvature()(k, 0), m.rest_curvature()(k, 1), m.rest_twist()[k]);
}

}  // namespace

double bend_twist_energy(const Model& m, const State& s, const PoseParams& p) {
  double energy = 0;
  for (int k = 0; k < static_cast<int>(m.stencils().size()); ++k) {
    Eigen::Vector2d kappa;
    double twist;
    stencil_strains(stencil_config(m, s, k), kappa, twist);
    const StencilStiffness ks = stencil_stiffness(p, m.stencils()[k]);
    const Eigen::Vector2d dk = kappa - m.rest_curvature().row(k).transpose();
    const double dm = twist - m.rest_twist()[k];
    const Eigen::Vector3d l = m.stencil_lengths(k);
    energy += 0.5 * (ks.b1 * dk[0] * dk[0] / l[0] + ks.b2 * dk[1] * dk[1] / l[1] + ks.t * dm * dm / l[2]);
  }
  return energy;
}

void add_bend_twist_gradient(const Model& m, const State& s, const PoseParams& p, Eigen::VectorXd& g,
                             const std::vector<int>* only) {
  const int count = only ? static_cast<int>(only->size()) : static_cast<int>(m.stencils().size());
  for (int i = 0; i < count; ++i) {
    const int k = only ? (*only)[i] : i;
    const BendTwistStencil& st = m.stencils()[k];
    const StencilStiffness ks = stencil_stiffness(p, st);
    Vec11 local;
    stencil_energy_derivatives(stencil_config(m, s, k), weights(m, ks, k), stencil_rest(m, k), &local, nullptr);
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
    const StencilStiffness ks = stencil_stiffness(p, st);
    stencil_energy_derivatives(stencil_config(m, s, k), weights(m, ks, k), stencil_rest(m, k), nullptr, &local,
                               kind == HessianKind::Convex);
    if (st.e.sign != 1 || st.f.sign != 1) apply_angle_signs(st, local);
    const auto dofs = stencil_dofs(m, st);
    h.add_block(dofs.data(), 11, local.data(), 11);
  }
}

void add_bend_twist_stiffness_jacobian(const Model& m, const State& s,
                                       std::vector<Eigen::Triplet<double>>& out, int column0) {
  for (int k = 0; k < static_cast<int>(m.stencils().size()); ++k) {
    const BendTwistStencil& st = m.stencils()[k];
    const StencilKinematics kin = stencil_kinematics(stencil_config(m, s, k), false);
    const Eigen::Vector2d dk = kin.kappa - m.rest_curvature().row(k).transpose();
    const double dm = kin.twist - m.rest_twist()[k];
    // Each edge's stiffness enters the stencil average with weight 1/2.
    const Eigen::Vector3d w = 0.5 * m.stencil_lengths(k).cwiseInverse();
    std::array<Vec11, 3> cols = {w[0] * dk[0] * kin.dkappa[0], w[1] * dk[1] * kin.dkappa[1],
                                 w[2] * dm * kin.dtwist};
    const auto dofs = stencil_dofs(m, st);
    for (int kind = 0; kind < 3; ++kind) {
      apply_angle_signs(st, cols[kind]);
      for (const int edge : {st.e.edge, st.f.edge})
        for (int a = 0; a < 11; ++a) out.emplace_back(dofs[a], column0 + 4 * edge + 1 + kind, cols[kind][a]);
    }
  }
}

StencilStrainGradient stencil_strain_gradient(const Model& m, const State& s, const PoseParams& p, int k) {
  const BendTwistStencil& st = m.stencils()[k];
  const StencilKinematics kin = stencil_kinematics(stencil_config(m, s, k), false);
  const StencilStiffness ks = stencil_stiffness(p, st);
  StencilStrainGradient out{Eigen::Vector3d(kin.kappa[0], kin.kappa[1], kin.twist),
                            Eigen::Vector3d(ks.b1, ks.b2, ks.t), {kin.dkappa[0], kin.dkappa[1], kin.dtwist},
                            stencil_dofs(m, st)};
  for (Vec11& g : out.grad) apply_angle_signs(st, g);
  return out;
}

Eigen::Vector3d stencil_moment(const Model& m, const State& s, const PoseParams& p, int k) {
  Eigen::Vector2d kappa;
  double twist;
  stencil_strains(stencil_config(m, s, k), kappa, twist);
  const StencilStiffness ks = stencil_stiffness(p, m.stencils()[k]);
  return Eigen::Vector3d(ks.b1 * (kappa[0] - m.rest_curvature()(k, 0)), ks.b2 * (kappa[1] - m.rest_curvature()(k, 1)),
                         ks.t * (twist - m.rest_twist()[k]))
      .cwiseQuotient(m.stencil_lengths(k));
}

}  // namespace bendit
