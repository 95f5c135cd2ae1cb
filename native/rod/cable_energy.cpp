#include "rod/cable_energy.hpp"

#include <algorithm>
#include <array>

#include "rod/dual2.hpp"
#include "rod/frames.hpp"

namespace bendit {
namespace {

// One edge's part of a standoff arm: R(t, m1, m2) arm, as a function of (x_a, x_b, theta) of
// that edge, with its Jacobian and (if asked) its Hessian per coordinate.
struct ArmPart {
  Vec3 arm;
  Eigen::Matrix<double, 3, 7> jacobian;
  std::array<Eigen::Matrix<double, 7, 7>, 3> hessian;
};

// Position and Jacobian only, in closed form at the chart origin: dt/de = (I - t t^T)/|e|,
// dm_i/de = -t m_i^T / |e| (parallel transport), dm1/dtheta = m2, dm2/dtheta = -m1.
ArmPart arm_part_first_order(const Model& m, const State& s, const ArmFrame& f) {
  const auto& en = m.edge_nodes()[f.edge];
  const Vec3 xa = s.q.segment<3>(3 * en[0]), xb = s.q.segment<3>(3 * en[1]);
  const double len = (xb - xa).norm();
  const Vec3 t = s.tangent.row(f.edge).transpose();
  const Vec3 d1 = s.ref_d1.row(f.edge).transpose();
  Vec3 m1, m2;
  material_frame(d1, Vec3(t.cross(d1)), s.q[m.theta_dof(f.edge)], m1, m2);
  ArmPart part;
  part.arm = f.arm[0] * t + f.arm[1] * m1 + f.arm[2] * m2;
  const Mat3 d_de = (f.arm[0] * (Mat3::Identity() - t * t.transpose()) - f.arm[1] * t * m1.transpose() -
                     f.arm[2] * t * m2.transpose()) / len;
  part.jacobian << -d_de, d_de, f.arm[1] * m2 - f.arm[2] * m1;
  return part;
}

// The same with its exact Hessian. The arm depends on the edge vector e = x_b - x_a and theta
// only, so its dual numbers run over those 4 inputs (a third of the cost over all 7) and the
// Hessian maps to (x_a, x_b, theta) by d e = d x_b - d x_a.
ArmPart arm_part(const Model& m, const State& s, const ArmFrame& f) {
  using D4 = Dual2<4>;
  const auto& en = m.edge_nodes()[f.edge];
  const Vec3 xa = s.q.segment<3>(3 * en[0]), xb = s.q.segment<3>(3 * en[1]);
  Vec3T<D4> d;
  for (int c = 0; c < 3; ++c) d[c] = D4::variable(xb[c] - xa[c], c);
  const D4 th = D4::variable(s.q[m.theta_dof(f.edge)], 3);
  const Vec3T<D4> t = d / sqrt(d.dot(d));
  const Vec3T<D4> t0 = s.tangent.row(f.edge).transpose().cast<D4>();
  const Vec3T<D4> d1 = parallel_transport(Vec3T<D4>(s.ref_d1.row(f.edge).transpose().cast<D4>()), t0, t);
  const Vec3T<D4> d2 = t.cross(d1);
  Vec3T<D4> m1, m2;
  material_frame(d1, d2, th, m1, m2);
  const Vec3T<D4> arm = D4(f.arm[0]) * t + D4(f.arm[1]) * m1 + D4(f.arm[2]) * m2;
  ArmPart part;
  for (int c = 0; c < 3; ++c) {
    part.arm[c] = arm[c].v;
    const Eigen::Vector4d& g = arm[c].g;
    part.jacobian.block<1, 3>(c, 0) = -g.head<3>().transpose();
    part.jacobian.block<1, 3>(c, 3) = g.head<3>().transpose();
    part.jacobian(c, 6) = g[3];
    const Eigen::Matrix4d& h = arm[c].h;
    const Mat3 hee = h.topLeftCorner<3, 3>();
    const Vec3 het = h.topRightCorner<3, 1>();
    part.hessian[c] << hee, -hee, -het, -hee, hee, het, -het.transpose(), het.transpose(), h(3, 3);
  }
  return part;
}

// x_node + sum_k w_k R_k arm_k over the point's frames. Dofs: the node's, then each frame's
// (x_a, x_b, theta); a dof may repeat (the node is an end of each edge): its entries add up.
RoutePoint arm_point(const Model& m, const State& s, const CablePoint& cp, bool with_hessian) {
  const int n = 3 + 7 * cp.num_frames;
  RoutePoint rp;
  rp.dofs = {3 * cp.node, 3 * cp.node + 1, 3 * cp.node + 2};
  rp.position = s.q.segment<3>(3 * cp.node);
  rp.jacobian = Eigen::Matrix<double, 3, Eigen::Dynamic>::Zero(3, n);
  rp.jacobian.leftCols<3>().setIdentity();
  if (with_hessian)
    for (auto& h : rp.hessian) h = Eigen::MatrixXd::Zero(n, n);
  for (int k = 0; k < cp.num_frames; ++k) {
    const ArmFrame& f = cp.frames[k];
    const auto& en = m.edge_nodes()[f.edge];
    for (const int node : en)
      for (int c = 0; c < 3; ++c) rp.dofs.push_back(3 * node + c);
    rp.dofs.push_back(m.theta_dof(f.edge));
    const ArmPart part = with_hessian ? arm_part(m, s, f) : arm_part_first_order(m, s, f);
    const int at = 3 + 7 * k;
    rp.position += f.weight * part.arm;
    rp.jacobian.middleCols<7>(at) = f.weight * part.jacobian;
    if (with_hessian)
      for (int c = 0; c < 3; ++c) rp.hessian[c].block<7, 7>(at, at) = f.weight * part.hessian[c];
  }
  return rp;
}

struct Route {
  std::vector<RoutePoint> points;  // wire points; the anchor is appended as a constant
  std::vector<Vec3> positions;     // all route points including the anchor
};

Route build_route(const Model& m, const State& s, const PoseParams& p, int c, bool with_hessian) {
  Route r;
  for (const auto& cp : m.cables()[c].points) {
    r.points.push_back(route_point(m, s, cp, with_hessian));
    r.positions.push_back(r.points.back().position);
  }
  r.positions.push_back(p.anchors.row(c).transpose());
  return r;
}

// dL/dp for every route point (including the anchor as the last one).
std::vector<Vec3> length_gradient(const std::vector<Vec3>& pts) {
  std::vector<Vec3> g(pts.size(), Vec3::Zero());
  for (size_t k = 0; k + 1 < pts.size(); ++k) {
    const Vec3 u = (pts[k + 1] - pts[k]).normalized();
    g[k] -= u;
    g[k + 1] += u;
  }
  return g;
}

Mat3 segment_hessian(const Vec3& a, const Vec3& b) {
  const Vec3 d = b - a;
  const double len = d.norm();
  const Vec3 u = d / len;
  return (Mat3::Identity() - u * u.transpose()) / len;
}

// dL/dq as a sparse list (dof, value) for cable c.
void add_length_gradient(const Route& r, double scale, Eigen::VectorXd& g) {
  const std::vector<Vec3> dl = length_gradient(r.positions);
  for (size_t j = 0; j < r.points.size(); ++j) {
    const Eigen::VectorXd local = r.points[j].jacobian.transpose() * dl[j];
    for (size_t a = 0; a < r.points[j].dofs.size(); ++a) g[r.points[j].dofs[a]] += scale * local[a];
  }
}

}  // namespace

RoutePoint route_point(const Model& m, const State& s, const CablePoint& cp, bool with_hessian) {
  if (cp.num_frames > 0) return arm_point(m, s, cp, with_hessian);
  RoutePoint rp;
  rp.position = s.q.segment<3>(3 * cp.node);
  rp.dofs = {3 * cp.node, 3 * cp.node + 1, 3 * cp.node + 2};
  rp.jacobian = Eigen::Matrix3d::Identity();
  return rp;
}

Eigen::VectorXd cable_lengths(const Model& m, const State& s, const PoseParams& p) {
  Eigen::VectorXd lengths(m.num_cables());
  for (int c = 0; c < m.num_cables(); ++c) {
    const Route r = build_route(m, s, p, c, false);
    double len = 0;
    for (size_t k = 0; k + 1 < r.positions.size(); ++k) len += (r.positions[k + 1] - r.positions[k]).norm();
    lengths[c] = len;
  }
  return lengths;
}

double cable_energy(const Model& m, const State& s, const PoseParams& p) {
  return p.tensions.dot(cable_lengths(m, s, p));
}

void add_cable_gradient(const Model& m, const State& s, const PoseParams& p, Eigen::VectorXd& g) {
  for (int c = 0; c < m.num_cables(); ++c) add_length_gradient(build_route(m, s, p, c, false), p.tensions[c], g);
}

void add_cable_hessian(const Model& m, const State& s, const PoseParams& p, HessianAssembler& h,
                       HessianKind kind) {
  // Convex: the segments' part only, without the curvature of the standoff arms.
  const bool arm_curvature = kind == HessianKind::Exact;
  for (int c = 0; c < m.num_cables(); ++c) {
    const Route r = build_route(m, s, p, c, arm_curvature);
    const std::vector<Vec3> dl = length_gradient(r.positions);
    const int np = static_cast<int>(r.points.size());
    // One block per segment k -> k+1 (k + 1 == np: the anchor), holding point k's arm
    // curvature too: the Hessian couples neighbouring route points only.
    // At most two points of kPointDofs each (11 distinct): the blocks live on the stack (this
    // runs every Newton step).
    constexpr int kPointDofs = 17, kDistinct = 22;
    using Local = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kDistinct, kDistinct>;
    using Block = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kPointDofs, kPointDofs>;
    for (int k = 0; k < np; ++k) {
      const int last = std::min(k + 1, np - 1);
      std::array<int, 2 * kPointDofs> dofs{};
      std::array<std::array<int, kPointDofs>, 2> where{};  // local index of each point's dofs
      int n = 0;
      for (int j = k; j <= last; ++j)
        for (size_t a = 0; a < r.points[j].dofs.size(); ++a) {
          const int d = r.points[j].dofs[a];
          const int at = static_cast<int>(std::find(dofs.begin(), dofs.begin() + n, d) - dofs.begin());
          where[j - k][a] = at;
          if (at == n) dofs[n++] = d;
        }
      Local local = Local::Zero(n, n);
      const auto add_pair = [&](int j, int l, const Mat3& kk) {
        const Block block = r.points[j].jacobian.transpose() * kk * r.points[l].jacobian;
        for (int a = 0; a < block.rows(); ++a)
          for (int b = 0; b < block.cols(); ++b) local(where[j - k][a], where[l - k][b]) += block(a, b);
      };
      const Mat3 kseg = segment_hessian(r.positions[k], r.positions[k + 1]);
      add_pair(k, k, kseg);
      if (k + 1 < np) {
        add_pair(k + 1, k + 1, kseg);
        add_pair(k, k + 1, -kseg);
        add_pair(k + 1, k, -kseg);
      }
      if (r.points[k].hessian[0].size() != 0) {
        const int nd = static_cast<int>(r.points[k].dofs.size());
        for (int cc = 0; cc < 3; ++cc)
          for (int a = 0; a < nd; ++a)
            for (int b = 0; b < nd; ++b) local(where[0][a], where[0][b]) += dl[k][cc] * r.points[k].hessian[cc](a, b);
      }
      local *= p.tensions[c];
      h.add_block(dofs.data(), n, local.data(), n);
    }
  }
}

void add_cable_tension_jacobian(const Model& m, const State& s, const PoseParams& p,
                                std::vector<Eigen::Triplet<double>>& out, int column0) {
  for (int c = 0; c < m.num_cables(); ++c) {
    Eigen::VectorXd g = Eigen::VectorXd::Zero(m.num_dofs());
    add_length_gradient(build_route(m, s, p, c, false), 1.0, g);
    for (int d = 0; d < g.size(); ++d)
      if (g[d] != 0) out.emplace_back(d, column0 + c, g[d]);
  }
}

void add_cable_anchor_jacobian(const Model& m, const State& s, const PoseParams& p,
                               std::vector<Eigen::Triplet<double>>& out, int column0) {
  for (int c = 0; c < m.num_cables(); ++c) {
    const Route r = build_route(m, s, p, c, false);
    const RoutePoint& last = r.points.back();
    // d2(tau L)/dq dA = -tau J_last^T K(p_last, A)
    const Mat3 k = segment_hessian(r.positions[r.points.size() - 1], r.positions.back());
    const Eigen::MatrixXd block = -p.tensions[c] * last.jacobian.transpose() * k;
    for (int a = 0; a < block.rows(); ++a)
      for (int b = 0; b < 3; ++b) out.emplace_back(last.dofs[a], column0 + 3 * c + b, block(a, b));
  }
}

}  // namespace bendit
