#include "timing_stats.hpp"

#include <algorithm>
#include <cmath>

namespace softarm::daemon {

int DurationHistogram::bucketOf(int64_t ns) {
  if (ns < kSub) return ns < 0 ? 0 : static_cast<int>(ns);
  const uint64_t v = static_cast<uint64_t>(ns);
  int exponent = 63 - __builtin_clzll(v);  // >= kSubBits
  if (exponent > kMaxExponent) return kBuckets - 1;
  const int sub = static_cast<int>((v >> (exponent - kSubBits)) & (kSub - 1));
  return (exponent - kSubBits + 1) * kSub + sub;
}

int64_t DurationHistogram::bucketLow(int bucket) {
  if (bucket < kSub) return bucket;
  const int exponent = bucket / kSub + kSubBits - 1;
  const int sub = bucket % kSub;
  return (int64_t{1} << exponent) + (static_cast<int64_t>(sub) << (exponent - kSubBits));
}

int64_t DurationHistogram::bucketHigh(int bucket) {
  if (bucket < kSub) return bucket;
  const int exponent = bucket / kSub + kSubBits - 1;
  return bucketLow(bucket) + (int64_t{1} << (exponent - kSubBits)) - 1;
}

void DurationHistogram::add(int64_t ns) {
  if (ns < 0) ns = 0;
  const int bucket = bucketOf(ns);
  ++counts_[static_cast<size_t>(bucket)];
  ++group_counts_[static_cast<size_t>(bucket / kSub)];
  ++count_;
  max_ = std::max(max_, ns);
}

void DurationHistogram::clear() {
  for (size_t g = 0; g < group_counts_.size(); ++g) {
    if (group_counts_[g] == 0) continue;
    std::fill_n(counts_.begin() + static_cast<std::ptrdiff_t>(g * kSub), kSub, uint64_t{0});
    group_counts_[g] = 0;
  }
  count_ = 0;
  max_ = 0;
}

namespace {

uint64_t rankOf(double q, uint64_t count) {
  return std::max<uint64_t>(1, static_cast<uint64_t>(std::ceil(q * static_cast<double>(count))));
}

}  // namespace

double DurationHistogram::valueAtRank(uint64_t rank) const {
  uint64_t seen = 0;
  for (size_t g = 0; g < group_counts_.size(); ++g) {
    if (seen + group_counts_[g] < rank) {
      seen += group_counts_[g];
      continue;
    }
    for (size_t b = g * kSub; b < (g + 1) * kSub; ++b) {
      seen += counts_[b];
      if (seen >= rank) {
        const int bucket = static_cast<int>(b);
        return std::min(static_cast<double>(max_), 0.5 * static_cast<double>(bucketLow(bucket) + bucketHigh(bucket)));
      }
    }
  }
  return static_cast<double>(max_);  // not reached: the groups hold count() samples
}

void DurationHistogram::medianAndP99(double* p50, double* p99) const {
  *p50 = *p99 = 0.0;
  if (count_ == 0) return;
  *p50 = valueAtRank(rankOf(0.50, count_));
  *p99 = valueAtRank(rankOf(0.99, count_));
}

TimingSummary TimingStats::summary(const DurationHistogram& h) {
  TimingSummary s;
  s.count = h.count();
  double p50 = 0.0, p99 = 0.0;
  h.medianAndP99(&p50, &p99);
  s.p50_us = 1e-3 * p50;
  s.p99_us = 1e-3 * p99;
  s.max_us = 1e-3 * static_cast<double>(h.max());
  return s;
}

void TimingStats::roll(int64_t now_ns) {
  if (window_start_ns_ < 0) window_start_ns_ = now_ns;
  if (now_ns - window_start_ns_ < 1000000000) return;
  current_ ^= 1;
  for (DurationHistogram& h : window_[static_cast<size_t>(current_)]) h.clear();
  completed_ = true;
  // Windows stay aligned to whole seconds from the first sample.
  window_start_ns_ += (now_ns - window_start_ns_) / 1000000000 * 1000000000;
}

void TimingStats::add(Figure f, int64_t ns, int64_t now_ns) {
  roll(now_ns);
  total_[f].add(ns);
  window_[static_cast<size_t>(current_)][f].add(ns);
}

TimingSummary TimingStats::lastSecond(Figure f) const {
  const int which = completed_ ? current_ ^ 1 : current_;
  return summary(window_[static_cast<size_t>(which)][f]);
}

}  // namespace softarm::daemon
