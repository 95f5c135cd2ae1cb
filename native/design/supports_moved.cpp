#include "design/supports_moved.hpp"

#include "rod/frames.hpp"

namespace bendit {

State with_supports_of(const Model& m, const State& rest, const State& s) {
  Eigen::VectorXd q = s.q;
  const int nx = 3 * m.num_nodes();
  for (int d = 0; d < nx; ++d)
    if (m.fixed_dofs()[d]) q[d] = rest.q[d];
  State out = m.moved_state(s, q);
  for (int e = 0; e < m.num_edges(); ++e) {
    const int d = m.theta_dof(e);
    if (!m.fixed_dofs()[d]) continue;
    const Vec3 t = out.tangent.row(e).transpose();
    out.q[d] = signed_angle(Vec3(out.ref_d1.row(e).transpose()), Vec3(rest.ref_d1.row(e).transpose()), t);
  }
  return m.moved_state(out, out.q);
}

}  // namespace bendit
