#include "softarm/surface.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "softarm/model.hpp"

namespace softarm {
namespace {

inline Eigen::Vector2d rot90(const Eigen::Vector2d& v) { return {-v.y(), v.x()}; }

bool finite(const Eigen::Vector2d& v) { return std::isfinite(v.x()) && std::isfinite(v.y()); }

SurfacePoint makePoint(const Eigen::Vector2d& point, const Eigen::Vector2d& normal,
                       double signed_distance) {
  SurfacePoint s;
  s.point = point;
  s.normal = normal;
  s.tangent = rot90(normal);
  s.signed_distance = signed_distance;
  return s;
}

}  // namespace

Surface::Surface(Kind kind, std::vector<Eigen::Vector2d> points, double radius)
    : kind_(kind), points_(std::move(points)), radius_(radius) {}

Surface Surface::line(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  if (!finite(a)) throw InvalidParameter("a", "must be finite");
  if (!finite(b)) throw InvalidParameter("b", "must be finite");
  if ((b - a).norm() <= 0.0) throw InvalidParameter("b", "must differ from a");
  Surface s(Kind::kLine, {a, b}, 0.0);
  const Eigen::Vector2d d = (b - a).normalized();
  s.directions_ = {d};
  s.normals_ = {rot90(d)};
  s.segment_lengths_ = {(b - a).norm()};
  return s;
}

Surface Surface::circle(const Eigen::Vector2d& center, double radius) {
  if (!finite(center)) throw InvalidParameter("center", "must be finite");
  if (!(std::isfinite(radius) && radius > 0.0)) {
    throw InvalidParameter("radius", "must be finite and > 0");
  }
  return Surface(Kind::kCircle, {center}, radius);
}

Surface Surface::polyline(const std::vector<Eigen::Vector2d>& points) {
  if (points.size() < 2) throw InvalidParameter("points", "needs at least 2 points");
  for (size_t i = 0; i < points.size(); ++i) {
    if (!finite(points[i])) {
      throw InvalidParameter("points[" + std::to_string(i) + "]", "must be finite");
    }
  }
  Surface s(Kind::kPolyline, points, 0.0);
  const size_t m = points.size() - 1;
  s.directions_.reserve(m);
  s.normals_.reserve(m);
  s.segment_lengths_.reserve(m);
  for (size_t k = 0; k < m; ++k) {
    const Eigen::Vector2d e = points[k + 1] - points[k];
    const double len = e.norm();
    if (len <= 0.0) {
      throw InvalidParameter("points[" + std::to_string(k + 1) + "]",
                             "repeats the previous point (zero-length segment)");
    }
    const Eigen::Vector2d d = e / len;
    // A segment folding back onto the previous one leaves the vertex without
    // an outward side (the two normals cancel).
    if (k > 0 && d.dot(s.directions_.back()) <= -1.0 + 1e-12) {
      throw InvalidParameter("points[" + std::to_string(k + 1) + "]",
                             "folds the chain straight back onto its previous segment");
    }
    s.directions_.push_back(d);
    s.normals_.push_back(rot90(d));
    s.segment_lengths_.push_back(len);
  }
  return s;
}

SurfacePoint Surface::closest(const Eigen::Vector2d& x) const {
  switch (kind_) {
    case Kind::kLine:
      return closestOnLine(x);
    case Kind::kCircle:
      return closestOnCircle(x);
    case Kind::kPolyline:
      return closestOnPolyline(x);
  }
  return closestOnLine(x);  // unreachable: every Kind is handled above
}

SurfacePoint Surface::closestOnLine(const Eigen::Vector2d& x) const {
  const Eigen::Vector2d& n = normals_[0];
  const double sd = n.dot(x - points_[0]);
  return makePoint(x - sd * n, n, sd);
}

SurfacePoint Surface::closestOnCircle(const Eigen::Vector2d& x) const {
  const Eigen::Vector2d d = x - points_[0];
  const double r = d.norm();
  const Eigen::Vector2d n = r > 0.0 ? Eigen::Vector2d(d / r) : Eigen::Vector2d::UnitX();
  return makePoint(points_[0] + radius_ * n, n, r - radius_);
}

SurfacePoint Surface::closestOnPolyline(const Eigen::Vector2d& x) const {
  const size_t m = directions_.size();
  double best = std::numeric_limits<double>::infinity();
  size_t best_k = 0;
  double best_s = 0.0;
  for (size_t k = 0; k < m; ++k) {
    const double s = std::clamp(directions_[k].dot(x - points_[k]), 0.0, segment_lengths_[k]);
    const double dist2 = (x - (points_[k] + s * directions_[k])).squaredNorm();
    if (dist2 < best) {
      best = dist2;
      best_k = k;
      best_s = s;
    }
  }
  const double dist = std::sqrt(best);
  if (best_s > 0.0 && best_s < segment_lengths_[best_k]) {
    // Interior of a segment: its own normal, the sign from the side of x.
    const Eigen::Vector2d c = points_[best_k] + best_s * directions_[best_k];
    const Eigen::Vector2d& n = normals_[best_k];
    return makePoint(c, n, n.dot(x - c) >= 0.0 ? dist : -dist);
  }
  // Vertex region. The segments meeting at the vertex: `before` ends there,
  // `after` starts there (an end point of the chain has only one of them).
  const size_t v = best_s > 0.0 ? best_k + 1 : best_k;
  const Eigen::Vector2d& p = points_[v];
  const bool has_before = v > 0, has_after = v < m;
  Eigen::Vector2d bisector = Eigen::Vector2d::Zero();
  if (has_before) bisector += normals_[v - 1];
  if (has_after) bisector += normals_[v];
  const Eigen::Vector2d r = x - p;
  if (bisector.dot(r) >= 0.0) {
    // Outside: the closest-point direction itself, so the normal turns
    // continuously around a convex corner. On the vertex exactly, the bisector.
    const Eigen::Vector2d n = dist > 0.0 ? Eigen::Vector2d(r / dist) : bisector.normalized();
    return makePoint(p, n, dist);
  }
  // Penetrating behind the vertex: r / dist would point into the obstacle, so
  // use the normal of the adjacent segment whose line x is nearer to.
  size_t k = has_before ? v - 1 : v;
  if (has_before && has_after &&
      std::abs(normals_[v].dot(r)) < std::abs(normals_[v - 1].dot(r))) {
    k = v;
  }
  return makePoint(p, normals_[k], -dist);
}

}  // namespace softarm
