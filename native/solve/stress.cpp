#include "solve/stress.hpp"

#include <cmath>

#include "rod/bend_twist_energy.hpp"

namespace bendit {

VonMises::VonMises(const Material& mat) {
  const double inertia = 3.141592653589793 * std::pow(mat.radius, 4) / 4;
  bend = mat.radius / inertia / mat.yield_strength;
  twist = std::sqrt(3.0) * mat.radius / (2 * inertia) / mat.yield_strength;
  axial = 1 / (mat.area() * mat.yield_strength);
}

Eigen::Vector4d VonMises::gradient(const Eigen::Vector4d& load) const {
  const double r = ratio(load);
  if (r <= 0) return Eigen::Vector4d::Zero();
  const double n = normal(load), mb = std::hypot(load[0], load[1]);
  Eigen::Vector4d d_normal = Eigen::Vector4d::Zero();  // d sigma_n / d load
  if (mb > 0) d_normal.head<2>() = bend / mb * load.head<2>();
  d_normal[3] = axial * ((load[3] > 0) - (load[3] < 0));
  Eigen::Vector4d out = n / r * d_normal;
  out[2] += twist * twist * load[2] / r;
  return out;
}

namespace {

bool rigid(const Model& m, int edge) {
  for (const int node : m.edge_nodes()[edge])
    for (int c = 0; c < 3; ++c)
      if (!m.fixed_dofs()[3 * node + c]) return false;
  return true;
}

}  // namespace

StencilAxial stencil_axial(const Model& m, const State& s, const PoseParams& p, int k) {
  const BendTwistStencil& st = m.stencils()[k];
  const std::array<int, 2> edges = {st.e.edge, st.f.edge};
  StencilAxial out;
  for (int h = 0; h < 2; ++h) {
    const int own = edges[h], other = edges[1 - h];
    out.edge[h] = !rigid(m, own) ? own : !rigid(m, other) ? other : -1;
    if (out.edge[h] < 0) continue;
    const auto& n = m.edge_nodes()[out.edge[h]];
    const double length = (s.q.segment<3>(3 * n[1]) - s.q.segment<3>(3 * n[0])).norm();
    out.force[h] = p.edge_stiffness(out.edge[h], 0) * (length / m.rest_edge_length()[out.edge[h]] - 1);
  }
  return out;
}

HalfLoads half_loads(const Model& m, int k, const Eigen::Vector3d& moment, const Eigen::Vector2d& axial) {
  const StencilHalves& h = m.stencil_halves(k);
  HalfLoads out;  // a straight stencil's G_h are I exactly: both rows are M
  out.row(0) << (h.ge.transpose() * moment).transpose(), axial[0];
  out.row(1) << (h.gf.transpose() * moment).transpose(), axial[1];
  return out;
}

HalfLoads section_load(const Model& m, const State& s, const PoseParams& p, int k) {
  return half_loads(m, k, stencil_moment(m, s, p, k), stencil_axial(m, s, p, k).force);
}

Eigen::MatrixX4d section_loads(const Model& m, const State& s, const PoseParams& p) {
  Eigen::MatrixX4d loads(2 * static_cast<int>(m.stencils().size()), 4);
  for (int k = 0; 2 * k < loads.rows(); ++k) loads.middleRows<2>(2 * k) = section_load(m, s, p, k);
  return loads;
}

namespace {

// A half edge's reading in its own material frame, and back: a stencil's f frame is turned by
// its frame_offset (model.hpp), which turns the reading's bending components (w.m2, -w.m1).
Eigen::Vector3d turned(const Eigen::Vector3d& moment, double angle) {
  const double c = std::cos(angle), s = std::sin(angle);
  return Eigen::Vector3d(c * moment[0] + s * moment[1], -s * moment[0] + c * moment[1], moment[2]);
}

}  // namespace

Eigen::MatrixX4d junction_sums(const Model& m, Eigen::MatrixX4d loads) {
  for (const JunctionHalf& half : m.junction_halves()) {
    // Row i in the first row's sense, in the edge's own frame; the map back is its transpose.
    const auto offset = [&](size_t i) { return half.rows[i] % 2 ? m.frame_offset(half.rows[i] / 2) : 0.0; };
    const auto sensed = [&](size_t i, const Eigen::Vector3d& moment) {
      return Eigen::Vector3d(moment[0], half.sign[i] * moment[1], moment[2]);
    };
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (size_t i = 0; i < half.rows.size(); ++i)
      sum += sensed(i, turned(loads.row(half.rows[i]).head<3>().transpose(), -offset(i)));
    for (size_t i = 0; i < half.rows.size(); ++i)
      loads.row(half.rows[i]).head<3>() = turned(sensed(i, sum), offset(i)).transpose();
  }
  return loads;
}

Eigen::VectorXd node_stress_ratio(const Model& m, const State& s, const PoseParams& p) {
  const VonMises vm(m.material());
  const Eigen::MatrixX4d raw = section_loads(m, s, p), loads = junction_sums(m, raw);
  Eigen::VectorXd node = Eigen::VectorXd::Zero(m.num_nodes());
  for (int row = 0; row < loads.rows(); ++row) {
    const int n = m.stencils()[row / 2].nodes[1];
    node[n] = std::max(node[n], vm.ratio(loads.row(row).transpose()));
  }
  for (const ClampWall& w : m.clamp_walls()) node[w.node] = std::max(node[w.node], vm.ratio(w.load(raw)));
  return node;
}

}  // namespace bendit
