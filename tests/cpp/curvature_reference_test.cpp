// Reference generators of the curvature controller: closed forms of the
// paper's cosine, finite differences, and hand-computed interpolation.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "softarm/curvature_reference.hpp"
#include "alloc_counter.hpp"

namespace {

using softarm::CurvatureReference;
constexpr double kPi = 3.14159265358979323846;

struct Sample {
  Eigen::VectorXd q, dq, ddq;
  explicit Sample(int n) : q(n), dq(n), ddq(n) {}
};

Sample at(const CurvatureReference& r, double t) {
  Sample s(r.n());
  r.evaluate(t, s.q, s.dq, s.ddq);
  return s;
}

TEST(CurvatureReference, PaperCosineMatchesClosedForm) {
  const auto r = CurvatureReference::cosine(5);
  ASSERT_EQ(r.n(), 5);
  for (double t : {0.0, 0.3, 0.75, 1.5, 2.2, 3.0, 7.9}) {
    const Sample s = at(r, t);
    const double w = 2.0 * kPi / 3.0;
    for (int i = 0; i < 5; ++i) {
      EXPECT_NEAR(s.q[i], kPi / 20.0 - kPi / 24.0 * std::cos(w * t), 1e-15);
      EXPECT_NEAR(s.dq[i], kPi / 24.0 * w * std::sin(w * t), 1e-15);
      EXPECT_NEAR(s.ddq[i], kPi / 24.0 * w * w * std::cos(w * t), 1e-15);
    }
  }
  // At t = 0 the paper's reference starts at its minimum π/20 − π/24.
  EXPECT_NEAR(at(r, 0.0).q[0], kPi / 20.0 - kPi / 24.0, 1e-16);
}

TEST(CurvatureReference, CosineDerivativesMatchFiniteDifferences) {
  Eigen::VectorXd offset(3), amplitude(3);
  offset << 0.1, -0.2, 0.0;
  amplitude << 0.3, 0.05, -0.4;
  const auto r = CurvatureReference::cosine(offset, amplitude, 1.7);
  const double h = 1e-5;
  for (double t : {0.1, 0.9, 2.5}) {
    const Sample s = at(r, t), sp = at(r, t + h), sm = at(r, t - h);
    EXPECT_LT((s.dq - (sp.q - sm.q) / (2 * h)).lpNorm<Eigen::Infinity>(), 1e-9);
    EXPECT_LT((s.ddq - (sp.dq - sm.dq) / (2 * h)).lpNorm<Eigen::Infinity>(), 1e-8);
    EXPECT_LT((s.ddq - (sp.q - 2 * s.q + sm.q) / (h * h)).lpNorm<Eigen::Infinity>(), 1e-4);
  }
}

TEST(CurvatureReference, ConstantHoldsWithZeroDerivatives) {
  Eigen::VectorXd q(2);
  q << 0.2, -0.1;
  const auto r = CurvatureReference::constant(q);
  for (double t : {-1.0, 0.0, 10.0}) {
    const Sample s = at(r, t);
    EXPECT_EQ(s.q, q);
    EXPECT_TRUE(s.dq.isZero(0.0));
    EXPECT_TRUE(s.ddq.isZero(0.0));
  }
}

CurvatureReference threeSamples() {
  Eigen::VectorXd times(3);
  times << 1.0, 2.0, 4.0;
  Eigen::MatrixXd values(3, 2);
  values << 0.0, 1.0,   //
      0.5, 1.0,         //
      -0.5, 3.0;
  return CurvatureReference::sampled(times, values);
}

TEST(CurvatureReference, SampledInterpolatesLinearly) {
  const auto r = threeSamples();
  ASSERT_EQ(r.n(), 2);
  Sample s = at(r, 1.5);  // middle of [1, 2]
  EXPECT_NEAR(s.q[0], 0.25, 1e-15);
  EXPECT_NEAR(s.q[1], 1.0, 1e-15);
  EXPECT_NEAR(s.dq[0], 0.5, 1e-15);
  EXPECT_NEAR(s.dq[1], 0.0, 1e-15);
  EXPECT_TRUE(s.ddq.isZero(0.0));
  s = at(r, 3.5);  // three quarters into [2, 4]
  EXPECT_NEAR(s.q[0], 0.5 - 0.75, 1e-15);
  EXPECT_NEAR(s.q[1], 1.0 + 0.75 * 2.0, 1e-15);
  EXPECT_NEAR(s.dq[0], -0.5, 1e-15);
  EXPECT_NEAR(s.dq[1], 1.0, 1e-15);
  // At an interior sample: its value, and the slope of the interval it starts.
  s = at(r, 2.0);
  EXPECT_NEAR(s.q[0], 0.5, 1e-15);
  EXPECT_NEAR(s.dq[0], -0.5, 1e-15);
  EXPECT_NEAR(s.dq[1], 1.0, 1e-15);
}

TEST(CurvatureReference, SampledHoldsEndValuesOutsideTheSamples) {
  const auto r = threeSamples();
  Sample s = at(r, 0.2);
  EXPECT_EQ(s.q, Eigen::Vector2d(0.0, 1.0));
  EXPECT_TRUE(s.dq.isZero(0.0));
  s = at(r, 4.0);
  EXPECT_EQ(s.q, Eigen::Vector2d(-0.5, 3.0));
  EXPECT_TRUE(s.dq.isZero(0.0));
  s = at(r, 1e9);
  EXPECT_EQ(s.q, Eigen::Vector2d(-0.5, 3.0));
  EXPECT_TRUE(s.dq.isZero(0.0));
  EXPECT_TRUE(s.ddq.isZero(0.0));
  EXPECT_EQ(r.startTime(), 1.0);
  EXPECT_EQ(r.endTime(), 4.0);

  // A single sample is a constant.
  const auto one = CurvatureReference::sampled(Eigen::VectorXd::Constant(1, 0.5),
                                               Eigen::MatrixXd::Constant(1, 3, 0.2));
  for (double t : {0.0, 0.5, 1.0}) {
    s = at(one, t);
    EXPECT_TRUE(s.q.isConstant(0.2, 0.0));
    EXPECT_TRUE(s.dq.isZero(0.0));
  }
}

TEST(CurvatureReference, SampledMatchesBruteForceOnManySamples) {
  // A long irregular grid exercises the binary search against a linear scan.
  const int count = 257;
  Eigen::VectorXd times(count);
  Eigen::MatrixXd values(count, 1);
  double t = -0.3;
  for (int k = 0; k < count; ++k) {
    times[k] = t;
    values(k, 0) = std::sin(0.37 * k) + 0.01 * k;
    t += 0.001 + 0.01 * (k % 7);
  }
  const auto r = CurvatureReference::sampled(times, values);
  Sample s(1);
  for (int j = 0; j < 1000; ++j) {
    const double tq = times[0] + (times[count - 1] - times[0]) * (j + 0.5) / 1000.0;
    int k = 0;
    while (times[k + 1] <= tq) ++k;
    const double slope = (values(k + 1, 0) - values(k, 0)) / (times[k + 1] - times[k]);
    r.evaluate(tq, s.q, s.dq, s.ddq);
    EXPECT_NEAR(s.q[0], values(k, 0) + slope * (tq - times[k]), 1e-13);
    EXPECT_NEAR(s.dq[0], slope, 1e-10 * std::max(1.0, std::abs(slope)));
  }
}

TEST(CurvatureReference, RejectsBadTimesAndValues) {
  Eigen::MatrixXd values = Eigen::MatrixXd::Zero(3, 2);
  Eigen::VectorXd times(3);
  times << 0.0, 1.0, 1.0;  // not strictly increasing
  EXPECT_THROW(CurvatureReference::sampled(times, values), std::invalid_argument);
  times << 0.0, 2.0, 1.0;
  EXPECT_THROW(CurvatureReference::sampled(times, values), std::invalid_argument);
  times << 0.0, std::numeric_limits<double>::quiet_NaN(), 2.0;
  EXPECT_THROW(CurvatureReference::sampled(times, values), std::invalid_argument);
  times << 0.0, 1.0, 2.0;
  EXPECT_THROW(CurvatureReference::sampled(times, Eigen::MatrixXd::Zero(2, 2)),
               std::invalid_argument);
  EXPECT_THROW(CurvatureReference::sampled(Eigen::VectorXd(0), Eigen::MatrixXd(0, 2)),
               std::invalid_argument);
  values(1, 1) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(CurvatureReference::sampled(times, values), std::invalid_argument);
  try {
    times << 0.0, 1.0, 0.5;
    CurvatureReference::sampled(times, Eigen::MatrixXd::Zero(3, 2));
    FAIL() << "accepted decreasing times";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("times[2]"), std::string::npos) << e.what();
  }
  EXPECT_THROW(CurvatureReference::cosine(0), std::invalid_argument);
  EXPECT_THROW(CurvatureReference::cosine(3, 0.1, 0.1, 0.0), std::invalid_argument);
  EXPECT_THROW(CurvatureReference::cosine(3, 0.1, 0.1, -1.0), std::invalid_argument);
  EXPECT_THROW(CurvatureReference::constant(Eigen::VectorXd(0)), std::invalid_argument);
}

TEST(CurvatureReference, EvaluateChecksSizesAndPropagatesNaNTime) {
  const auto r = CurvatureReference::cosine(3);
  Eigen::VectorXd q(3), dq(3), ddq(2);
  EXPECT_THROW(r.evaluate(0.0, q, dq, ddq), std::invalid_argument);
  ddq.resize(3);
  r.evaluate(std::numeric_limits<double>::quiet_NaN(), q, dq, ddq);
  EXPECT_TRUE(q.array().isNaN().all());
  EXPECT_TRUE(dq.array().isNaN().all());
}

TEST(CurvatureReference, EvaluateDoesNotAllocate) {
  Eigen::VectorXd times(4);
  times << 0.0, 0.5, 1.0, 2.0;
  const auto sampled = CurvatureReference::sampled(times, Eigen::MatrixXd::Random(4, 5));
  const auto cosine = CurvatureReference::cosine(5);
  const auto constant = CurvatureReference::constant(Eigen::VectorXd::Constant(5, 0.1));
  Eigen::VectorXd q(5), dq(5), ddq(5);
  softarm::testing::AllocationCounter counter;
  for (int k = 0; k < 300; ++k) {
    const double t = -0.5 + 0.01 * k;
    sampled.evaluate(t, q, dq, ddq);
    cosine.evaluate(t, q, dq, ddq);
    constant.evaluate(t, q, dq, ddq);
  }
  EXPECT_EQ(counter.allocations(), 0u);
}

}  // namespace

namespace {

// maxAbs is the exact bound of |q̄_i(t)|: checked against a dense scan.
TEST(CurvatureReferenceBound, MaxAbsBoundsEveryKind) {
  Eigen::VectorXd c(3);
  c << 0.1, -0.4, 0.2;
  EXPECT_DOUBLE_EQ(softarm::CurvatureReference::constant(c).maxAbs(), 0.4);
  const auto cosine = softarm::CurvatureReference::cosine(2);
  double scanned = 0.0;
  Eigen::VectorXd q(2), dq(2), ddq(2);
  for (double t = 0.0; t < 3.0; t += 1e-3) {
    cosine.evaluate(t, q, dq, ddq);
    scanned = std::max(scanned, q.cwiseAbs().maxCoeff());
  }
  EXPECT_NEAR(cosine.maxAbs(), scanned, 1e-6);
  EXPECT_NEAR(cosine.maxAbs(), M_PI / 20 + M_PI / 24, 1e-15);
  Eigen::VectorXd times(3);
  times << 0.0, 1.0, 2.0;
  Eigen::MatrixXd values(3, 2);
  values << 0.0, 0.1, -0.7, 0.2, 0.3, 0.5;
  EXPECT_DOUBLE_EQ(softarm::CurvatureReference::sampled(times, values).maxAbs(), 0.7);
}

}  // namespace
