// The value-only KS stress aggregate (the shape stages' finite differences) against the one
// with derivatives (the adjoints), on a curved, twisted, joined model with uneven stiffness.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "design/stress_sensitivity.hpp"
#include "solve/stress.hpp"
#include "test_support.hpp"

namespace bendit {
namespace {

// The KS value alone, from the loads: the oracle the derivatives are differenced against.
double stress_ks(const Model& m, const State& s, const PoseParams& p, double rho) {
  return stress_ks_of_loads(m, section_loads(m, s, p), rho);
}

TEST(StressAggregate, ValueOnlyKsMatchesTheOneWithDerivatives) {
  const Model m(testing::joined_rods_with_cable());
  PoseParams p = m.default_params();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.2, 2.0);
  for (int e = 0; e < m.num_edges(); ++e)
    for (int k = 0; k < 4; ++k) p.edge_stiffness(e, k) *= u(rng);
  for (unsigned seed = 1; seed <= 3; ++seed) {
    const State s = testing::perturbed(m, m.rest_state(), 0.05, 0.3, seed);
    for (const double rho : {20.0, 200.0}) {
      const StressAggregate full = stress_aggregate(m, s, p, rho);
      ASSERT_GT(full.max_ratio, 0);
      EXPECT_NEAR(stress_ks(m, s, p, rho), full.ks, 1e-12 * full.ks);
      const double n = static_cast<double>(m.stencils().size());
      EXPECT_GE(full.ks, full.max_ratio);
      EXPECT_LE(full.ks, full.max_ratio + std::log(n) / rho + 1e-12);
    }
  }
}

// d KS / d q and d KS / d stiffness against central differences of the KS value, on a state
// whose axial forces and moments both count (strains of ~0.1 % and bends of a few degrees).
class StressDerivatives : public ::testing::TestWithParam<bool> {};

// With a junction of three ends (GetParam()), its half edges' loads are summed (junction_sums).
TEST_P(StressDerivatives, MatchFiniteDifferencesWithAxialForces) {
  const Model m(GetParam() ? testing::junction_of_three_rods() : testing::joined_rods_with_cable());
  PoseParams p = m.default_params();
  const State s = testing::perturbed(m, m.rest_state(), 0.002, 0.02, 5);
  const double rho = 2;  // every entry's share counts
  const StressAggregate full = stress_aggregate(m, s, p, rho);
  const Eigen::MatrixX4d loads = section_loads(m, s, p);
  const VonMises vm(m.material());
  ASSERT_GT((vm.axial * loads.col(3).cwiseAbs()).maxCoeff(), 0.1 * full.max_ratio);  // axial matters
  for (unsigned seed = 1; seed <= 3; ++seed) {
    const Eigen::VectorXd d = testing::random_direction(m, seed);
    const double h = 1e-7;
    const double fd = (stress_ks(m, m.moved_state(s, s.q + h * d), p, rho) -
                       stress_ks(m, m.moved_state(s, s.q - h * d), p, rho)) / (2 * h);
    EXPECT_NEAR(full.d_q.dot(d), fd, 1e-5 * std::abs(fd) + 1e-9);
  }
  for (const int e : {3, 9}) {
    for (int c = 0; c < 4; ++c) {
      const double h = 1e-6 * p.edge_stiffness(e, c);
      PoseParams up = p, down = p;
      up.edge_stiffness(e, c) += h;
      down.edge_stiffness(e, c) -= h;
      const double fd = (stress_ks(m, s, up, rho) - stress_ks(m, s, down, rho)) / (2 * h);
      ASSERT_GT(std::abs(fd) * h, 1e-12 * full.ks);  // far above the difference's round-off
      EXPECT_NEAR(full.d_stiffness(e, c), fd, 1e-5 * std::abs(fd)) << "edge " << e << " column " << c;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(StressAggregate, StressDerivatives, ::testing::Bool());

// A straight wire pulled along its axis: sigma_v = N / A.
TEST(StressAggregate, PureTensionIsForceOverArea) {
  ModelInput in;
  in.material.radius = 0.0005;
  Eigen::MatrixX3d line(11, 3);
  for (int i = 0; i < 11; ++i) line.row(i) << 0.01 * i, 0, 0;
  in.rods.push_back(line);
  in.supports.push_back({0, 0, SupportType::Pin});
  const Model m(in);
  const PoseParams p = m.default_params();
  const double strain = 1e-3;
  State s = m.moved_state(m.rest_state(), [&] {
    Eigen::VectorXd q = m.rest_state().q;
    for (int i = 0; i < m.num_nodes(); ++i) q[3 * i] *= 1 + strain;
    return q;
  }());
  const double expected = m.material().youngs_modulus * strain / m.material().yield_strength;  // E eps / sigma_y
  EXPECT_NEAR(stress_aggregate(m, s, p, 1e6).max_ratio, expected, 1e-9 * expected);
}

}  // namespace
}  // namespace bendit
