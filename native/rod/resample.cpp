#include "rod/resample.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

namespace bendit {
namespace {

constexpr double kCollinear = 1e-9;  // rad: a vertex on a straight is no bend

}  // namespace

ResampledPolyline resample_polyline(const Eigen::MatrixX3d& points, double segment_length,
                                    double corner_angle) {
  const int n = static_cast<int>(points.rows());
  if (n < 2) throw std::invalid_argument("a polyline needs at least 2 points");
  if (!(segment_length > 0)) throw std::invalid_argument("segment_length must be positive");
  std::vector<double> arc(n, 0.0);
  for (int i = 1; i < n; ++i) {
    const double len = (points.row(i) - points.row(i - 1)).norm();
    if (!(len > 0)) throw std::invalid_argument("zero-length segment in polyline");
    arc[i] = arc[i - 1] + len;
  }
  std::vector<int> kept = {0};
  for (int i = 1; i + 1 < n; ++i) {
    const Eigen::Vector3d a = (points.row(i) - points.row(i - 1)).normalized();
    const Eigen::Vector3d b = (points.row(i + 1) - points.row(i)).normalized();
    const double turn = std::atan2(a.cross(b).norm(), a.dot(b));
    // A bend between two edges of a segment or more is drawn, not sampled: resampling would cut
    // it into bends a segment apart, off the drawn line.
    const bool drawn = turn > kCollinear && std::min(arc[i] - arc[i - 1], arc[i + 1] - arc[i]) >= segment_length;
    // >= so that corner_angle = 0 keeps every vertex (a designed shape reloads exactly).
    if (turn >= corner_angle || drawn) kept.push_back(i);
  }
  kept.push_back(n - 1);

  std::vector<Eigen::Vector3d> out = {points.row(0).transpose()};
  std::vector<double> s_out = {0.0};
  int seg = 0;  // input segment containing the current arc length
  for (size_t k = 0; k + 1 < kept.size(); ++k) {
    const double a0 = arc[kept[k]], a1 = arc[kept[k + 1]];
    const int m = std::max(1, static_cast<int>(std::lround((a1 - a0) / segment_length)));
    for (int j = 1; j <= m; ++j) {
      if (j == m) {
        out.push_back(points.row(kept[k + 1]).transpose());
        s_out.push_back(a1);
        seg = kept[k + 1];
        continue;
      }
      const double target = a0 + (a1 - a0) * j / m;
      while (arc[seg + 1] < target) ++seg;
      const double w = (target - arc[seg]) / (arc[seg + 1] - arc[seg]);
      out.push_back((1 - w) * points.row(seg).transpose() + w * points.row(seg + 1).transpose());
      s_out.push_back(target);
    }
  }
  ResampledPolyline r;
  r.points.resize(static_cast<Eigen::Index>(out.size()), 3);
  r.s.resize(static_cast<Eigen::Index>(out.size()));
  for (size_t i = 0; i < out.size(); ++i) {
    r.points.row(i) = out[i].transpose();
    r.s[i] = s_out[i] / arc[n - 1];
  }
  return r;
}

}  // namespace bendit
