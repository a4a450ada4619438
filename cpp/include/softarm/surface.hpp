// Obstacle surface model of the contact state machine (SPEC 3): the
// readParallelDirection / readPerpendicularDirection of the notes' Algorithm 1
// and the signed distance used for geometric contact detection.
//
// Three primitives: an infinite line, a disc (circle obstacle) and an open
// polyline. Every primitive has an outward side; `closest(x)` returns the
// surface point nearest to x with the outward unit normal n_perp there, the
// tangent n_par (n_perp rotated by +90 degrees) and the signed distance
// (> 0 outside, < 0 penetrating).
#pragma once

#include <Eigen/Core>
#include <vector>

namespace softarm {

struct SurfacePoint {
  Eigen::Vector2d point = Eigen::Vector2d::Zero();
  Eigen::Vector2d normal = Eigen::Vector2d::Zero();   // outward n_perp, unit
  Eigen::Vector2d tangent = Eigen::Vector2d::Zero();  // n_par = normal rotated +90 deg
  double signed_distance = 0.0;                       // > 0 outside, < 0 penetrating
};

class Surface {
 public:
  enum class Kind { kLine, kCircle, kPolyline };

  // Infinite line through a and b (a != b); the outward side is the left of a -> b,
  // so the outward normal is (b - a) rotated by +90 degrees and the tangent is a - b.
  static Surface line(const Eigen::Vector2d& a, const Eigen::Vector2d& b);

  // Obstacle disc: outward is radially away from the center (radius > 0).
  // At the center itself the normal is taken as +x (any direction is closest).
  static Surface circle(const Eigen::Vector2d& center, double radius);

  // Open chain p_0 .. p_m (m >= 1 segments, none of zero length, no segment
  // folding straight back onto the previous one). Outward is the left of each
  // segment. The closest point is the nearest over all segments. Where it is a
  // vertex (vertex region): outside, the normal points from the vertex to x
  // (continuous around a convex corner); penetrating, it is the normal of the
  // adjacent segment whose line is nearer to x. A vertex region is outside
  // when x - p lies on the outward side of the vertex's bisector normal
  // (n_left + n_right) (end points: of the one segment's normal).
  static Surface polyline(const std::vector<Eigen::Vector2d>& points);

  // Invalid arguments throw InvalidParameter (softarm/model.hpp) naming them
  // ("a"/"b", "radius", "points[i]").

  // Closest surface point to x. O(1) for line and circle, O(segments) for the
  // polyline; never allocates.
  SurfacePoint closest(const Eigen::Vector2d& x) const;

  Kind kind() const { return kind_; }
  // Line: the two points; circle: the center in points()[0]; polyline: the chain.
  const std::vector<Eigen::Vector2d>& points() const { return points_; }
  double radius() const { return radius_; }  // circle only, 0 otherwise

 private:
  Surface(Kind kind, std::vector<Eigen::Vector2d> points, double radius);

  SurfacePoint closestOnLine(const Eigen::Vector2d& x) const;
  SurfacePoint closestOnCircle(const Eigen::Vector2d& x) const;
  SurfacePoint closestOnPolyline(const Eigen::Vector2d& x) const;

  Kind kind_;
  std::vector<Eigen::Vector2d> points_;
  // Per polyline segment k (points_[k] -> points_[k+1]): unit direction and
  // outward (left) unit normal, precomputed so closest() only does arithmetic.
  std::vector<Eigen::Vector2d> directions_;
  std::vector<Eigen::Vector2d> normals_;
  std::vector<double> segment_lengths_;
  double radius_ = 0.0;
};

}  // namespace softarm
