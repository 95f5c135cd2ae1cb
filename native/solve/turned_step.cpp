#include "solve/turned_step.hpp"

#include <cmath>

#include "rod/frames.hpp"

namespace bendit {

Eigen::VectorXd turned_step(const Model& m, const Eigen::VectorXd& q, const Eigen::VectorXd& step, double alpha) {
  Eigen::VectorXd out = q + alpha * step;
  for (int r = 0; r < m.num_rods(); ++r) {
    const std::vector<int>& nodes = m.rod_nodes(r);
    // Each edge's departure from its linear update, summed along the rod from where its first
    // node went (an earlier rod may have moved it): small steps then give the linear step to
    // round-off, since the sum is of small terms, not of positions.
    const auto linear = [&](int d) { return Vec3(q.segment<3>(d) + alpha * step.segment<3>(d)); };
    Vec3 offset = out.segment<3>(3 * nodes[0]) - linear(3 * nodes[0]);
    for (size_t i = 0; i + 1 < nodes.size(); ++i) {
      const int a = 3 * nodes[i], b = 3 * nodes[i + 1];
      const Vec3 e = q.segment<3>(b) - q.segment<3>(a);
      const Vec3 de = step.segment<3>(b) - step.segment<3>(a);
      const double ee = e.squaredNorm();
      const double stretch = 1 + alpha * e.dot(de) / ee;
      const Vec3 w = alpha * e.cross(de) / ee;  // rotation vector
      const double angle = w.norm();
      if (angle > 0) {
        // stretch (cos a e + sin a k x e) - (stretch e + a k x e), with cos a - 1 = -2 sin^2(a/2)
        const Vec3 side = (w / angle).cross(e);
        const double half = std::sin(0.5 * angle);
        offset += stretch * (-2 * half * half) * e + (stretch * std::sin(angle) - angle) * side;
      }
      out.segment<3>(b) = linear(b) + offset;
    }
  }
  // A node shared with an earlier rod (a joint) is rebuilt again along this one, which agrees
  // to first order; supports are put back, a second-order change.
  for (int d = 0; d < m.num_dofs(); ++d)
    if (m.fixed_dofs()[d]) out[d] = q[d];
  return out;
}

}  // namespace bendit
