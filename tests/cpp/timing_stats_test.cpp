// The daemon's loop timing histogram (cpp/apps/controller/timing_stats.hpp):
// its quantiles against an independent oracle — the samples sorted, the
// ceil(q * n)-th smallest mapped to the midpoint of its bucket (clamped to
// the maximum) — so the two-level walk (group totals, then buckets) and the
// clearing of only the groups in use must give exactly what a full scan of
// sorted samples gives.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <random>
#include <vector>

#include "timing_stats.hpp"

namespace {

using softarm::daemon::DurationHistogram;

double oracle(std::vector<int64_t> v, double q) {
  std::sort(v.begin(), v.end());
  const auto rank = std::max<size_t>(1, static_cast<size_t>(std::ceil(q * static_cast<double>(v.size()))));
  const int b = DurationHistogram::bucketOf(v[rank - 1]);
  const double mid = 0.5 * static_cast<double>(DurationHistogram::bucketLow(b) + DurationHistogram::bucketHigh(b));
  return std::min(static_cast<double>(v.back()), mid);
}

void expectQuantiles(const DurationHistogram& h, const std::vector<int64_t>& v) {
  double p50 = -1.0, p99 = -1.0;
  h.medianAndP99(&p50, &p99);
  EXPECT_EQ(p50, oracle(v, 0.50));
  EXPECT_EQ(p99, oracle(v, 0.99));
  EXPECT_EQ(h.count(), v.size());
  EXPECT_EQ(h.max(), *std::max_element(v.begin(), v.end()));
}

TEST(TimingStats, QuantilesMatchSortedSamples) {
  std::mt19937_64 rng(15);
  // Periods near 1 ms with a tail, compute near 30 µs, sub-256 ns exact
  // buckets, and values spread over many powers of two.
  std::lognormal_distribution<double> spread(std::log(30000.0), 2.0);
  std::normal_distribution<double> period(1e6, 2e4);
  for (int trial = 0; trial < 40; ++trial) {
    auto h = std::make_unique<DurationHistogram>();
    std::vector<int64_t> v;
    const int n = 1 + trial * 97;
    for (int i = 0; i < n; ++i) {
      int64_t x;
      switch (i % 3) {
        case 0: x = static_cast<int64_t>(spread(rng)); break;
        case 1: x = static_cast<int64_t>(period(rng)); break;
        default: x = static_cast<int64_t>(rng() % 300); break;
      }
      x = std::max<int64_t>(x, 0);
      h->add(x);
      v.push_back(x);
    }
    expectQuantiles(*h, v);
  }
}

TEST(TimingStats, ClearForgetsEverySampleAndCountsAgain) {
  auto h = std::make_unique<DurationHistogram>();
  for (int64_t x : {5, 700, 1000000, 123456789}) h->add(x);
  h->clear();
  double p50 = -1.0, p99 = -1.0;
  h->medianAndP99(&p50, &p99);
  EXPECT_EQ(h->count(), 0u);
  EXPECT_EQ(p50, 0.0);
  EXPECT_EQ(p99, 0.0);
  // After a clear only the new samples count: none of the old buckets remain.
  const std::vector<int64_t> v = {40000, 41000, 39000, 2000000};
  for (int64_t x : v) h->add(x);
  expectQuantiles(*h, v);
}

TEST(TimingStats, BeyondTheRangeLandsInTheLastBucketClampedToTheMaximum) {
  auto h = std::make_unique<DurationHistogram>();
  const std::vector<int64_t> v = {int64_t{1} << 45, int64_t{1} << 46};
  for (int64_t x : v) h->add(x);
  double p50 = -1.0, p99 = -1.0;
  h->medianAndP99(&p50, &p99);
  const int last = DurationHistogram::kBuckets - 1;
  const double mid = 0.5 * static_cast<double>(DurationHistogram::bucketLow(last) + DurationHistogram::bucketHigh(last));
  EXPECT_EQ(p50, mid);
  EXPECT_EQ(p99, mid);
}

}  // namespace
