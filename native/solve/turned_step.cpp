#include "solve/turned_step.hpp"

#include <cmath>

#include "rod/frames.hpp"

namespace bendit {

Eigen::VectorXd turned_step(const Model& m, const Eigen::VectorXd& q, const Eigen::VectorXd& step, double alpha) {
  Eigen::VectorXd out = q + alpha * step;
  for (int r = 0; r < m.num_rods(); ++r) {
    const std::vector<int>& nodes = m.rod_nodes(r);
    for (size_t i = 0; i + 1 < nodes.size(); ++i) {
      const int a = 3 * nodes[i], b = 3 * nodes[i + 1];
      const Vec3 e = q.segment<3>(b) - q.segment<3>(a);
      const Vec3 de = step.segment<3>(b) - step.segment<3>(a);
      const double ee = e.squaredNorm();
      const Vec3 w = alpha * e.cross(de) / ee;  // rotation vector
      const double angle = w.norm();
      const Vec3 turned = angle > 0 ? Vec3(std::cos(angle) * e + std::sin(angle) * (w / angle).cross(e)) : e;
      out.segment<3>(b) = out.segment<3>(a) + (1 + alpha * e.dot(de) / ee) * turned;
    }
  }
  // A node shared with an earlier rod (a joint) is rebuilt again along this one, which agrees
  // to first order; supports are put back, a second-order change.
  for (int d = 0; d < m.num_dofs(); ++d)
    if (m.fixed_dofs()[d]) out[d] = q[d];
  return out;
}

}  // namespace bendit
