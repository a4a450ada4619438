// Loop timing statistics in fixed memory: a log-linear histogram of
// nanosecond durations (exact below 256 ns, then 256 buckets per power of two,
// so a quantile is the midpoint of a bucket at most 1/256 ≈ 0.4 % of its value
// wide: ±2 µs at 1 ms; up to 2^40 ns ≈ 18 min) gives p50 / p99 since start
// without storing samples; the maximum is kept exactly.
// TimingStats keeps one such histogram per figure since start and per
// one-second window (the last completed window is the "last second").
// Nothing allocates after construction.
#pragma once

#include <array>
#include <cstdint>

namespace softarm::daemon {

class DurationHistogram {
 public:
  static constexpr int kSubBits = 8;
  static constexpr int kSub = 1 << kSubBits;
  static constexpr int kMaxExponent = 40;
  static constexpr int kBuckets = (kMaxExponent - kSubBits + 2) * kSub;

  void add(int64_t ns);
  void clear();
  uint64_t count() const { return count_; }
  int64_t max() const { return max_; }
  // p50 and p99 in ns, in one pass over the buckets: for each, the midpoint of
  // the bucket holding the ceil(q * count)-th smallest sample, clamped to
  // max(); 0 when empty.
  void medianAndP99(double* p50, double* p99) const;

  static int bucketOf(int64_t ns);
  static int64_t bucketLow(int bucket);   // smallest value of the bucket
  static int64_t bucketHigh(int bucket);  // largest value of the bucket

 private:
  std::array<uint64_t, kBuckets> counts_{};
  uint64_t count_ = 0;
  int64_t max_ = 0;
};

struct TimingSummary {
  double p50_us = 0.0, p99_us = 0.0, max_us = 0.0;
  uint64_t count = 0;
};

class TimingStats {
 public:
  enum Figure { kPeriod, kCompute, kWakeLatency, kFigures };

  // now_ns: CLOCK_MONOTONIC of the sample; starts the next window once one
  // second has passed since the current one began.
  void add(Figure f, int64_t ns, int64_t now_ns);

  TimingSummary sinceStart(Figure f) const { return summary(total_[f]); }
  // The last completed one-second window (the current one before the first completes).
  TimingSummary lastSecond(Figure f) const;

 private:
  static TimingSummary summary(const DurationHistogram& h);
  void roll(int64_t now_ns);

  std::array<DurationHistogram, kFigures> total_;
  std::array<std::array<DurationHistogram, kFigures>, 2> window_;
  int current_ = 0;
  bool completed_ = false;
  int64_t window_start_ns_ = -1;
};

}  // namespace softarm::daemon
