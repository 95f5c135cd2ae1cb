// A template's planar polyline: its corners, straights and close pieces of wire.
#include <gtest/gtest.h>

#include <cmath>

#include "templates/planar_polyline.hpp"

namespace bendit {
namespace {

TEST(PlanarPolyline, CornersMergeCollinearRunsAndDropEmptySteps) {
  // A square bump: up, along (split by a repeated and a collinear point), down.
  Eigen::MatrixX2d v(7, 2);
  v << 0, 0, 1, 0, 1, 1, 1.5, 1, 1.5, 1, 2, 1, 2, 0;
  const PlanarCorners c = planar_corners(v, 1e-6);
  ASSERT_EQ(c.points.rows(), 4);
  for (int k = 0; k < 4; ++k) EXPECT_NEAR(c.angles(k), EIGEN_PI / 2, 1e-15);
  EXPECT_EQ(c.points.row(1), Eigen::RowVector2d(1, 1));
  ASSERT_EQ(c.straights.size(), 5);
  EXPECT_DOUBLE_EQ(c.straights(0), 1.0);  // from the start point to the first corner
  EXPECT_DOUBLE_EQ(c.straights(2), 1.0);  // the top, one straight
  EXPECT_DOUBLE_EQ(c.straights(4), 0.0);  // the last corner is the end point
}

TEST(PlanarPolyline, AStraightPolylineHasNoCornerAndAReversalIsHalfATurn) {
  Eigen::MatrixX2d line(3, 2);
  line << 0, 0, 0.5, 0, 2, 0;
  const PlanarCorners straight = planar_corners(line, 1e-6);
  EXPECT_EQ(straight.points.rows(), 0);
  ASSERT_EQ(straight.straights.size(), 1);
  EXPECT_DOUBLE_EQ(straight.straights(0), 2.0);
  Eigen::MatrixX2d back(3, 2);
  back << 0, 0, 2, 0, 1, 0;
  const PlanarCorners reversed = planar_corners(back, 1e-6);
  ASSERT_EQ(reversed.points.rows(), 2);
  EXPECT_DOUBLE_EQ(reversed.angles(0), EIGEN_PI);
}

TEST(PlanarPolyline, CloseWireIsFoundInRowOrderAndNeighboursOnlyWhenTheyCross) {
  // A hairpin: pieces 0 and 2 are joined by piece 1 and never cross; 0 and 3 are 0.2 apart.
  Eigen::MatrixX2d hairpin(5, 2);
  hairpin << 0, 0, 2, 0, 2, 0.2, 0.5, 0.2, 0.5, 0.4;
  EXPECT_FALSE(first_close_pair(hairpin, 0.1, 1e-12).has_value());
  const auto pair = first_close_pair(hairpin, 0.3, 1e-12);
  ASSERT_TRUE(pair.has_value());
  EXPECT_EQ(pair->first, 0);
  EXPECT_EQ(pair->second, 3);
  EXPECT_NEAR(pair->distance, 0.2, 1e-15);
}

}  // namespace
}  // namespace bendit
