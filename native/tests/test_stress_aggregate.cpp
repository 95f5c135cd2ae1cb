// The value-only KS stress aggregate (the shape stages' finite differences) against the one
// with derivatives (the adjoints), on a curved, twisted, joined model with uneven stiffness.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "design/stress_sensitivity.hpp"
#include "test_support.hpp"

namespace bendit {
namespace {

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

}  // namespace
}  // namespace bendit
