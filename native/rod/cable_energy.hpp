// Cables as the potential tau * (route length): attachment -> guides -> anchor (method.md §2).
// A route point may sit on a rigid standoff arm that turns with its node's edges' material
// frames (blended, Model::arm_frames); its exact Hessian in the time-parallel chart comes from
// second-order dual numbers.
#pragma once
#include <Eigen/Core>
#include <Eigen/Sparse>
#include <array>
#include <vector>

#include "model/model.hpp"
#include "rod/frames.hpp"
#include "solve/hessian_assembler.hpp"

namespace bendit {

struct RoutePoint {
  Vec3 position;
  std::vector<int> dofs;                 // 3: the node's; on an arm also 7 per frame (x_a, x_b, theta)
  Eigen::Matrix<double, 3, Eigen::Dynamic> jacobian;
  std::array<Eigen::MatrixXd, 3> hessian;  // per coordinate, dofs x dofs (empty on centreline)
};

RoutePoint route_point(const Model& m, const State& s, const CablePoint& cp, bool with_hessian);

// Route length of every cable at state s (anchors from p).
Eigen::VectorXd cable_lengths(const Model& m, const State& s, const PoseParams& p);

double cable_energy(const Model& m, const State& s, const PoseParams& p);
void add_cable_gradient(const Model& m, const State& s, const PoseParams& p, Eigen::VectorXd& g);
void add_cable_hessian(const Model& m, const State& s, const PoseParams& p, HessianAssembler& h,
                       HessianKind kind = HessianKind::Exact);

// d(gradient)/d(tension of cable c) = dL_c/dq: column column0 + c.
void add_cable_tension_jacobian(const Model& m, const State& s, const PoseParams& p,
                                std::vector<Eigen::Triplet<double>>& out, int column0);
// d(gradient)/d(anchor of cable c): columns column0 + 3c + {0,1,2}.
void add_cable_anchor_jacobian(const Model& m, const State& s, const PoseParams& p,
                               std::vector<Eigen::Triplet<double>>& out, int column0);

}  // namespace bendit
