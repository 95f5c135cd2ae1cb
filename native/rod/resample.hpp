// Resampling a rest polyline to a target segment length while keeping its corners.
#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace bendit {

struct ResampledPolyline {
  Eigen::MatrixX3d points;
  Eigen::VectorXd s;  // arc-length fraction of each new point along the input polyline
};

// Vertices turning by at least corner_angle (rad) are kept exactly, and so is any bend between
// two edges of at least segment_length (drawn, not a sampled curve's); so are the points at the
// arc-length fractions `locations` (where loads, supports, markers and cables sit), taken in
// the order given (the caller's priority), each unless it is within kLocationSnap segments of
// a point kept before it. Each stretch between kept
// points is divided into equal arc-length segments no longer than about segment_length (at
// least one segment per stretch), or than the finest of the `zones` its middle lies in: rows
// (s from, s to, segment length in m) of fine edges, between a clamp and a load close to it.
ResampledPolyline resample_polyline(const Eigen::MatrixX3d& points, double segment_length,
                                    double corner_angle, const Eigen::VectorXd& locations = {},
                                    const Eigen::MatrixX3d& zones = Eigen::MatrixX3d(0, 3));

inline constexpr double kLocationSnap = 1.0 / 3.0;  // of the local segment: shorter edges would stiffen the solve

}  // namespace bendit
