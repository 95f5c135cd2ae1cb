// A stencil's two half edges in series (StencilHalves): along a straight wire the weight is the
// usual diagonal k / l; at a sharp corner a turn about one arm twists that arm's half and bends
// the other's, so the energy is that of two springs in series; the weight's stiffness slope is
// checked against finite differences.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "model/model.hpp"
#include "rod/bend_twist_energy.hpp"

namespace bendit {
namespace {

constexpr double kArm = 0.004;

ModelInput wire(const Eigen::MatrixX3d& points) {
  ModelInput in;
  in.material.radius = 0.0005;
  in.rods.push_back(points);
  return in;
}

// One stencil: arm e along +x to the corner, arm f along +y from it.
Model right_angle() {
  Eigen::MatrixX3d p(3, 3);
  p << 0, 0, 0, kArm, 0, 0, kArm, kArm, 0;
  return Model(wire(p));
}

TEST(StencilHalves, AStraightWireKeepsTheDiagonalWeight) {
  Eigen::MatrixX3d p(6, 3);
  for (int i = 0; i < 6; ++i) p.row(i) << 0.002 * i, 0, 0;
  const Model m(wire(p));
  const PoseParams params = m.default_params();
  for (int k = 0; k < static_cast<int>(m.stencils().size()); ++k) {
    const Eigen::Matrix3d expected =
        stencil_stiffness(m, params, k).cwiseQuotient(m.stencil_lengths(k)).asDiagonal();
    EXPECT_LT((stencil_weight(m, params, k) - expected).norm(), 1e-12 * expected.norm()) << "stencil " << k;
  }
}

// Energy of turning arm f (its node and its material frame) by `angle` about `axis` at the corner.
double turned_energy(const Model& m, const Eigen::Vector3d& axis, double angle) {
  const State rest = m.rest_state();
  Eigen::VectorXd q = rest.q;
  const Eigen::Vector3d corner = q.segment<3>(3), arm = q.segment<3>(6) - corner;
  q.segment<3>(6) = corner + Eigen::AngleAxisd(angle, axis) * arm;
  q[m.theta_dof(1)] += angle * axis.dot(arm.normalized());  // the turn's part about the arm itself
  return bend_twist_energy(m, m.moved_state(rest, q), m.default_params());
}

TEST(StencilHalves, ATurnAtASharpCornerBendsOneHalfAndTwistsTheOther) {
  const Model m = right_angle();
  const double ei = m.material().bending_stiffness(), gj = m.material().twisting_stiffness();
  const double angle = 1e-5;
  // About arm e's axis: e twists, f bends; about f's axis the other way round. Both arms are free
  // end edges, so each twists over its whole length (place_free_ends) and bends over its half.
  const double about_e = 0.5 * angle * angle / (kArm / gj + 0.5 * kArm / ei);
  EXPECT_NEAR(turned_energy(m, Eigen::Vector3d::UnitX(), angle) / about_e, 1.0, 1e-4);
  EXPECT_NEAR(turned_energy(m, Eigen::Vector3d::UnitY(), angle) / about_e, 1.0, 1e-4);
  // About the corner's binormal both halves bend.
  const double about_b = 0.5 * angle * angle * ei / kArm;
  EXPECT_NEAR(turned_energy(m, Eigen::Vector3d::UnitZ(), angle) / about_b, 1.0, 1e-4);
}

TEST(StencilHalves, TheWeightsStiffnessSlopeMatchesFiniteDifferences) {
  const Model m = right_angle();
  PoseParams p = m.default_params();
  p.edge_stiffness.row(0).tail<3>() *= 0.3;  // anisotropic and unequal across the corner
  p.edge_stiffness(1, 2) *= 2.0;
  const Eigen::Matrix3d weight = stencil_weight(m, p, 0);
  for (int edge = 0; edge < 2; ++edge)
    for (int c = 0; c < 3; ++c) {
      const double h = 1e-6 * p.edge_stiffness(edge, 1 + c);
      PoseParams plus = p, minus = p;
      plus.edge_stiffness(edge, 1 + c) += h;
      minus.edge_stiffness(edge, 1 + c) -= h;
      const Eigen::Matrix3d fd = (stencil_weight(m, plus, 0) - stencil_weight(m, minus, 0)) / (2 * h);
      const Eigen::Matrix3d slope = stencil_weight_slope(m, p, 0, weight, c);
      EXPECT_LT((slope - fd).norm(), 1e-6 * fd.norm()) << "edge " << edge << " component " << c;
    }
}

// A component without stiffness weighs what a vanishing one does: the series weight's limit.
TEST(StencilHalves, AZeroStiffnessIsTheLimitOfAVanishingOne) {
  const Model m = right_angle();
  for (int c = 1; c < 4; ++c) {
    PoseParams zero = m.default_params(), tiny = zero;
    zero.edge_stiffness.col(c).setZero();
    tiny.edge_stiffness.col(c) *= 1e-9;
    const Eigen::Matrix3d s0 = stencil_weight(m, zero, 0), s1 = stencil_weight(m, tiny, 0);
    EXPECT_LT((s0 - s1).norm(), 1e-6 * s1.norm()) << "component " << c;
  }
  PoseParams none = m.default_params();
  none.edge_stiffness.setZero();
  EXPECT_EQ(stencil_weight(m, none, 0).norm(), 0.0);
}

}  // namespace
}  // namespace bendit
