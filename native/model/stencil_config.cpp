#include "model/stencil_config.hpp"

namespace bendit {

// Reference frame of an edge as seen along a stencil (reversed edges flip t and d2).
void stencil_frame(const State& s, const EdgeUse& use, Vec3& d1, Vec3& d2) {
  const Vec3 t = s.tangent.row(use.edge).transpose();
  d1 = s.ref_d1.row(use.edge).transpose();
  d2 = use.sign * t.cross(d1);
}

StencilConfig stencil_config(const Model& m, const State& s, int k) {
  const BendTwistStencil& st = m.stencils()[k];
  StencilConfig c;
  c.x0 = s.q.segment<3>(3 * st.nodes[0]);
  c.x1 = s.q.segment<3>(3 * st.nodes[1]);
  c.x2 = s.q.segment<3>(3 * st.nodes[2]);
  stencil_frame(s, st.e, c.d1e, c.d2e);
  stencil_frame(s, st.f, c.d1f, c.d2f);
  c.theta_e = st.e.sign * s.q[m.theta_dof(st.e.edge)];
  c.theta_f = st.f.sign * s.q[m.theta_dof(st.f.edge)] + m.frame_offset(k);
  c.ref_twist = s.ref_twist[k];
  return c;
}

// Reference twist of stencil k: angle from the transported d1 of e to the d1 of f.
double reference_twist(const Model& m, const State& s, int k) {
  const BendTwistStencil& st = m.stencils()[k];
  Vec3 d1e, d2e, d1f, d2f;
  stencil_frame(s, st.e, d1e, d2e);
  stencil_frame(s, st.f, d1f, d2f);
  const Vec3 te = st.e.sign * s.tangent.row(st.e.edge).transpose();
  const Vec3 tf = st.f.sign * s.tangent.row(st.f.edge).transpose();
  return signed_angle(Vec3(parallel_transport(d1e, te, tf)), d1f, tf);
}

std::array<int, 11> stencil_dofs(const Model& m, const BendTwistStencil& st) {
  std::array<int, 11> d{};
  for (int n = 0; n < 3; ++n)
    for (int c = 0; c < 3; ++c) d[3 * n + c] = 3 * st.nodes[n] + c;
  d[9] = m.theta_dof(st.e.edge);
  d[10] = m.theta_dof(st.f.edge);
  return d;
}

// Local (stencil) angles are sign * global angles.
void apply_angle_signs(const BendTwistStencil& st, Vec11& g) {
  g[9] *= st.e.sign;
  g[10] *= st.f.sign;
}

void apply_angle_signs(const BendTwistStencil& st, Mat11& h) {
  h.row(9) *= st.e.sign;
  h.col(9) *= st.e.sign;
  h.row(10) *= st.f.sign;
  h.col(10) *= st.f.sign;
}

}  // namespace bendit
