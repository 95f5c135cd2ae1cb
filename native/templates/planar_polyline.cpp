#include "templates/planar_polyline.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace bendit {
namespace {

constexpr double kZeroStep = 1e-12;
constexpr double kParallel = 1e-18;
constexpr double kDegreesPerRadian = 180.0 / EIGEN_PI;

double distance_to_segment(const Eigen::RowVector2d& x, const Eigen::RowVector2d& q,
                           const Eigen::RowVector2d& s) {
  const double uu = s(0) * s(0) + s(1) * s(1);
  const double along = (x(0) - q(0)) * s(0) + (x(1) - q(1)) * s(1);
  const double t = std::clamp(along / (uu > 0.0 ? uu : 1.0), 0.0, 1.0);
  const double dx = x(0) - (q(0) + t * s(0));
  const double dy = x(1) - (q(1) + t * s(1));
  return std::sqrt(dx * dx + dy * dy);
}

bool crossing(const Eigen::RowVector2d& p, const Eigen::RowVector2d& r, const Eigen::RowVector2d& q,
              const Eigen::RowVector2d& s) {
  const double denom = r(0) * s(1) - r(1) * s(0);
  if (std::abs(denom) <= kParallel) return false;
  const double w0 = q(0) - p(0), w1 = q(1) - p(1);
  const double t = (w0 * s(1) - w1 * s(0)) / denom;
  const double u = (w0 * r(1) - w1 * r(0)) / denom;
  return t >= 0.0 && t <= 1.0 && u >= 0.0 && u <= 1.0;
}

double pair_distance(const Eigen::MatrixX2d& starts, const Eigen::MatrixX2d& steps, int i, int j) {
  const Eigen::RowVector2d p = starts.row(i), r = steps.row(i), q = starts.row(j), s = steps.row(j);
  if (crossing(p, r, q, s)) return 0.0;
  return std::min({distance_to_segment(p, q, s), distance_to_segment(p + r, q, s),
                   distance_to_segment(q, p, r), distance_to_segment(q + s, p, r)});
}

}  // namespace

PlanarCorners planar_corners(const Eigen::MatrixX2d& v, double min_turn_deg) {
  const Eigen::Index k = v.rows();
  // Directions of the non-empty steps, framed by the wire along +x on both sides.
  std::vector<Eigen::RowVector2d> dirs{Eigen::RowVector2d(1.0, 0.0)};
  std::vector<Eigen::RowVector2d> pts{v.row(0)};
  for (Eigen::Index i = 0; i + 1 < k; ++i) {
    const Eigen::RowVector2d step = v.row(i + 1) - v.row(i);
    const double length = std::hypot(step(0), step(1));
    if (length <= kZeroStep) continue;
    dirs.push_back(step / length);
    pts.push_back(v.row(i + 1));
  }
  dirs.emplace_back(1.0, 0.0);
  std::vector<Eigen::Index> bent;
  std::vector<double> angles;
  for (size_t i = 0; i + 1 < dirs.size(); ++i) {
    const Eigen::RowVector2d& a = dirs[i];
    const Eigen::RowVector2d& b = dirs[i + 1];
    const double angle = std::atan2(std::abs(a(0) * b(1) - a(1) * b(0)), a(0) * b(0) + a(1) * b(1));
    if (angle * kDegreesPerRadian > min_turn_deg) {
      bent.push_back(static_cast<Eigen::Index>(i));
      angles.push_back(angle);
    }
  }
  PlanarCorners out;
  const Eigen::Index m = static_cast<Eigen::Index>(bent.size());
  out.points.resize(m, 2);
  out.angles.resize(m);
  for (Eigen::Index c = 0; c < m; ++c) {
    out.points.row(c) = pts[bent[c]];
    out.angles(c) = angles[c];
  }
  out.straights.resize(m + 1);
  Eigen::RowVector2d from = v.row(0);
  for (Eigen::Index c = 0; c <= m; ++c) {
    const Eigen::RowVector2d to = c < m ? Eigen::RowVector2d(out.points.row(c)) : Eigen::RowVector2d(v.row(k - 1));
    const double dx = to(0) - from(0), dy = to(1) - from(1);
    out.straights(c) = std::sqrt(dx * dx + dy * dy);
    from = to;
  }
  return out;
}

std::optional<ClosePair> first_close_pair(const Eigen::MatrixX2d& path, double clearance,
                                          double touching) {
  // The path's pieces, its empty steps dropped (a repeated vertex is no piece of wire).
  std::vector<Eigen::Index> kept;
  for (Eigen::Index i = 0; i < path.rows(); ++i) {
    const double dx = i > 0 ? path(i, 0) - path(i - 1, 0) : 0.0;
    const double dy = i > 0 ? path(i, 1) - path(i - 1, 1) : 0.0;
    if (i == 0 || std::sqrt(dx * dx + dy * dy) > kZeroStep) kept.push_back(i);
  }
  const Eigen::Index n = static_cast<Eigen::Index>(kept.size()) - 1;
  if (n < 3) return std::nullopt;
  Eigen::MatrixX2d starts(n, 2), steps(n, 2);
  for (Eigen::Index i = 0; i < n; ++i) {
    starts.row(i) = path.row(kept[i]);
    steps.row(i) = path.row(kept[i + 1]) - path.row(kept[i]);
  }
  for (int i = 0; i < n; ++i) {
    for (int j = i + 2; j < n; ++j) {
      const double d = pair_distance(starts, steps, i, j);
      if (d < (j > i + 2 ? clearance : touching)) return ClosePair{i, j, d};
    }
  }
  return std::nullopt;
}

}  // namespace bendit
