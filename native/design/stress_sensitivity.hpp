// Kreisselmeier-Steinhauser aggregate of the von Mises stress ratio over all stencils' half edges
// and every clamp's wall (model.hpp, ClampWall),
// KS = max_k r_k + ln(sum_k exp(rho (r_k - max))) / rho >= max_k r_k (conservative by at
// most ln(N) / rho), with its derivatives for the yield constraint's adjoint. An entry's ratio
// is that of its section load (M_1, M_2, M_t, N): solve/stress.hpp.
#pragma once
#include <Eigen/Core>
#include <vector>

#include "model/model.hpp"

namespace bendit {

struct StressAggregate {
  double ks = 0;
  double max_ratio = 0;
  Eigen::VectorXd d_q;          // d KS / d q (all dofs)
  Eigen::MatrixX4d d_stiffness;  // d KS / d edge_stiffness (physical units)
};

StressAggregate stress_aggregate(const Model& m, const State& s, const PoseParams& p, double rho);
// Its pieces, for differences that recompute only some stencils' section loads (solve/stress.hpp):
// the KS of given loads with m's walls.
double stress_ks_of_loads(const Model& m, const Eigen::MatrixX4d& load, double rho);
// d KS / d load of each entry at these loads, one row per section load row, then per clamp wall: a
// shape difference of the KS goes through it and the loads' difference (a difference of the KS
// value itself, with two points, was 2.6 % off at a sharp generic template).
Eigen::MatrixX4d stress_ks_load_gradient(const Model& m, const Eigen::MatrixX4d& load, double rho);

}  // namespace bendit
