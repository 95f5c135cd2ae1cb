// Geometry of a template's planar rest polyline for its fabricability check: corners with
// their bend angles and the straights between them, and the first two pieces of wire that
// come too close. The check runs hundreds of times per design (refinement boxes), on polylines
// of a few to a few dozen vertices, where numpy's per-call cost had dominated.
#pragma once
#include <Eigen/Core>
#include <optional>

namespace bendit {

struct PlanarCorners {
  Eigen::MatrixX2d points;    // (m, 2) corner positions
  Eigen::VectorXd angles;     // (m) bend angles, rad, in [0, pi]
  Eigen::VectorXd straights;  // (m + 1) lengths: start point to the first corner, ..., last to end
};

// Corners of the polyline v (k >= 1 rows, 2) with straight wire along +x beyond both ends:
// zero-length steps (<= 1e-12) are dropped and runs turning by at most min_turn_deg merged.
PlanarCorners planar_corners(const Eigen::MatrixX2d& v, double min_turn_deg);

struct ClosePair {
  int first;
  int second;
  double distance;
};

// The first pair of pieces i and j of the path (i < j, j >= i + 2, in row order; its empty
// steps, <= 1e-12, dropped first) closer than `clearance`, or than `touching` where one piece
// joins them (their angle keeps them apart: only a crossing counts). Crossing pieces are 0 apart.
std::optional<ClosePair> first_close_pair(const Eigen::MatrixX2d& path, double clearance,
                                          double touching);

}  // namespace bendit
