// Loop timing statistics in fixed memory: a log-linear histogram of
// nanosecond durations (exact below 256 ns, then 256 buckets per power of two,
// so a quantile is the midpoint of a bucket at most 1/256 ≈ 0.4 % of its value
// wide: ±2 µs at 1 ms; up to 2^40 ns ≈ 18 min) gives p50 / p99 since start
// without storing samples; the maximum is kept exactly.
// TimingStats keeps one such histogram per figure since start and per
// one-second window (the last completed window is the "last second").
// Nothing allocates after construction.
// Each power of two (256 buckets) also keeps its total, so a quantile is found
// by walking the 34 groups and then the buckets of one group (~300 reads, not
// the ~3000 below a 1 ms period), and clearing touches only groups that hold
// samples: the status (6 quantile pairs at 50 Hz) and the window's roll (once
// a second, inside a tick) no longer sweep 70 KB histograms through the cache.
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
  static constexpr int kGroups = kBuckets / kSub;  // group g: buckets [g * kSub, (g + 1) * kSub)

  void add(int64_t ns);
  void clear();
  uint64_t count() const { return count_; }
  int64_t max() const { return max_; }
  // p50 and p99 in ns: for each, the midpoint of
  // the bucket holding the ceil(q * count)-th smallest sample, clamped to
  // max(); 0 when empty.
  void medianAndP99(double* p50, double* p99) const;

  static int bucketOf(int64_t ns);
  static int64_t bucketLow(int bucket);   // smallest value of the bucket
  static int64_t bucketHigh(int bucket);  // largest value of the bucket

 private:
  // The midpoint of the bucket holding the rank-th smallest sample (1-based,
  // rank <= count()), clamped to max().
  double valueAtRank(uint64_t rank) const;

  // What every add touches besides its bucket, together on the first lines.
  uint64_t count_ = 0;
  int64_t max_ = 0;
  std::array<uint64_t, kGroups> group_counts_{};
  std::array<uint64_t, kBuckets> counts_{};
};

struct TimingSummary {
  double p50_us = 0.0, p99_us = 0.0, max_us = 0.0;
  uint64_t count = 0;
};

class TimingStats {
 public:
  enum Figure { kPeriod, kCompute, kWakeLatency, kFigures };
  // kCompute (wake -> command published) in its parts, since start only (no
  // window: three histogram updates a tick, not six), for the daemon's stop
  // line and `softarm bench --daemon`: kDrain (wake -> LCM queue drained, wall
  // only), kInputs (drained -> tasks, inputs and Controller::tick done) and
  // kPublish (command encoded and sent).
  enum Part { kDrain, kInputs, kPublish, kParts };

  // now_ns: CLOCK_MONOTONIC of the sample; starts the next window once one
  // second has passed since the current one began.
  void add(Figure f, int64_t ns, int64_t now_ns);

  TimingSummary sinceStart(Figure f) const { return summary(total_[f]); }
  void addPart(Part p, int64_t ns) { parts_[p].add(ns); }
  TimingSummary part(Part p) const { return summary(parts_[p]); }
  // The last completed one-second window (the current one before the first completes).
  TimingSummary lastSecond(Figure f) const;

 private:
  static TimingSummary summary(const DurationHistogram& h);
  void roll(int64_t now_ns);

  std::array<DurationHistogram, kFigures> total_;
  std::array<DurationHistogram, kParts> parts_;
  std::array<std::array<DurationHistogram, kFigures>, 2> window_;
  int current_ = 0;
  bool completed_ = false;
  int64_t window_start_ns_ = -1;
};

}  // namespace softarm::daemon
