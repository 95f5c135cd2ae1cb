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
// two edges of at least segment_length (drawn, not a sampled curve's); each stretch between
// kept vertices is divided into equal arc-length segments no longer than about
// segment_length (at least one segment per stretch).
ResampledPolyline resample_polyline(const Eigen::MatrixX3d& points, double segment_length,
                                    double corner_angle);

}  // namespace bendit
