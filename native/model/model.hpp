// The assembled wire model: global degrees of freedom, rest quantities, energy stencils.
//
// Degrees of freedom q = [x_0 .. x_{N-1} (3 each), theta_0 .. theta_{M-1} (1 per edge)].
// Rod ends joined by a joint share one node (exact elimination of the shared position);
// a bend-twist stencil across the joint transfers moments with the wire's own stiffness,
// so a joint behaves like the continuous wire it replaces.
#pragma once
#include <Eigen/Core>
#include <array>
#include <functional>
#include <vector>

#include "model/model_input.hpp"

namespace bendit {

// Bumped whenever a change to the mechanics changes equilibria (caches of simulated responses,
// such as the template database, name it and rebuild). 2: clamp walls at the clamp node;
// 3: curvatures measure the turning angle (bend_twist_stencil.cpp); 4: a free end twists to
// its end (Model::place_free_ends); 5: a stencil's stiffness is its two half edges' in series,
// each in its own frame (StencilHalves); 6: three or more joined ends meet at a rigid hub
// (Model::add_junction, hub_scale); 7: the first free edge after a clamp's rigid one gives
// most of itself to the stencil at the rigid edge (Model::place_halves, kNearWallShare).
inline constexpr int kMechanicsRevision = 7;

// The share of the first free edge after a clamp's rigid edge that goes to the stencil at the
// rigid edge's far node, and on the clamp node's other side to the clamp node's own stencil
// (Model::place_halves says why and what they measure).
inline constexpr double kNearWallShare = 0.9;
inline constexpr double kClampNodeShare = 0.4;

// An edge as seen from a stencil: `sign` = -1 when the stencil traverses it backwards.
struct EdgeUse {
  int edge = 0;
  int sign = 1;
};

struct BendTwistStencil {
  std::array<int, 3> nodes{};  // x0 -> x1 -> x2 along the stencil
  EdgeUse e, f;                // e: x0->x1, f: x1->x2
};

// The share of an edge next to a clamp that one of its two stencils takes (Model::place_halves).
struct WallShare {
  int stencil = -1;
  double share = 0.5;
};

// A clamp's wall: the section load there, extrapolated linearly from the two stencils nearest to it.
// A stencil's moment is the wire's at its node, and the nearest sits at the far end of the
// clamp's rigid edge, an edge from the wall: read there, a cantilever's root stress was h/L low.
// Both are read on the edge the two stencils share and the result turned into the rigid edge's
// frame: where the near node is a sharp corner, its moment read on the rigid edge and the next
// one's on the shared edge differ by the corner's turn, not by the load: the wall of an L frame
// a node from its clamp would read 2.3 times its stress.
struct ClampWall {
  int node = 0;            // the clamp node
  int near = 0, next = 0;  // rows of the section loads (solve/stress.hpp: two per stencil)
  double a = 1, b = 0;     // wall load = a L(near) + b turn L(next)
  // From the shared edge's material components to the rigid edge's at the near stencil.
  Eigen::Matrix3d turn = Eigen::Matrix3d::Identity();
  // The wall's section load (M_1, M_2, M_t, N) from the stencils' half edges' (section_loads).
  Eigen::Vector4d load(const Eigen::MatrixX4d& stencil_loads) const {
    Eigen::Vector4d out;
    out << a * stencil_loads.row(near).head<3>().transpose() + b * turn * stencil_loads.row(next).head<3>().transpose(),
        a * stencil_loads(near, 3) + b * stencil_loads(next, 3);
    return out;
  }
  // d(wall load . d) / d L(next).
  Eigen::Vector4d next_slope(const Eigen::Vector4d& d) const {
    Eigen::Vector4d out;
    out << b * turn.transpose() * d.head<3>(), b * d[3];
    return out;
  }
};

// A stencil's two half edges at rest, which its strains s = (kappa_1, kappa_2, twist) bend and
// twist in series. A relative turn w of the edges' frames changes the strains by J w, and
// turns half edge h by its share w_h in its own material components P_h w_h = (w.m2, -w.m1,
// w.t); the shares carry one moment. The strains' stiffness is therefore
// S = (sum_h G_h diag(len_h / k) G_h^T)^-1 with G_h = J P_h^T: diagonal (k / l) along a
// straight wire, where G_h = I, but at a sharp corner one edge's twist is the other's bending.
struct StencilHalves {
  bool straight = true;  // collinear at rest, frames agreeing: G_e = G_f = I, S diagonal
  Eigen::Matrix3d ge = Eigen::Matrix3d::Identity(), gf = Eigen::Matrix3d::Identity();
  Eigen::Vector3d len_e = Eigen::Vector3d::Zero(), len_f = Eigen::Vector3d::Zero();  // bending, bending, twist
};

// One end edge's half at a junction of three or more ends, as the junction's stencils read it:
// their section load rows (solve/stress.hpp: two per stencil) and each row's sense relative to
// the first (-1 where its stencil runs the edge the other way: its M_2 reads flipped).
struct JunctionHalf {
  std::vector<int> rows;
  std::vector<int> sign;
};

// An edge whose material frame a standoff arm turns with, and its share of the arm's turn.
struct ArmFrame {
  int edge = -1;
  double weight = 0;                              // the shares of a point sum to 1
  Eigen::Vector3d arm = Eigen::Vector3d::Zero();  // the arm's components in (t, m1, m2) at rest
};

struct CablePoint {
  int node = 0;
  // The arm turns with a blend of its node's two edges' frames (Model::arm_frames); none: the
  // point is on the centreline.
  int num_frames = 0;
  std::array<ArmFrame, 2> frames{};
  bool same_arm(const CablePoint& o) const {
    if (num_frames != o.num_frames) return false;
    for (int k = 0; k < num_frames; ++k)
      if (frames[k].edge != o.frames[k].edge || frames[k].weight != o.frames[k].weight) return false;
    return true;
  }
};

struct Cable {
  std::vector<CablePoint> points;  // attachment first, then guides; anchor comes last
};

// Everything that may change between poses and optimiser iterations.
struct PoseParams {
  Eigen::MatrixX3d node_forces;     // dead loads (gravity, masses, point loads), N per node
  Eigen::MatrixX4d edge_stiffness;  // [k_s, k_b1, k_b2, k_t] per edge
  Eigen::VectorXd tensions;         // N per cable
  Eigen::MatrixX3d anchors;         // anchor position per cable
};

// Configuration plus the time-parallel reference frames it is expressed in.
struct State {
  Eigen::VectorXd q;
  Eigen::MatrixX3d tangent;    // unit tangent per edge (of q)
  Eigen::MatrixX3d ref_d1;     // reference director per edge, normal to tangent
  Eigen::VectorXd ref_twist;   // accumulated reference twist per stencil
};

class Model {
 public:
  explicit Model(const ModelInput& input);

  int num_nodes() const { return static_cast<int>(rest_positions_.rows()); }
  int num_edges() const { return static_cast<int>(edge_nodes_.size()); }
  int num_dofs() const { return 3 * num_nodes() + num_edges(); }
  int theta_dof(int edge) const { return 3 * num_nodes() + edge; }
  int num_rods() const { return static_cast<int>(rod_nodes_.size()); }
  int num_cables() const { return static_cast<int>(cables_.size()); }

  int node_index(int rod, int local_node) const { return rod_nodes_[rod][local_node]; }
  const std::vector<int>& rod_nodes(int rod) const { return rod_nodes_[rod]; }
  const std::vector<int>& rod_edges(int rod) const { return rod_edges_[rod]; }

  const Material& material() const { return material_; }
  // The description this model was assembled from (design stages rebuild it with new rest rods).
  const ModelInput& input() const { return input_; }
  const Eigen::MatrixX3d& rest_positions() const { return rest_positions_; }
  const std::vector<std::array<int, 2>>& edge_nodes() const { return edge_nodes_; }
  const std::vector<BendTwistStencil>& stencils() const { return stencils_; }
  const std::vector<Cable>& cables() const { return cables_; }
  const Eigen::VectorXd& rest_edge_length() const { return rest_edge_length_; }
  const Eigen::Matrix<double, Eigen::Dynamic, 2>& rest_curvature() const { return rest_curvature_; }
  const Eigen::VectorXd& rest_twist() const { return rest_twist_; }
  // Stencil k's strains at rest (kappa_1, kappa_2, twist).
  Eigen::Vector3d rest_strain(int k) const {
    return Eigen::Vector3d(rest_curvature_(k, 0), rest_curvature_(k, 1), rest_twist_[k]);
  }
  const Eigen::VectorXd& voronoi_length() const { return voronoi_length_; }
  // Lengths stencil k's bending and twisting strains are spread over: (l, l, l_twist). At a
  // free end l_twist also counts the end edge's outer half (place_free_ends).
  Eigen::Vector3d stencil_lengths(int k) const {
    return Eigen::Vector3d(voronoi_length_[k], voronoi_length_[k], twist_length_[k]);
  }
  const StencilHalves& stencil_halves(int k) const { return halves_[k]; }
  // A constant turn of stencil k's f material frame (0 but at junctions of 3+ ends, where it
  // lines the pair's rest frames up).
  double frame_offset(int k) const { return frame_offset_[k]; }
  const std::vector<bool>& fixed_dofs() const { return fixed_; }
  const std::vector<ClampWall>& clamp_walls() const { return walls_; }
  const std::vector<JunctionHalf>& junction_halves() const { return junction_halves_; }

  // Round-wire stiffness of every edge (method.md Eq. 1).
  Eigen::MatrixX4d default_stiffness() const;
  // Self-weight of the wire as dead loads per node (half of each edge's mass to each end).
  Eigen::MatrixX3d self_weight(const Eigen::Vector3d& gravity) const;
  // Parameters with default stiffness, no loads, zero tensions, anchors at the first cable point.
  PoseParams default_params() const;

  State rest_state() const;
  // `from` moved to configuration q: frames parallel-transported, reference twist updated.
  State moved_state(const State& from, const Eigen::VectorXd& q) const;

 private:
  void build_topology(const ModelInput& input);
  void add_junction(const std::vector<RodEnd>& ends, const std::vector<SupportInput>& supports);
  static double hub_scale(const std::vector<int>& edges, const std::function<double(int)>& share, double be,
                          double bf);
  void build_rest_quantities();
  void build_rest_frames(State& rest) const;
  void build_supports(const ModelInput& input);
  void place_clamp_walls(const std::vector<int>& clamp_node_of_edge);
  ClampWall clamp_wall(int near, int rigid, const std::vector<int>& clamp_node_of_edge) const;
  void place_free_ends(const std::vector<int>& clamp_node_of_edge);
  void place_halves(const std::vector<int>& clamp_node_of_edge, const std::vector<bool>& free_end);
  std::vector<WallShare> wall_shares(const std::vector<int>& clamp_node_of_edge) const;
  void build_cables(const ModelInput& input);
  std::vector<std::pair<int, double>> arm_frames(int rod, int node) const;

  ModelInput input_;
  Material material_;
  Eigen::MatrixX3d rest_positions_;
  std::vector<std::vector<int>> rod_nodes_, rod_edges_;
  std::vector<std::array<int, 2>> edge_nodes_;
  std::vector<BendTwistStencil> stencils_;
  std::vector<Cable> cables_;
  Eigen::VectorXd rest_edge_length_;
  Eigen::Matrix<double, Eigen::Dynamic, 2> rest_curvature_;
  Eigen::VectorXd rest_twist_;
  Eigen::VectorXd voronoi_length_, twist_length_;
  std::vector<StencilHalves> halves_;
  std::vector<double> frame_offset_;
  Eigen::MatrixX3d rest_d1_;
  std::vector<bool> fixed_;
  std::vector<ClampWall> walls_;
  size_t num_joints_ = 0;  // joint stencils are the last ones
  std::vector<int> stencil_junction_;               // per stencil: its junction of 3+ ends, or -1
  std::vector<std::vector<int>> junction_edges_;     // per such junction: its ends' edges
  std::vector<JunctionHalf> junction_halves_;
};

}  // namespace bendit
