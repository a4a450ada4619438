// Surface primitives against closed forms (line, circle) and hand-derived
// cases and brute-force sampling (polyline, including its vertex regions).
#include "softarm/surface.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "softarm/model.hpp"

namespace {

using softarm::Surface;
using softarm::SurfacePoint;
using V2 = Eigen::Vector2d;

constexpr double kTol = 1e-12;

void expectNear(const V2& actual, const V2& expected, double tol, const char* what) {
  EXPECT_NEAR(actual.x(), expected.x(), tol) << what;
  EXPECT_NEAR(actual.y(), expected.y(), tol) << what;
}

void expectPoint(const SurfacePoint& s, const V2& point, const V2& normal, double sd) {
  expectNear(s.point, point, kTol, "point");
  expectNear(s.normal, normal, kTol, "normal");
  expectNear(s.tangent, V2(-normal.y(), normal.x()), kTol, "tangent");
  EXPECT_NEAR(s.signed_distance, sd, kTol) << "signed distance";
}

// Every result: unit normal, tangent = normal rotated +90 deg, |sd| = |x - point|.
void expectConsistent(const SurfacePoint& s, const V2& x) {
  EXPECT_NEAR(s.normal.norm(), 1.0, 1e-12);
  EXPECT_NEAR(s.tangent.x(), -s.normal.y(), 1e-15);
  EXPECT_NEAR(s.tangent.y(), s.normal.x(), 1e-15);
  EXPECT_NEAR(std::abs(s.signed_distance), (x - s.point).norm(), 1e-12);
}

std::string rejectionOf(const std::function<void()>& make) {
  try {
    make();
  } catch (const softarm::InvalidParameter& e) {
    return e.parameter();
  }
  return "(accepted)";
}

TEST(Surface, LineMatchesClosedForm) {
  const V2 a(0.2, -0.1), b(1.0, 0.5);
  const Surface s = Surface::line(a, b);
  const V2 d = (b - a) / 1.0;  // |b - a| = 1 by construction
  ASSERT_NEAR((b - a).norm(), 1.0, 1e-15);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  for (int trial = 0; trial < 200; ++trial) {
    const V2 x(u(rng), u(rng));
    // Left of a -> b is positive: the 2-D cross product d x (x - a).
    const double sd = d.x() * (x - a).y() - d.y() * (x - a).x();
    const V2 foot = a + d * d.dot(x - a);
    const SurfacePoint p = s.closest(x);
    expectPoint(p, foot, V2(-0.6, 0.8), sd);
    expectNear(p.tangent, -d, kTol, "tangent is a - b");
  }
  // The line is infinite: far beyond b the foot is still on it (hand-computed).
  expectPoint(s.closest(V2(10.0, 7.0)), V2(9.88, 7.16), V2(-0.6, 0.8), -0.2);
}

TEST(Surface, LineBelowArmPointsDown) {
  // The closed-loop test's line obstacle y = 0.15 with the arm below it.
  const Surface s = Surface::line(V2(1.0, 0.15), V2(0.0, 0.15));
  expectPoint(s.closest(V2(0.3, 0.1)), V2(0.3, 0.15), V2(0.0, -1.0), 0.05);
  expectPoint(s.closest(V2(0.3, 0.16)), V2(0.3, 0.15), V2(0.0, -1.0), -0.01);
}

TEST(Surface, CircleMatchesClosedForm) {
  const V2 c(0.35, 0.25);
  const double r = 0.1;
  const Surface s = Surface::circle(c, r);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> angle(-M_PI, M_PI), dist(0.001, 0.5);
  for (int trial = 0; trial < 200; ++trial) {
    const double phi = angle(rng), rho = dist(rng);
    const V2 dir(std::cos(phi), std::sin(phi));
    const V2 x = c + rho * dir;
    const SurfacePoint p = s.closest(x);
    expectPoint(p, c + r * dir, dir, rho - r);
    expectConsistent(p, x);
  }
  // At the center every surface point is closest; the documented choice is +x.
  expectPoint(s.closest(c), c + V2(r, 0.0), V2(1.0, 0.0), -r);
}

TEST(Surface, CircleClosestPointBeatsDenseSampling) {
  const V2 c(-0.2, 0.4);
  const double r = 0.3;
  const Surface s = Surface::circle(c, r);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const int samples = 200000;
  for (int trial = 0; trial < 20; ++trial) {
    const V2 x(u(rng), u(rng));
    double best = INFINITY;
    for (int k = 0; k < samples; ++k) {
      const double phi = 2.0 * M_PI * k / samples;
      best = std::min(best, (x - (c + r * V2(std::cos(phi), std::sin(phi)))).norm());
    }
    const SurfacePoint p = s.closest(x);
    EXPECT_NEAR(std::abs(p.signed_distance), best, 1e-9);
    EXPECT_EQ(p.signed_distance < 0.0, (x - c).norm() < r);
  }
}

// Right turn (0,0) -> (1,0) -> (1,-1): outward normals (0,1) then (1,0); the
// obstacle (right side) has a convex corner at (1,0).
Surface rightTurn() { return Surface::polyline({V2(0, 0), V2(1, 0), V2(1, -1)}); }
// Left turn (0,0) -> (1,0) -> (1,1): outward normals (0,1) then (-1,0); the
// obstacle's corner at (1,0) is concave.
Surface leftTurn() { return Surface::polyline({V2(0, 0), V2(1, 0), V2(1, 1)}); }

TEST(Surface, PolylineSegmentInteriors) {
  const Surface s = rightTurn();
  expectPoint(s.closest(V2(0.5, 0.3)), V2(0.5, 0.0), V2(0, 1), 0.3);
  expectPoint(s.closest(V2(0.5, -0.2)), V2(0.5, 0.0), V2(0, 1), -0.2);   // nearer seg 1
  expectPoint(s.closest(V2(1.2, -0.5)), V2(1.0, -0.5), V2(1, 0), 0.2);
  expectPoint(s.closest(V2(0.8, -0.5)), V2(1.0, -0.5), V2(1, 0), -0.2);  // nearer seg 2
  const Surface l = leftTurn();
  expectPoint(l.closest(V2(0.8, 0.3)), V2(1.0, 0.3), V2(-1, 0), 0.2);
  expectPoint(l.closest(V2(0.7, 0.2)), V2(0.7, 0.0), V2(0, 1), 0.2);
}

TEST(Surface, PolylineConvexVertexRegionNormalPointsFromVertexToX) {
  const Surface s = rightTurn();
  expectPoint(s.closest(V2(1.3, 0.4)), V2(1, 0), V2(0.6, 0.8), 0.5);
  // Around the corner the normal turns continuously from (0,1) to (1,0).
  for (int k = 0; k <= 90; ++k) {
    const double phi = M_PI / 2.0 * (1.0 - k / 90.0);
    const V2 dir(std::cos(phi), std::sin(phi));
    const SurfacePoint p = s.closest(V2(1, 0) + 0.25 * dir);
    expectNear(p.normal, dir, 1e-12, "normal around the convex corner");
    EXPECT_NEAR(p.signed_distance, 0.25, 1e-12);
  }
}

TEST(Surface, PolylineConcaveVertexRegionUsesNearerSegmentNormal) {
  const Surface s = leftTurn();
  // Behind the concave corner (x > 1, y < 0) the vertex is closest, inside.
  expectPoint(s.closest(V2(1.3, -0.4)), V2(1, 0), V2(-1, 0), -0.5);  // x = 1 line nearer
  expectPoint(s.closest(V2(1.4, -0.3)), V2(1, 0), V2(0, 1), -0.5);   // y = 0 line nearer
}

TEST(Surface, PolylineEndPoints) {
  const Surface s = rightTurn();
  expectPoint(s.closest(V2(-0.3, 0.4)), V2(0, 0), V2(-0.6, 0.8), 0.5);   // outside start cap
  expectPoint(s.closest(V2(-0.3, -0.4)), V2(0, 0), V2(0, 1), -0.5);      // inside start cap
  expectPoint(s.closest(V2(1.4, -1.3)), V2(1, -1), V2(0.8, -0.6), 0.5);  // outside end cap
  expectPoint(s.closest(V2(0.6, -1.3)), V2(1, -1), V2(1, 0), -0.5);      // inside end cap
  // Exactly on a vertex: distance 0, the bisector of the two normals.
  const SurfacePoint v = s.closest(V2(1, 0));
  expectPoint(v, V2(1, 0), V2(std::sqrt(0.5), std::sqrt(0.5)), 0.0);
}

// Distance by dense sampling of the segments, side by the known obstacle region.
void checkPolylineAgainstSampling(const Surface& s, const std::vector<V2>& pts,
                                  const std::function<bool(const V2&)>& inside, int seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(0.05, 1.95), uy(-0.95, 0.95);
  const int samples = 20000;
  for (int trial = 0; trial < 300; ++trial) {
    const V2 x(ux(rng), uy(rng));
    double best = INFINITY;
    for (size_t k = 0; k + 1 < pts.size(); ++k) {
      for (int j = 0; j <= samples; ++j) {
        const V2 y = pts[k] + (pts[k + 1] - pts[k]) * (static_cast<double>(j) / samples);
        best = std::min(best, (x - y).norm());
      }
    }
    const SurfacePoint p = s.closest(x);
    expectConsistent(p, x);
    // The sampled minimum is within half a sample spacing (2.5e-5) above the truth.
    EXPECT_LE(std::abs(p.signed_distance), best + 1e-12);
    EXPECT_GE(std::abs(p.signed_distance), best - 2.6e-5);
    if (std::abs(p.signed_distance) > 1e-9) {
      EXPECT_EQ(p.signed_distance < 0.0, inside(x)) << x.transpose();
    }
  }
}

TEST(Surface, PolylineMatchesSamplingAndObstacleSide) {
  const std::vector<V2> right{V2(0, 0), V2(1, 0), V2(1, -1)};
  checkPolylineAgainstSampling(Surface::polyline(right), right,
                               [](const V2& x) { return x.x() < 1.0 && x.y() < 0.0; }, 5);
  const std::vector<V2> left{V2(0, 0), V2(1, 0), V2(1, 1)};
  checkPolylineAgainstSampling(Surface::polyline(left), left,
                               [](const V2& x) { return x.x() > 1.0 || x.y() < 0.0; }, 6);
}

TEST(Surface, RejectsDegenerateGeometryByName) {
  EXPECT_EQ(rejectionOf([] { Surface::line(V2(1, 2), V2(1, 2)); }), "b");
  EXPECT_EQ(rejectionOf([] { Surface::line(V2(NAN, 2), V2(1, 2)); }), "a");
  EXPECT_EQ(rejectionOf([] { Surface::circle(V2(0, 0), 0.0); }), "radius");
  EXPECT_EQ(rejectionOf([] { Surface::circle(V2(0, 0), -1.0); }), "radius");
  EXPECT_EQ(rejectionOf([] { Surface::circle(V2(0, INFINITY), 1.0); }), "center");
  EXPECT_EQ(rejectionOf([] { Surface::polyline({V2(0, 0)}); }), "points");
  EXPECT_EQ(rejectionOf([] { Surface::polyline({V2(0, 0), V2(1, 0), V2(1, 0)}); }), "points[2]");
  EXPECT_EQ(rejectionOf([] { Surface::polyline({V2(0, 0), V2(1, 0), V2(0.5, 0)}); }),
            "points[2]");
  EXPECT_EQ(rejectionOf([] { Surface::polyline({V2(0, 0), V2(NAN, 0)}); }), "points[1]");
  EXPECT_EQ(rejectionOf([] { Surface::polyline({V2(0, 0), V2(1, 0), V2(2, 0)}); }),
            "(accepted)");  // collinear vertices are fine
}

TEST(Surface, ClosestDoesNotAllocate) {
  const Surface line = Surface::line(V2(0, 0), V2(1, 0));
  const Surface circle = Surface::circle(V2(0, 0), 1.0);
  const Surface poly = Surface::polyline({V2(0, 0), V2(1, 0), V2(1, 1), V2(2, 2)});
  double sink = 0.0;
  softarm::testing::AllocationCounter counter;
  for (int k = 0; k < 100; ++k) {
    const V2 x(0.01 * k, 0.5 - 0.02 * k);
    sink += line.closest(x).signed_distance + circle.closest(x).signed_distance +
            poly.closest(x).signed_distance;
  }
  EXPECT_EQ(counter.allocations(), 0u);
  EXPECT_TRUE(std::isfinite(sink));
}

}  // namespace
