#include "rod/resample.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

namespace bendit {
namespace {

constexpr double kCollinear = 1e-9;  // rad: a vertex on a straight is no bend

// The edge length wanted at arc length a: the segment, or the finest zone's that holds a.
double local_segment(const Eigen::MatrixX3d& zones, double total, double segment_length, double a) {
  double segment = segment_length;
  for (Eigen::Index z = 0; z < zones.rows(); ++z) {
    const double lo = std::min(zones(z, 0), zones(z, 1)) * total, hi = std::max(zones(z, 0), zones(z, 1)) * total;
    if (lo <= a && a <= hi && zones(z, 2) > 0) segment = std::min(segment, zones(z, 2));
  }
  return segment;
}

// Arc lengths of the points kept exactly, sorted: the kept vertices', then each location's,
// in the order given, unless it is within kLocationSnap local segments of a point kept before it.
std::vector<double> kept_arcs(const std::vector<double>& vertex_arcs, const Eigen::VectorXd& locations,
                              double total, double segment_length, const Eigen::MatrixX3d& zones) {
  std::vector<double> kept = vertex_arcs;
  for (const double fraction : locations) {  // in the caller's order of priority
    const double a = std::clamp(fraction, 0.0, 1.0) * total;
    const auto next = std::lower_bound(kept.begin(), kept.end(), a);
    const double gap = std::min(next == kept.end() ? INFINITY : *next - a,
                                next == kept.begin() ? INFINITY : a - *(next - 1));
    if (gap >= kLocationSnap * local_segment(zones, total, segment_length, a)) kept.insert(next, a);
  }
  return kept;
}

// The point at arc length `target` of the input polyline, searching on from segment `seg`.
Eigen::Vector3d point_at(const Eigen::MatrixX3d& points, const std::vector<double>& arc, double target, int& seg) {
  while (seg + 2 < static_cast<int>(arc.size()) && arc[seg + 1] < target) ++seg;
  const double w = std::clamp((target - arc[seg]) / (arc[seg + 1] - arc[seg]), 0.0, 1.0);
  return (1 - w) * points.row(seg).transpose() + w * points.row(seg + 1).transpose();
}

}  // namespace

ResampledPolyline resample_polyline(const Eigen::MatrixX3d& points, double segment_length,
                                    double corner_angle, const Eigen::VectorXd& locations,
                                    const Eigen::MatrixX3d& zones) {
  const int n = static_cast<int>(points.rows());
  if (n < 2) throw std::invalid_argument("a polyline needs at least 2 points");
  if (!(segment_length > 0)) throw std::invalid_argument("segment_length must be positive");
  std::vector<double> arc(n, 0.0);
  for (int i = 1; i < n; ++i) {
    const double len = (points.row(i) - points.row(i - 1)).norm();
    if (!(len > 0)) throw std::invalid_argument("zero-length segment in polyline");
    arc[i] = arc[i - 1] + len;
  }
  std::vector<int> vertices = {0};
  for (int i = 1; i + 1 < n; ++i) {
    const Eigen::Vector3d a = (points.row(i) - points.row(i - 1)).normalized();
    const Eigen::Vector3d b = (points.row(i + 1) - points.row(i)).normalized();
    const double turn = std::atan2(a.cross(b).norm(), a.dot(b));
    // A bend between two edges of a segment or more is drawn, not sampled: resampling would cut
    // it into bends a segment apart, off the drawn line.
    const bool drawn = turn > kCollinear && std::min(arc[i] - arc[i - 1], arc[i + 1] - arc[i]) >= segment_length;
    // >= so that corner_angle = 0 keeps every vertex (a designed shape reloads exactly).
    if (turn >= corner_angle || drawn) vertices.push_back(i);
  }
  vertices.push_back(n - 1);
  std::vector<double> vertex_arcs;
  for (const int v : vertices) vertex_arcs.push_back(arc[v]);
  const std::vector<double> kept = kept_arcs(vertex_arcs, locations, arc[n - 1], segment_length, zones);

  std::vector<Eigen::Vector3d> out = {points.row(0).transpose()};
  std::vector<double> s_out = {0.0};
  int seg = 0;  // input segment containing the current arc length
  size_t vertex = 1;  // the next kept vertex: its point is taken exactly, not interpolated
  for (size_t k = 0; k + 1 < kept.size(); ++k) {
    const double a0 = kept[k], a1 = kept[k + 1];
    const double segment = local_segment(zones, arc[n - 1], segment_length, 0.5 * (a0 + a1));
    const int m = std::max(1, static_cast<int>(std::lround((a1 - a0) / segment)));
    for (int j = 1; j <= m; ++j) {
      const double target = j == m ? a1 : a0 + (a1 - a0) * j / m;
      if (j == m && vertex < vertices.size() && arc[vertices[vertex]] == a1) {
        out.push_back(points.row(vertices[vertex]).transpose());
        seg = std::min(vertices[vertex], n - 2);
        ++vertex;
      } else {
        out.push_back(point_at(points, arc, target, seg));
      }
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
