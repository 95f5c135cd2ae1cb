// Shared fixtures for the native tests: random curved, twisted configurations.
#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <random>

#include "model/model.hpp"

namespace bendit::testing {

// A curved, non-planar polyline of n points and length about `length`.
inline Eigen::MatrixX3d wavy_polyline(int n, double length, unsigned seed, const Eigen::Vector3d& origin) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::MatrixX3d p(n, 3);
  const double h = length / (n - 1);
  for (int i = 0; i < n; ++i) {
    const double s = i * h;
    p.row(i) = origin.transpose() +
               Eigen::RowVector3d(s, 0.2 * length * std::sin(9 * s / length) + 0.05 * h * u(rng),
                                  0.15 * length * std::cos(5 * s / length) + 0.05 * h * u(rng));
  }
  return p;
}

// Perturbs a state's positions (relative size `dx` of the mean edge) and angles.
inline State perturbed(const Model& m, const State& s, double dx, double dtheta, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  const double h = m.rest_edge_length().mean();
  Eigen::VectorXd q = s.q;
  for (int d = 0; d < m.num_dofs(); ++d) q[d] += (d < 3 * m.num_nodes() ? dx * h : dtheta) * u(rng);
  return m.moved_state(s, q);
}

inline Eigen::VectorXd random_direction(const Model& m, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  const double h = m.rest_edge_length().mean();
  Eigen::VectorXd d(m.num_dofs());
  for (int i = 0; i < m.num_dofs(); ++i) d[i] = (i < 3 * m.num_nodes() ? h : 1.0) * u(rng);
  return d;
}

// Two joined curved rods, a clamp, a cable with standoff arms, non-uniform stiffness.
inline ModelInput joined_rods_with_cable() {
  ModelInput in;
  in.material.radius = 0.0005;
  in.rods.push_back(wavy_polyline(9, 0.05, 1, Eigen::Vector3d::Zero()));
  const Eigen::Vector3d end = in.rods[0].row(8).transpose();
  Eigen::MatrixX3d b = wavy_polyline(7, 0.04, 2, Eigen::Vector3d::Zero());
  b = (b * Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.3, 1, 0.2).normalized()).toRotationMatrix().transpose())
          .rowwise() + end.transpose();
  b.row(0) = end.transpose();
  in.rods.push_back(b);
  in.joints.push_back({{0, true}, {1, false}});
  in.supports.push_back({0, 0, SupportType::Clamp});
  CableInput cable;
  cable.points.push_back({1, 6, Eigen::Vector3d(0, 0.001, -0.003)});
  cable.points.push_back({1, 2, Eigen::Vector3d(0.0005, 0, -0.004)});
  cable.points.push_back({0, 4, Eigen::Vector3d::Zero()});
  cable.points.push_back({0, 8, Eigen::Vector3d(0, -0.002, 0.002)});
  in.cables.push_back(cable);
  return in;
}

// joined_rods_with_cable with a third rod leaving the same joined node: a junction of three
// ends, whose stencils pair every two of them (Model::add_junction).
inline ModelInput junction_of_three_rods() {
  ModelInput in = joined_rods_with_cable();
  const Eigen::Vector3d end = in.rods[0].row(in.rods[0].rows() - 1).transpose();
  Eigen::MatrixX3d c = wavy_polyline(6, 0.03, 3, Eigen::Vector3d::Zero());
  c = (c * Eigen::AngleAxisd(-1.9, Eigen::Vector3d(0.1, 0.4, 1).normalized()).toRotationMatrix().transpose())
          .rowwise() + end.transpose();
  c.row(0) = end.transpose();
  in.rods.push_back(c);
  in.joints.push_back({{1, false}, {2, false}});
  return in;
}

}  // namespace bendit::testing
