// Von Mises stress of the round wire from its section loads: the internal moments (issue 2) and
// the axial force. The largest normal stress is sigma_n = |N| / A + r |M_b| / I (where bending
// and the axial stress add), the torsional shear tau_t = r |M_t| / J, and
// sigma_v = sqrt(sigma_n^2 + 3 tau_t^2), with the round wire's A, I and J = 2I, so a softened
// region reports the stress of a template carrying the same loads.
#pragma once
#include <Eigen/Core>
#include <array>
#include <cmath>

#include "model/model.hpp"

namespace bendit {

// sigma_v / sigma_yield of a section load (M_1, M_2, M_t, N).
struct VonMises {
  double bend, twist, axial;  // yield ratio per unit bending moment, sqrt(3) x per torque, per force
  explicit VonMises(const Material& mat);
  double ratio(const Eigen::Vector4d& load) const {
    return std::hypot(normal(load), twist * load[2]);
  }
  // d ratio / d load; zero at an unloaded section (the ratio's kink).
  Eigen::Vector4d gradient(const Eigen::Vector4d& load) const;

 private:
  double normal(const Eigen::Vector4d& load) const {
    return axial * std::abs(load[3]) + bend * std::hypot(load[0], load[1]);
  }
};

// The axial force (tension > 0) on each of a stencil's half edges (e, f): its own edge's, or
// where a clamp holds that edge rigid (both nodes fixed: no strain, whatever the force) the other
// edge's. A corner's two edges carry different forces (the mean had read a tie's stress at its
// corner half).
struct StencilAxial {
  Eigen::Vector2d force = Eigen::Vector2d::Zero();
  std::array<int, 2> edge{-1, -1};  // the edge whose force each half carries (-1: both rigid)
};
StencilAxial stencil_axial(const Model& m, const State& s, const PoseParams& p, int k);

// Stencil k's section loads (M_1, M_2, M_t, N) on its two half edges (rows e, f): its moment
// S (s - s_rest) read in each edge's material frame, G_h^T M (model.hpp, StencilHalves), and
// its axial force. Along a straight wire both rows are the moment; at a sharp corner loaded
// across its plane one edge's twist is the other's bending, and the larger stress was missed
// (read 0.56 of it at 120 degrees). `moment` is M as the stencil carries it.
using HalfLoads = Eigen::Matrix<double, 2, 4, Eigen::RowMajor>;
HalfLoads half_loads(const Model& m, int k, const Eigen::Vector3d& moment, const Eigen::Vector2d& axial);
HalfLoads section_load(const Model& m, const State& s, const PoseParams& p, int k);
// Every stencil's, rows 2k (edge e) and 2k + 1 (edge f).
Eigen::MatrixX4d section_loads(const Model& m, const State& s, const PoseParams& p);

// Stencils' section loads (section_loads' rows) with each junction half edge's moment the sum of
// the junction's stencils' on it (Model::junction_halves): at a hub every pair of ends carries a
// share, and an end carries them all. The map is symmetric: applied to d f / d summed rows it
// gives d f / d rows.
Eigen::MatrixX4d junction_sums(const Model& m, Eigen::MatrixX4d loads);

// The largest ratio of a stencil's half edges at each node (0 where no stencil is centred); at
// a clamp node, its wall's (model.hpp, ClampWall).
Eigen::VectorXd node_stress_ratio(const Model& m, const State& s, const PoseParams& p);

}  // namespace bendit
