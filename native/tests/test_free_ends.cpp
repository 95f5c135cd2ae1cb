// Twist lengths at free ends: every part of a free wire twists, so the stencils' twist lengths
// add up to the wire between its clamp walls; bending lengths stay the Voronoi ones.
#include <gtest/gtest.h>

#include "model/model.hpp"

namespace bendit {
namespace {

constexpr int kEdges = 10;
constexpr double kEdge = 0.002;

Eigen::MatrixX3d straight(int edges, const Eigen::Vector3d& from, const Eigen::Vector3d& along) {
  Eigen::MatrixX3d pts(edges + 1, 3);
  for (int i = 0; i <= edges; ++i) pts.row(i) = (from + i * kEdge * along).transpose();
  return pts;
}

Eigen::Vector3d summed_lengths(const Model& m) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (int k = 0; k < static_cast<int>(m.stencils().size()); ++k) sum += m.stencil_lengths(k);
  return sum;
}

ModelInput rod(std::vector<SupportInput> supports) {
  ModelInput in;
  in.material.radius = 0.0005;
  in.rods.push_back(straight(kEdges, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX()));
  in.supports = std::move(supports);
  return in;
}

TEST(FreeEnds, ACantileverTwistsOverItsWholeLengthAndBendsFromTheWall) {
  const Model m(rod({{0, 0, SupportType::Clamp}}));
  const Eigen::Vector3d sum = summed_lengths(m);
  EXPECT_NEAR(sum[2], kEdges * kEdge, 1e-15);  // the free end's outer half edge counts
  EXPECT_NEAR(sum[0], (kEdges - 0.5) * kEdge, 1e-15);  // bending: unchanged
  EXPECT_EQ(sum[0], sum[1]);
}

TEST(FreeEnds, BothEndsOfAPinnedWireAreFreeAndClampedEndsAreNot) {
  const Model pinned(rod({{0, kEdges / 2, SupportType::Pin}}));
  EXPECT_NEAR(summed_lengths(pinned)[2], kEdges * kEdge, 1e-15);
  EXPECT_NEAR(summed_lengths(pinned)[0], (kEdges - 1) * kEdge, 1e-15);
  const Model clamped(rod({{0, 0, SupportType::Clamp}, {0, kEdges, SupportType::Clamp}}));
  EXPECT_NEAR(summed_lengths(clamped)[2], summed_lengths(clamped)[0], 1e-15);
}

TEST(FreeEnds, AJoinedEndIsNotFree) {
  ModelInput in = rod({{0, 0, SupportType::Clamp}});
  in.rods.push_back(straight(kEdges, in.rods[0].row(kEdges).transpose(), Eigen::Vector3d::UnitY()));
  in.joints.push_back({{0, true}, {1, false}});
  const Model m(in);
  EXPECT_NEAR(summed_lengths(m)[2], 2 * kEdges * kEdge, 1e-15);  // only rod 1's tip adds half an edge
}

}  // namespace
}  // namespace bendit
