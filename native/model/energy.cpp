#include "model/energy.hpp"

#include "rod/bend_twist_energy.hpp"
#include "rod/cable_energy.hpp"
#include "rod/stretch_energy.hpp"

namespace bendit {

double total_energy(const Model& m, const State& s, const PoseParams& p) {
  double work = 0;
  for (int i = 0; i < m.num_nodes(); ++i) work += p.node_forces.row(i).dot(s.q.segment<3>(3 * i));
  return stretch_energy(m, s, p) + bend_twist_energy(m, s, p) + cable_energy(m, s, p) - work;
}

Eigen::VectorXd total_gradient(const Model& m, const State& s, const PoseParams& p) {
  Eigen::VectorXd g = Eigen::VectorXd::Zero(m.num_dofs());
  add_stretch_gradient(m, s, p, g);
  add_bend_twist_gradient(m, s, p, g);
  add_cable_gradient(m, s, p, g);
  for (int i = 0; i < m.num_nodes(); ++i) g.segment<3>(3 * i) -= p.node_forces.row(i).transpose();
  return g;
}

void assemble_hessian(const Model& m, const State& s, const PoseParams& p, HessianAssembler& h,
                      HessianKind kind) {
  h.begin();
  add_stretch_hessian(m, s, p, h, kind);
  add_bend_twist_hessian(m, s, p, h, kind);
  add_cable_hessian(m, s, p, h, kind);
  h.finish();
}

}  // namespace bendit
