// sinc/versc and their derivatives: series branch vs closed forms in long
// double, exact values at 0, and agreement of the two branches at the seam.
#include <gtest/gtest.h>

#include <cmath>

#include "softarm/pcc_series.hpp"

namespace {

struct Ref {
  long double f, d1, d2, d3;
};

// Closed forms in extended precision: the independent reference away from 0.
Ref sincRef(long double x) {
  const long double s = std::sin(x), c = std::cos(x);
  return {s / x, c / x - s / (x * x), -s / x - 2 * c / (x * x) + 2 * s / (x * x * x),
          -c / x + 3 * s / (x * x) + 6 * c / (x * x * x) - 6 * s / (x * x * x * x)};
}
Ref verscRef(long double x) {
  const long double s = std::sin(x), c = std::cos(x), o = 1 - c;
  return {o / x, s / x - o / (x * x), c / x - 2 * s / (x * x) + 2 * o / (x * x * x),
          -s / x - 3 * c / (x * x) + 6 * s / (x * x * x) - 6 * o / (x * x * x * x)};
}

TEST(PccSeries, ExactAtZero) {
  const auto s = softarm::sincDerivatives(0.0);
  EXPECT_EQ(s.f, 1.0);
  EXPECT_EQ(s.d1, 0.0);
  EXPECT_DOUBLE_EQ(s.d2, -1.0 / 3.0);
  EXPECT_EQ(s.d3, 0.0);
  const auto v = softarm::verscDerivatives(0.0);
  EXPECT_EQ(v.f, 0.0);
  EXPECT_DOUBLE_EQ(v.d1, 0.5);
  EXPECT_EQ(v.d2, 0.0);
  EXPECT_DOUBLE_EQ(v.d3, -0.25);
}

TEST(PccSeries, MatchesClosedFormEverywhere) {
  // Where the long-double closed form is itself accurate (|x| >= 0.05).
  for (double x : {0.05, -0.1, 0.3, 0.7, -0.999, 1.0, 1.001, -1.5, 2.0, 3.0, -3.1, 6.0, 12.0}) {
    const auto s = softarm::sincDerivatives(x);
    const auto v = softarm::verscDerivatives(x);
    const Ref rs = sincRef(x), rv = verscRef(x);
    EXPECT_NEAR(s.f, static_cast<double>(rs.f), 1e-14) << x;
    EXPECT_NEAR(s.d1, static_cast<double>(rs.d1), 1e-14) << x;
    EXPECT_NEAR(s.d2, static_cast<double>(rs.d2), 1e-13) << x;
    EXPECT_NEAR(s.d3, static_cast<double>(rs.d3), 2e-12) << x;
    EXPECT_NEAR(v.f, static_cast<double>(rv.f), 1e-14) << x;
    EXPECT_NEAR(v.d1, static_cast<double>(rv.d1), 1e-14) << x;
    EXPECT_NEAR(v.d2, static_cast<double>(rv.d2), 1e-13) << x;
    EXPECT_NEAR(v.d3, static_cast<double>(rv.d3), 2e-12) << x;
  }
}

TEST(PccSeries, TinyArgumentsAgreeWithZeroToRounding) {
  const auto s0 = softarm::sincDerivatives(0.0);
  const auto v0 = softarm::verscDerivatives(0.0);
  for (double x : {1e-9, -1e-9, 1e-12}) {
    const auto s = softarm::sincDerivatives(x);
    const auto v = softarm::verscDerivatives(x);
    EXPECT_NEAR(s.f, s0.f, 1e-16);
    EXPECT_NEAR(s.d1, -x / 3.0, 1e-20);  // leading term of the odd derivative
    EXPECT_NEAR(s.d2, s0.d2, 1e-16);
    EXPECT_NEAR(v.f, x / 2.0, 1e-22);
    EXPECT_NEAR(v.d1, v0.d1, 1e-16);
    EXPECT_NEAR(v.d3, v0.d3, 1e-16);
  }
}

TEST(PccSeries, BranchesMeetAtTheSeam) {
  // Either side of |x| = 1 within a few ulps in x: values continuous to 1e-14.
  const double below = std::nextafter(1.0, 0.0), above = 1.0;
  const auto a = softarm::sincDerivatives(below), b = softarm::sincDerivatives(above);
  EXPECT_NEAR(a.f, b.f, 1e-14);
  EXPECT_NEAR(a.d1, b.d1, 1e-14);
  EXPECT_NEAR(a.d2, b.d2, 1e-14);
  EXPECT_NEAR(a.d3, b.d3, 1e-13);
  const auto c = softarm::verscDerivatives(-below), d = softarm::verscDerivatives(-above);
  EXPECT_NEAR(c.f, d.f, 1e-14);
  EXPECT_NEAR(c.d1, d.d1, 1e-14);
  EXPECT_NEAR(c.d2, d.d2, 1e-14);
  EXPECT_NEAR(c.d3, d.d3, 1e-13);
}

}  // namespace
