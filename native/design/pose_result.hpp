// DesignProblem's per-pose result (design_problem.cpp evaluates it, shape_sensitivity.cpp adds
// the shape derivatives).
#pragma once
#include <Eigen/Core>
#include <Eigen/Sparse>

#include "design/design_problem.hpp"

namespace bendit {

// Per-pose values and derivatives with respect to the pose's local variable layout
// [4 stiffness per edge | tension per cable | 3 anchor coordinates per cable] (physical units).
struct DesignProblem::PoseResult {
  bool ok = false;
  double target = 0, ks = 0, max_ratio = 0, error_max = 0, error_sum = 0;
  int newton_iterations = 0;
  Eigen::VectorXd d_target, d_ks;              // local pose variables
  Eigen::VectorXd d_target_shape, d_ks_shape;  // physical shape parameters
  State state;
  Eigen::SparseMatrix<double> dg_dy;  // the tangent (Tangent)
  Eigen::MatrixXd dg_shape;
};

}  // namespace bendit
