#include "model/model.hpp"

#include <algorithm>
#include <functional>
#include <numeric>
#include <stdexcept>
#include <string>

#include "rod/bend_twist_stencil.hpp"
#include "rod/frames.hpp"
#include "model/stencil_config.hpp"

namespace bendit {
namespace {

int find_root(std::vector<int>& parent, int i) {
  while (parent[i] != i) i = parent[i] = parent[parent[i]];
  return i;
}

// An edge's material components of a turn w: (w.m2, -w.m1, w.t), the order of its strains.
Mat3 material_components(const Vec3& d1, const Vec3& d2, double theta, const Vec3& t) {
  Vec3 m1, m2;
  material_frame(d1, d2, theta, m1, m2);
  Mat3 p;
  p.row(0) = m2.transpose();
  p.row(1) = -m1.transpose();
  p.row(2) = t.transpose();
  return p;
}

// G_e, G_f of StencilHalves at rest: J w is the strains' change as edge f and its material
// frame turn by w about x1 (x2 moves by w x f, theta_f by w.t_f in the time-parallel chart).
// Where the wire runs straight (most nodes of a template's legs) both are I but for round-off.
void half_edge_maps(const StencilConfig& c, StencilHalves& halves) {
  const Vec3 f = c.x2 - c.x1, te = (c.x1 - c.x0).normalized(), tf = f.normalized();
  constexpr double kStraight = 1e-14;  // 1 - cos: a turn of 1.4e-7 rad, a weight off by 1e-14
  halves.straight = 1 - te.dot(tf) < kStraight && 1 - c.d1e.dot(c.d1f) < kStraight && c.theta_e == c.theta_f;
  if (halves.straight) return;
  const StencilKinematics kin = stencil_kinematics(c, false);
  const std::array<const Vec11*, 3> grad = {&kin.dkappa[0], &kin.dkappa[1], &kin.dtwist};
  Mat3 j;
  for (int r = 0; r < 3; ++r) j.row(r) = (f.cross(Vec3(grad[r]->segment<3>(6))) + (*grad[r])[10] * tf).transpose();
  halves.ge = j * material_components(c.d1e, c.d2e, c.theta_e, te).transpose();
  halves.gf = j * material_components(c.d1f, c.d2f, c.theta_f, tf).transpose();
}

// The edge at a rod end, oriented towards (into) or away from (out of) that end node.
struct EndEdge {
  EdgeUse use;
  int other_node;
};

EndEdge end_edge(const Model& m, const RodEnd& end, bool into_end) {
  const auto& nodes = m.rod_nodes(end.rod);
  const auto& edges = m.rod_edges(end.rod);
  const int last = static_cast<int>(edges.size()) - 1;
  if (end.at_end) return {{edges[last], into_end ? 1 : -1}, nodes[nodes.size() - 2]};
  return {{edges[0], into_end ? -1 : 1}, nodes[1]};
}

}  // namespace

Model::Model(const ModelInput& input) : input_(input), material_(input.material) {
  build_topology(input);
  build_rest_quantities();
  build_supports(input);
  build_cables(input);
}

void Model::build_topology(const ModelInput& input) {
  std::vector<int> first_local;  // offset of each rod's local nodes
  int total = 0;
  for (const auto& rod : input.rods) {
    if (rod.rows() < 2) throw std::invalid_argument("a rod needs at least 2 points");
    first_local.push_back(total);
    total += static_cast<int>(rod.rows());
  }
  std::vector<int> parent(total);
  std::iota(parent.begin(), parent.end(), 0);
  const auto local_of = [&](const RodEnd& end) {
    const int n = static_cast<int>(input.rods.at(end.rod).rows());
    return first_local[end.rod] + (end.at_end ? n - 1 : 0);
  };
  for (const auto& joint : input.joints) {
    if (local_of(joint.a) == local_of(joint.b)) throw std::invalid_argument("a joint connects an end to itself");
    const int a = find_root(parent, local_of(joint.a)), b = find_root(parent, local_of(joint.b));
    parent[std::max(a, b)] = std::min(a, b);
  }
  // The ends at each joined node, in the order the joints name them: the junctions, in the
  // order of their first joint (a two-end junction's stencil runs from its joint's a to b).
  std::vector<std::vector<RodEnd>> ends_at(total);
  std::vector<int> junction_roots;
  for (const auto& joint : input.joints)
    for (const RodEnd& end : {joint.a, joint.b}) {
      const int root = find_root(parent, local_of(end));
      auto& ends = ends_at[root];
      if (ends.empty()) junction_roots.push_back(root);
      const auto same = [&](const RodEnd& e) { return e.rod == end.rod && e.at_end == end.at_end; };
      if (std::none_of(ends.begin(), ends.end(), same)) ends.push_back(end);
    }
  std::vector<int> global(total, -1);
  std::vector<Vec3> positions;
  rod_nodes_.resize(input.rods.size());
  for (size_t r = 0; r < input.rods.size(); ++r) {
    for (int j = 0; j < input.rods[r].rows(); ++j) {
      const int root = find_root(parent, first_local[r] + j);
      if (global[root] < 0) {
        global[root] = static_cast<int>(positions.size());
        positions.push_back(input.rods[r].row(j).transpose());
      }
      rod_nodes_[r].push_back(global[root]);
    }
  }
  rest_positions_.resize(static_cast<Eigen::Index>(positions.size()), 3);
  for (size_t i = 0; i < positions.size(); ++i) rest_positions_.row(i) = positions[i].transpose();

  rod_edges_.resize(input.rods.size());
  for (size_t r = 0; r < input.rods.size(); ++r) {
    const auto& nodes = rod_nodes_[r];
    for (size_t j = 0; j + 1 < nodes.size(); ++j) {
      rod_edges_[r].push_back(static_cast<int>(edge_nodes_.size()));
      edge_nodes_.push_back({nodes[j], nodes[j + 1]});
    }
    for (size_t j = 1; j + 1 < nodes.size(); ++j) {
      const int e = rod_edges_[r][j - 1];
      stencils_.push_back({{nodes[j - 1], nodes[j], nodes[j + 1]}, {e, 1}, {e + 1, 1}});
    }
  }
  const size_t first_joint = stencils_.size();
  stencil_junction_.assign(first_joint, -1);
  for (const int root : junction_roots) add_junction(ends_at[root], input.supports);
  num_joints_ = stencils_.size() - first_joint;
}

// A stencil for every pair of the ends joined at one node: a rigid hub, which a moment crosses
// from one end to any other without turning a third (place_halves sizes the pairs' half edges
// so that they stand for it). Two ends give one stencil, as any node of a rod. A clamp on an end
// there holds the hub: each other end bends from it alone, so only the pairs with that end stay.
void Model::add_junction(const std::vector<RodEnd>& ends, const std::vector<SupportInput>& supports) {
  const int junction = ends.size() > 2 ? static_cast<int>(junction_edges_.size()) : -1;
  if (junction >= 0) junction_edges_.emplace_back();
  const auto node_of = [&](const RodEnd& end) {
    return end.at_end ? static_cast<int>(rod_nodes_[end.rod].size()) - 1 : 0;
  };
  std::vector<bool> clamped(ends.size(), false);
  for (size_t i = 0; i < ends.size(); ++i)
    for (const auto& s : supports)
      clamped[i] = clamped[i] || (s.type == SupportType::Clamp && s.rod == ends[i].rod && s.node == node_of(ends[i]));
  // The hub held: each end pairs with one clamped end only (a second would count its half twice).
  const size_t holder = ends.size() > 2 ? static_cast<size_t>(std::find(clamped.begin(), clamped.end(), true) -
                                                              clamped.begin())
                                        : ends.size();
  const bool held = holder < ends.size();
  const int shared = node_index(ends.front().rod, node_of(ends.front()));
  for (size_t i = 0; i < ends.size(); ++i) {
    if (junction >= 0) junction_edges_.back().push_back(end_edge(*this, ends[i], true).use.edge);
    for (size_t j = i + 1; j < ends.size(); ++j) {
      if (held && i != holder && j != holder) continue;
      const EndEdge in = end_edge(*this, ends[i], true);
      const EndEdge out = end_edge(*this, ends[j], false);
      stencils_.push_back({{in.other_node, shared, out.other_node}, in.use, out.use});
      stencil_junction_.push_back(junction);
    }
  }
  if (junction < 0) return;
  // Each end edge's half as the junction's stencils read it (node_stress_ratio sums them).
  for (const int edge : junction_edges_.back()) {
    JunctionHalf half;
    for (int k = static_cast<int>(stencils_.size()) - 1; k >= 0 && stencil_junction_[k] == junction; --k) {
      const BendTwistStencil& st = stencils_[k];
      if (st.e.edge != edge && st.f.edge != edge) continue;
      half.rows.push_back(2 * k + (st.e.edge == edge ? 0 : 1));
      half.sign.push_back(st.e.edge == edge ? st.e.sign : st.f.sign);
    }
    const int first = half.sign.front();
    for (int& s : half.sign) s *= first;  // relative to the first
    junction_halves_.push_back(std::move(half));
  }
}

void Model::build_rest_quantities() {
  const int ne = num_edges();
  State rest;
  rest.q = Eigen::VectorXd::Zero(num_dofs());
  for (int i = 0; i < num_nodes(); ++i) rest.q.segment<3>(3 * i) = rest_positions_.row(i);
  rest.tangent.resize(ne, 3);
  rest.ref_d1.resize(ne, 3);
  rest_edge_length_.resize(ne);
  for (int e = 0; e < ne; ++e) {
    const Vec3 d = rest_positions_.row(edge_nodes_[e][1]) - rest_positions_.row(edge_nodes_[e][0]);
    rest_edge_length_[e] = d.norm();
    if (!(rest_edge_length_[e] > 0)) throw std::invalid_argument("zero-length edge " + std::to_string(e));
    rest.tangent.row(e) = d.normalized().transpose();
  }
  build_rest_frames(rest);
  const int ns = static_cast<int>(stencils_.size());
  rest.ref_twist = Eigen::VectorXd::Zero(ns);
  rest_curvature_.resize(ns, 2);
  rest_twist_.resize(ns);
  voronoi_length_.resize(ns);
  halves_.assign(ns, StencilHalves());
  frame_offset_.assign(ns, 0.0);
  for (int k = 0; k < ns; ++k) {
    rest.ref_twist[k] = reference_twist(*this, rest, k);
    // A junction's rest frames come round its cycle of pairs: two ends' may disagree by up to
    // half a turn, where the stencil's averaged material frame vanishes. Its f frame turns back.
    if (stencil_junction_[k] >= 0) frame_offset_[k] = -rest.ref_twist[k];
    const StencilConfig c = stencil_config(*this, rest, k);
    Eigen::Vector2d kappa;
    double twist;
    stencil_strains(c, kappa, twist);
    rest_curvature_.row(k) = kappa.transpose();
    rest_twist_[k] = twist;
    half_edge_maps(c, halves_[k]);
  }
  rest_d1_ = rest.ref_d1;
}

// Space-parallel rest frames: within a rod, and across joints from the rod already framed, so
// adjacent frames agree everywhere (the averaged-frame curvature of a joint stencil assumes it).
void Model::build_rest_frames(State& rest) const {
  std::vector<int> edge_rod(num_edges()), edge_local(num_edges());
  for (int r = 0; r < num_rods(); ++r)
    for (size_t j = 0; j < rod_edges_[r].size(); ++j) {
      edge_rod[rod_edges_[r][j]] = r;
      edge_local[rod_edges_[r][j]] = static_cast<int>(j);
    }
  const auto tangent = [&](int e) { return Vec3(rest.tangent.row(e).transpose()); };
  const auto transport = [&](const Vec3& d1, const Vec3& from, const Vec3& to) {
    if (from.dot(to) < -1 + 1e-12) throw std::invalid_argument("rest shape folds back on itself");
    const Vec3 d = parallel_transport(d1, from, to);
    return Vec3((d - d.dot(to) * to).normalized());
  };
  std::vector<bool> framed(num_rods(), false);
  const auto propagate = [&](int rod, int seed, const Vec3& d1) {
    const auto& edges = rod_edges_[rod];
    rest.ref_d1.row(edges[seed]) = d1.transpose();
    for (size_t j = seed + 1; j < edges.size(); ++j)
      rest.ref_d1.row(edges[j]) =
          transport(rest.ref_d1.row(edges[j - 1]).transpose(), tangent(edges[j - 1]), tangent(edges[j])).transpose();
    for (int j = seed - 1; j >= 0; --j)
      rest.ref_d1.row(edges[j]) =
          transport(rest.ref_d1.row(edges[j + 1]).transpose(), tangent(edges[j + 1]), tangent(edges[j])).transpose();
    framed[rod] = true;
  };
  const size_t first_joint = stencils_.size() - num_joints_;
  for (int root = 0; root < num_rods(); ++root) {
    if (framed[root]) continue;
    propagate(root, 0, any_normal(tangent(rod_edges_[root][0])));
    for (bool changed = true; changed;) {
      changed = false;
      for (size_t k = first_joint; k < stencils_.size(); ++k) {
        const EdgeUse& e = stencils_[k].e;
        const EdgeUse& f = stencils_[k].f;
        const Vec3 te = e.sign * tangent(e.edge), tf = f.sign * tangent(f.edge);
        const int re = edge_rod[e.edge], rf = edge_rod[f.edge];
        if (framed[re] && !framed[rf]) {
          propagate(rf, edge_local[f.edge], transport(rest.ref_d1.row(e.edge).transpose(), te, tf));
          changed = true;
        } else if (framed[rf] && !framed[re]) {
          propagate(re, edge_local[e.edge], transport(rest.ref_d1.row(f.edge).transpose(), tf, te));
          changed = true;
        }
      }
    }
  }
}

void Model::build_supports(const ModelInput& input) {
  fixed_.assign(num_dofs(), false);
  const auto fix_node = [&](int node) { for (int c = 0; c < 3; ++c) fixed_[3 * node + c] = true; };
  std::vector<int> clamp_node_of_edge(num_edges(), -1);
  for (const auto& s : input.supports) {
    const auto& nodes = rod_nodes_.at(s.rod);
    const int n = static_cast<int>(nodes.size());
    if (s.node < 0 || s.node >= n) throw std::invalid_argument("support node out of range");
    fix_node(nodes[s.node]);
    if (s.type == SupportType::Clamp) {
      const int local_edge = s.node < n - 1 ? s.node : n - 2;
      fix_node(nodes[s.node < n - 1 ? s.node + 1 : s.node - 1]);
      const int edge = rod_edges_[s.rod][local_edge];
      fixed_[theta_dof(edge)] = true;
      clamp_node_of_edge[edge] = nodes[s.node];
    }
  }
  place_clamp_walls(clamp_node_of_edge);
  place_free_ends(clamp_node_of_edge);
}

// A wall for each clamp: the stencil next to its rigid edge's far node reads the load there.
void Model::place_clamp_walls(const std::vector<int>& clamp_node_of_edge) {
  for (size_t k = 0; k < stencils_.size(); ++k) {
    const auto& st = stencils_[k];
    const int ce = clamp_node_of_edge[st.e.edge], cf = clamp_node_of_edge[st.f.edge];
    if ((ce < 0) == (cf < 0) || ce == st.nodes[1] || cf == st.nodes[1]) continue;  // not a wall's near stencil
    walls_.push_back(clamp_wall(static_cast<int>(k), ce >= 0 ? st.e.edge : st.f.edge, clamp_node_of_edge));
  }
}

// End edges no other stencil continues and no clamp holds (place_halves).
void Model::place_free_ends(const std::vector<int>& clamp_node_of_edge) {
  std::vector<int> uses(num_edges(), 0);
  for (const auto& st : stencils_)
    for (const int edge : {st.e.edge, st.f.edge}) ++uses[edge];
  std::vector<bool> free_end(num_edges());
  for (int edge = 0; edge < num_edges(); ++edge) free_end[edge] = uses[edge] == 1 && clamp_node_of_edge[edge] < 0;
  place_halves(clamp_node_of_edge, free_end);
}

// Each stencil's half edges: the lengths its bending and twist spread over.
//
// A clamp holds its node and the edge beside it rigid, so the wire bends only from that edge's
// far node on. With the usual Voronoi lengths (half of each edge) the half edge next to the
// clamp node counts for nothing and the wall sits half an edge into the wire: a cantilever
// comes out short by h/2, its tip deflection low by 3h/(2L). A stencil sharing a rigid edge
// therefore counts that edge whole when it sits at the edge's far node (it stands for the
// bending from the clamp on) and not at all when it sits at the clamp node (its other edge is
// a cantilever from there): the wall is at the clamp node, and the error is O(h²).
//
// A torque at a free end (a cable on a standoff there) twists the end edge's outer half too,
// which no stencil's Voronoi length covers: the end edge's frame would turn as the wire half an
// edge in, too stiff by h/(2L) (first order). The end stencil's twist counts that half as well.
// Its bending is left alone: a free end's moment vanishes under forces, and an arc bent by an
// end moment keeps its nodes on the circle. A clamped end edge, or one a joint's stencil
// continues, is not free.
//
// With the wall at the clamp node the error is O(h²), but its constant is large (a beam clamped
// at both ends 1.6 % too stiff at thirty edges): the wire next to the rigid edge bends too
// little. So the first free edge after the rigid one gives kNearWallShare of itself to the
// stencil at the rigid edge (which counts it whole) and the rest to the next stencil; on an
// interior clamp's other side (its node's own stencil counts the rigid edge not at all) it
// gives kClampNodeShare to the clamp node's stencil. The two lengths sum as before, so a torque
// still twists the wire by exactly T L / GJ; the errors' constants fall 5 to 15 times
// (docs/measurements.md, "The clamp's wall shares"). The price: a uniform moment no longer
// bends the nodes beside a wall onto its circle (O(h²) off it).
void Model::place_halves(const std::vector<int>& clamp_node_of_edge, const std::vector<bool>& free_end) {
  twist_length_.resize(voronoi_length_.size());
  const std::vector<WallShare> walls = wall_shares(clamp_node_of_edge);
  for (size_t k = 0; k < stencils_.size(); ++k) {
    const auto& st = stencils_[k];
    const auto share = [&](int edge) {
      const int clamp = clamp_node_of_edge[edge];
      if (clamp >= 0) return clamp == st.nodes[1] ? 0.0 : rest_edge_length_[edge];
      const WallShare& w = walls[edge];
      return (w.stencil == static_cast<int>(k) ? w.share : 1 - w.share) * rest_edge_length_[edge];
    };
    double be = share(st.e.edge), bf = share(st.f.edge);
    if (be + bf <= 0) {  // between two rigid edges nothing bends
      be = 0.5 * rest_edge_length_[st.e.edge];
      bf = 0.5 * rest_edge_length_[st.f.edge];
    }
    double te = be + (free_end[st.e.edge] ? 0.5 * rest_edge_length_[st.e.edge] : 0.0);
    double tf = bf + (free_end[st.f.edge] ? 0.5 * rest_edge_length_[st.f.edge] : 0.0);
    if (stencil_junction_[k] >= 0) {
      const double hub = hub_scale(junction_edges_[stencil_junction_[k]], share, be, bf);
      be *= hub, bf *= hub, te *= hub, tf *= hub;
    }
    halves_[k].len_e = Eigen::Vector3d(be, be, te);
    halves_[k].len_f = Eigen::Vector3d(bf, bf, tf);
    voronoi_length_[k] = be + bf;
    twist_length_[k] = te + tf;
  }
}

// Per edge, the stencil at a clamp that the edge is the first free one after, with the share of
// the edge that stencil takes (the other stencil holding the edge takes the rest): at the far
// node of the rigid edge kNearWallShare, at the clamp node itself (an interior clamp's other
// side, a ring's joint at its clamp) kClampNodeShare. Only in a plain chain: two stencils hold
// the edge, neither at a junction, and no other clamp claims it; elsewhere {-1, 0.5}.
std::vector<WallShare> Model::wall_shares(const std::vector<int>& clamp_node_of_edge) const {
  std::vector<WallShare> shares(num_edges());
  std::vector<int> uses(num_edges(), 0), claims(num_edges(), 0);
  std::vector<bool> at_junction(num_edges(), false);
  for (size_t k = 0; k < stencils_.size(); ++k)
    for (const int edge : {stencils_[k].e.edge, stencils_[k].f.edge}) {
      ++uses[edge];
      at_junction[edge] = at_junction[edge] || stencil_junction_[k] >= 0;
    }
  for (size_t k = 0; k < stencils_.size(); ++k) {
    const auto& st = stencils_[k];
    const int ce = clamp_node_of_edge[st.e.edge], cf = clamp_node_of_edge[st.f.edge];
    if ((ce < 0) == (cf < 0)) continue;  // no rigid edge, or two
    const int free_edge = ce >= 0 ? st.f.edge : st.e.edge;
    const bool at_clamp_node = (ce >= 0 ? ce : cf) == st.nodes[1];
    shares[free_edge] = {static_cast<int>(k), at_clamp_node ? kClampNodeShare : kNearWallShare};
    ++claims[free_edge];
  }
  for (int edge = 0; edge < num_edges(); ++edge)
    if (claims[edge] != 1 || uses[edge] != 2 || at_junction[edge]) shares[edge] = WallShare{};
  return shares;
}

// A junction's pair (e, f) stands for two half edges meeting at a rigid hub that the other
// ends' halves hold too: eliminating the hub's turn from the star of half edges (compliance c_m
// each, in proportion to their lengths) leaves the complete graph of pairs with compliance
// c_e c_f sum_m 1 / c_m, exact for a round wire's isotropic bending, and twist within its ratio
// GJ / EI. Where a clamp holds the hub (a half of length 0), the pairs keep their own halves.
double Model::hub_scale(const std::vector<int>& edges, const std::function<double(int)>& share, double be,
                        double bf) {
  double inverse = 0;
  for (const int edge : edges) {
    const double s = share(edge);
    if (!(s > 0)) return 1.0;
    inverse += 1 / s;
  }
  return be * bf * inverse / (be + bf);
}

// The wall of the clamp whose rigid edge `rigid` stencil `near` shares: with the near stencil's
// node c1 from the wall and the next one's c2, the moment at the wall is extrapolated as
// (c2 M1 - c1 M2) / (c2 - c1), exact where it varies linearly (a tip-loaded cantilever).
ClampWall Model::clamp_wall(int near, int rigid, const std::vector<int>& clamp_node_of_edge) const {
  const auto& st = stencils_[near];
  const int other = st.e.edge == rigid ? st.f.edge : st.e.edge;
  ClampWall w;
  w.node = clamp_node_of_edge[rigid];
  const auto row = [](int stencil, const BendTwistStencil& sj, int edge) {
    return 2 * stencil + (sj.e.edge == edge ? 0 : 1);  // its half edge on `edge`
  };
  w.near = w.next = row(near, st, rigid);
  for (size_t j = 0; j < stencils_.size(); ++j) {
    const auto& sj = stencils_[j];
    if (static_cast<int>(j) == near || (sj.e.edge != other && sj.f.edge != other) || sj.nodes[1] == st.nodes[1] ||
        clamp_node_of_edge[sj.e.edge] >= 0 || clamp_node_of_edge[sj.f.edge] >= 0)
      continue;
    const double c1 = rest_edge_length_[rigid];
    const double c2 = c1 + rest_edge_length_[other];
    w.next = row(static_cast<int>(j), sj, other);
    // A half edge reads the stencil's moment M as G_h^T M: from the shared edge's reading to
    // the rigid edge's at the near stencil. A stencil that runs an edge backwards sees its frame
    // as (m1, -m2, -t) and its moment turned round, so its M_2 flips: next's reading takes
    // near's sense first.
    const StencilHalves& h = halves_[near];
    const bool rigid_is_e = st.e.edge == rigid;
    const auto sign_on = [&](const BendTwistStencil& s) { return s.e.edge == other ? s.e.sign : s.f.sign; };
    const Eigen::Vector3d sense(1.0, sign_on(st) * sign_on(sj), 1.0);
    w.turn = (rigid_is_e ? h.ge : h.gf).transpose() * (rigid_is_e ? h.gf : h.ge).transpose().inverse() *
             sense.asDiagonal();
    w.a = c2 / (c2 - c1);
    w.b = -c1 / (c2 - c1);
    break;
  }
  return w;
}

void Model::build_cables(const ModelInput& input) {
  std::vector<bool> theta_used(num_edges(), false);
  for (const auto& st : stencils_) theta_used[st.e.edge] = theta_used[st.f.edge] = true;
  for (const auto& cable_in : input.cables) {
    Cable cable;
    for (const auto& p : cable_in.points) {
      const auto& nodes = rod_nodes_.at(p.rod);
      const int n = static_cast<int>(nodes.size());
      if (p.node < 0 || p.node >= n) throw std::invalid_argument("cable point node out of range");
      CablePoint cp;
      cp.node = nodes[p.node];
      if (p.offset.norm() > 0) {
        for (const auto& [local_edge, weight] : arm_frames(p.rod, p.node)) {
          ArmFrame& f = cp.frames[cp.num_frames++];
          f.edge = rod_edges_[p.rod][local_edge];
          f.weight = weight;
          const auto& en = edge_nodes_[f.edge];
          const Vec3 t = (rest_positions_.row(en[1]) - rest_positions_.row(en[0])).normalized();
          const Vec3 m1 = rest_d1_.row(f.edge).transpose();
          f.arm = Vec3(p.offset.dot(t), p.offset.dot(m1), p.offset.dot(t.cross(m1)));
          theta_used[f.edge] = true;
        }
      }
      // Two locations can meet at one node (guides moved to a template's end): the cable passes
      // that point once, as a zero-length segment has no direction to differentiate.
      const auto same_offset = [&](const CablePoint& a) {
        for (int k = 0; k < cp.num_frames; ++k)
          if (a.frames[k].arm != cp.frames[k].arm) return false;
        return true;
      };
      const bool repeats = !cable.points.empty() && cable.points.back().node == cp.node &&
                           cable.points.back().same_arm(cp) && same_offset(cable.points.back());
      if (!repeats) cable.points.push_back(cp);
    }
    cables_.push_back(cable);
  }
  // An angle no energy depends on has no stiffness: hold it.
  for (int e = 0; e < num_edges(); ++e)
    if (!theta_used[e]) fixed_[theta_dof(e)] = true;
}

// The edges a standoff arm at local node `node` of `rod` turns with, and their shares: inside a
// rod the rotation at a node interpolated between its two edges' (each turns as its midpoint
// does; one edge's frame alone had turned an arm at mid-span h/L too far under a uniform
// moment). A rod's end node turns with its end edge (a free end's edge twists as its end does;
// its bend lags by half an edge, h/(2L); extrapolating from the last two edges overshot both),
// and a clamp's node with its rigid edge; the far node of that edge blends it with the next.
std::vector<std::pair<int, double>> Model::arm_frames(int rod, int node) const {
  const auto& edges = rod_edges_[rod];
  const int ne = static_cast<int>(edges.size());
  const auto len = [&](int local) { return rest_edge_length_[edges[local]]; };
  const bool clamped = std::any_of(input_.supports.begin(), input_.supports.end(), [&](const SupportInput& s) {
    return s.type == SupportType::Clamp && s.rod == rod && s.node == node;
  });
  if (clamped || ne == 1) return {{node < ne ? node : ne - 1, 1.0}};  // its rigid edge (build_supports)
  if (node > 0 && node < ne) {
    const double a = len(node - 1), b = len(node);
    return {{node - 1, b / (a + b)}, {node, a / (a + b)}};
  }
  return {{node == 0 ? 0 : ne - 1, 1.0}};
}

Eigen::MatrixX4d Model::default_stiffness() const {
  Eigen::MatrixX4d k(num_edges(), 4);
  k.col(0).setConstant(material_.stretching_stiffness());
  k.col(1).setConstant(material_.bending_stiffness());
  k.col(2).setConstant(material_.bending_stiffness());
  k.col(3).setConstant(material_.twisting_stiffness());
  return k;
}

Eigen::MatrixX3d Model::self_weight(const Eigen::Vector3d& gravity) const {
  Eigen::MatrixX3d f = Eigen::MatrixX3d::Zero(num_nodes(), 3);
  const double line_density = material_.density * material_.area();
  for (int e = 0; e < num_edges(); ++e) {
    const Vec3 half = 0.5 * line_density * rest_edge_length_[e] * gravity;
    f.row(edge_nodes_[e][0]) += half.transpose();
    f.row(edge_nodes_[e][1]) += half.transpose();
  }
  return f;
}

PoseParams Model::default_params() const {
  PoseParams p;
  p.node_forces = Eigen::MatrixX3d::Zero(num_nodes(), 3);
  p.edge_stiffness = default_stiffness();
  p.tensions = Eigen::VectorXd::Zero(num_cables());
  p.anchors = Eigen::MatrixX3d::Zero(num_cables(), 3);
  for (int c = 0; c < num_cables(); ++c)
    p.anchors.row(c) = rest_positions_.row(cables_[c].points.front().node);
  return p;
}

State Model::rest_state() const {
  State s;
  s.q = Eigen::VectorXd::Zero(num_dofs());
  for (int i = 0; i < num_nodes(); ++i) s.q.segment<3>(3 * i) = rest_positions_.row(i);
  s.tangent.resize(num_edges(), 3);
  for (int e = 0; e < num_edges(); ++e)
    s.tangent.row(e) =
        (rest_positions_.row(edge_nodes_[e][1]) - rest_positions_.row(edge_nodes_[e][0])).normalized();
  s.ref_d1 = rest_d1_;
  s.ref_twist.resize(static_cast<Eigen::Index>(stencils_.size()));
  for (int k = 0; k < s.ref_twist.size(); ++k) s.ref_twist[k] = reference_twist(*this, s, k);
  return s;
}

State Model::moved_state(const State& from, const Eigen::VectorXd& q) const {
  State s;
  s.q = q;
  s.tangent.resize(num_edges(), 3);
  s.ref_d1.resize(num_edges(), 3);
  for (int e = 0; e < num_edges(); ++e) {
    const Vec3 t = (q.segment<3>(3 * edge_nodes_[e][1]) - q.segment<3>(3 * edge_nodes_[e][0])).normalized();
    const Vec3 t_old = from.tangent.row(e).transpose();
    Vec3 d1 = parallel_transport(Vec3(from.ref_d1.row(e).transpose()), t_old, t);
    d1 = (d1 - d1.dot(t) * t).normalized();
    s.tangent.row(e) = t.transpose();
    s.ref_d1.row(e) = d1.transpose();
  }
  s.ref_twist.resize(from.ref_twist.size());
  for (int k = 0; k < s.ref_twist.size(); ++k)
    s.ref_twist[k] = unwrap_near(reference_twist(*this, s, k), from.ref_twist[k]);
  return s;
}

}  // namespace bendit
