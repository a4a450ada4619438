// The wall loop's phase lock (cpp/apps/controller/phase_lock.hpp), driven the
// way runWall drives it: a deadline grid of period P, each frame handed over
// at the first deadline at or after its arrival, one step() per tick added to
// the next deadline. The source is an independent clock: its own period (a
// drift in ppm), start phase, jitter, dropouts and stalls, from a seeded
// generator. Judged on what the loop feels: the wait from a frame's arrival to
// the deadline that takes it, the spacing of the deadlines, the lock state.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "../../cpp/apps/controller/phase_lock.hpp"

namespace {

using softarm::daemon::PhaseLock;
using softarm::daemon::PhaseLockParams;
using softarm::daemon::PhaseLockState;

constexpr int64_t kP = 1000000;  // 1 kHz

struct Source {
  double rate_hz = 250.0;
  double drift_ppm = 0.0;     // > 0: the source's clock runs fast
  double start_ns = 0.37 * kP;  // the first frame, against the grid's start
  double jitter_ns = 0.0;     // |N(0, jitter)| added to each arrival (delays only)
  double dropout = 0.0;       // frame missing
  double stall = 0.0;         // frame delayed by stall_ns
  double stall_ns = 300000.0;
  double until_s = 1e9;       // no frame after this
  double from_s = 0.0;        // no frame before this
};

struct LoopRun {
  std::vector<int64_t> spacing;  // deadline to deadline
  std::vector<int64_t> waits;    // arrival -> the deadline that took it, per frame
  std::vector<double> wait_time_s;
  std::vector<PhaseLockState> state_per_tick;
  std::vector<int64_t> shifts;
};

// `seconds` of the loop against `src`; `lock` persists, so runs chain.
LoopRun simulate(PhaseLock& lock, const Source& src, double seconds, uint32_t seed, int64_t* deadline,
             double* source_t, int64_t* frame_index) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double frame_period = 1e9 / src.rate_hz / (1.0 + src.drift_ppm * 1e-6);
  LoopRun run;
  std::vector<int64_t> arrivals;  // not yet taken, in order
  const int64_t end = *deadline + static_cast<int64_t>(seconds * 1e9);
  int64_t previous = *deadline - kP;
  while (*deadline < end) {
    // The frames that arrive up to this deadline.
    for (;;) {
      const double nominal = src.start_ns + static_cast<double>(*frame_index) * frame_period;
      if (nominal > static_cast<double>(*deadline)) break;
      ++*frame_index;
      const double t_s = nominal * 1e-9;
      if (t_s < src.from_s || t_s > src.until_s || u(rng) < src.dropout) continue;
      double a = nominal + std::abs(noise(rng)) * src.jitter_ns;
      if (u(rng) < src.stall) a += src.stall_ns;
      arrivals.push_back(static_cast<int64_t>(std::llround(a)));
    }
    std::sort(arrivals.begin(), arrivals.end());
    size_t taken = 0;
    while (taken < arrivals.size() && arrivals[taken] <= *deadline) {
      lock.onArrival(arrivals[taken], *deadline);
      run.waits.push_back(*deadline - arrivals[taken]);
      run.wait_time_s.push_back(static_cast<double>(*deadline) * 1e-9);
      ++taken;
    }
    arrivals.erase(arrivals.begin(), arrivals.begin() + static_cast<long>(taken));
    const int64_t shift = lock.step(*deadline);
    run.shifts.push_back(shift);
    run.state_per_tick.push_back(lock.state());
    run.spacing.push_back(*deadline - previous);
    previous = *deadline;
    *deadline += kP + shift;
  }
  *source_t = static_cast<double>(*deadline) * 1e-9;
  return run;
}

LoopRun simulate(PhaseLock& lock, const Source& src, double seconds, uint32_t seed = 1) {
  int64_t deadline = kP;
  double t = 0;
  int64_t k = 0;
  return simulate(lock, src, seconds, seed, &deadline, &t, &k);
}

PhaseLockParams params() {
  PhaseLockParams p;
  p.period_ns = kP;
  return p;
}

// The waits of the frames taken after `after_s`.
std::vector<int64_t> waitsAfter(const LoopRun& r, double after_s) {
  std::vector<int64_t> out;
  for (size_t i = 0; i < r.waits.size(); ++i) {
    if (r.wait_time_s[i] >= after_s) out.push_back(r.waits[i]);
  }
  return out;
}

int64_t quantile(std::vector<int64_t> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(q * static_cast<double>(v.size() - 1))];
}

void expectSpacingBounded(const LoopRun& r, const PhaseLockParams& p) {
  for (size_t i = 1; i < r.spacing.size(); ++i) {
    ASSERT_GE(r.spacing[i], kP - p.max_step_ns) << "tick " << i;
    ASSERT_LE(r.spacing[i], kP + p.max_step_ns) << "tick " << i;
  }
}

TEST(PhaseLock, LocksToASourceDrifting100ppmEitherWay) {
  for (const double ppm : {100.0, -100.0}) {
    for (const double start : {0.05, 0.37, 0.5, 0.93}) {
      PhaseLock lock(params());
      Source src;
      src.drift_ppm = ppm;
      src.start_ns = start * kP;
      const LoopRun r = simulate(lock, src, 60.0);
      EXPECT_TRUE(lock.locked()) << ppm << " ppm, start " << start;
      EXPECT_EQ(lock.unlocks(), 0u);
      // Pulled in within a second; from then on every frame waits `margin`
      // (±3 µs: the source moves 0.4 µs a frame, which the proportional lock
      // follows 0.4 µs / gain behind).
      for (const int64_t w : waitsAfter(r, 1.0)) {
        ASSERT_NEAR(static_cast<double>(w), static_cast<double>(lock.params().margin_ns), 3000.0)
            << ppm << " ppm, start " << start;
      }
      expectSpacingBounded(r, lock.params());
    }
  }
}

TEST(PhaseLock, WithoutTheLockAFrameWaitsAnywhereInThePeriod) {
  // The reference the lock is there to beat: the same source on the plain grid.
  PhaseLockParams p = params();
  p.lock_frames = 1 << 30;  // never locks
  PhaseLock lock(p);
  Source src;
  src.drift_ppm = 100.0;
  const LoopRun r = simulate(lock, src, 60.0);
  const std::vector<int64_t> w = waitsAfter(r, 1.0);
  EXPECT_GT(*std::max_element(w.begin(), w.end()) - *std::min_element(w.begin(), w.end()), kP / 10)
      << "100 ppm over 60 s moves the phase by 6 ms: every wait in [0, P)";
  EXPECT_FALSE(lock.locked());
}

TEST(PhaseLock, StaysLockedUnderJitterDropoutsAndStalls) {
  PhaseLock lock(params());
  Source src;
  src.drift_ppm = 100.0;
  src.jitter_ns = 15000.0;  // |N(0, 15 µs)| on every frame
  src.dropout = 0.01;       // as the plant's emulation
  src.stall = 0.002;        // and now and then a frame 300 µs late
  const LoopRun r = simulate(lock, src, 60.0, 7);
  EXPECT_TRUE(lock.locked());
  EXPECT_EQ(lock.locks(), 1u);
  EXPECT_EQ(lock.unlocks(), 0u);
  const std::vector<int64_t> w = waitsAfter(r, 2.0);
  // The lock sits on the mean arrival: the median frame waits about the
  // margin less the mean delay, and a frame later than the margin misses the
  // tick (a period's wait) only in the tail.
  EXPECT_NEAR(static_cast<double>(quantile(w, 0.5)), static_cast<double>(lock.params().margin_ns), 20000.0);
  size_t missed = 0;
  for (const int64_t x : w) missed += x > kP / 2 ? 1 : 0;
  EXPECT_LT(static_cast<double>(missed), 0.02 * static_cast<double>(w.size()));
  expectSpacingBounded(r, lock.params());
}

TEST(PhaseLock, DoesNotLockForANonIntegerRatio) {
  for (const double rate : {300.0, 312.5, 400.0, 1250.0, 2000.0}) {
    PhaseLock lock(params());
    Source src;
    src.rate_hz = rate;
    src.drift_ppm = 100.0;
    const LoopRun r = simulate(lock, src, 20.0);
    EXPECT_EQ(lock.locks(), 0u) << rate << " Hz";
    for (const int64_t s : r.shifts) ASSERT_EQ(s, 0) << rate << " Hz: the plain grid";
  }
}

TEST(PhaseLock, LocksForEveryWholeRatio) {
  for (const double rate : {1000.0, 500.0, 250.0, 100.0}) {
    PhaseLock lock(params());
    Source src;
    src.rate_hz = rate;
    src.drift_ppm = 100.0;
    const LoopRun r = simulate(lock, src, 20.0);
    EXPECT_TRUE(lock.locked()) << rate << " Hz";
    for (const int64_t w : waitsAfter(r, 3.0)) {
      // 100 ppm of a 10 ms frame period is 1 µs a frame: 4 µs behind.
      ASSERT_NEAR(static_cast<double>(w), static_cast<double>(lock.params().margin_ns), 6000.0) << rate;
    }
  }
}

TEST(PhaseLock, FallsBackToThePlainGridWhenMocapStopsAndRelocksWhenItReturns) {
  PhaseLock lock(params());
  Source src;
  src.drift_ppm = 100.0;
  src.until_s = 5.0;
  int64_t deadline = kP, k = 0;
  double t = 0;
  const LoopRun before = simulate(lock, src, 5.0, 1, &deadline, &t, &k);
  ASSERT_TRUE(lock.locked());
  const LoopRun quiet = simulate(lock, src, 2.0, 2, &deadline, &t, &k);
  EXPECT_FALSE(lock.locked());
  EXPECT_EQ(lock.unlocks(), 1u);
  // Unlocked within lost_after (+ a tick) of the last frame, then the plain
  // grid: every deadline exactly one period after the previous one.
  const size_t lost_tick = static_cast<size_t>(lock.params().lost_after_ns / kP) + 6;
  for (size_t i = lost_tick; i < quiet.state_per_tick.size(); ++i) {
    ASSERT_EQ(quiet.state_per_tick[i], PhaseLockState::kSearching) << i;
    ASSERT_EQ(quiet.shifts[i], 0) << i;
  }
  for (size_t i = lost_tick + 1; i < quiet.spacing.size(); ++i) ASSERT_EQ(quiet.spacing[i], kP);
  // The source comes back (its own phase has moved on): locked again.
  src.until_s = 1e9;
  const LoopRun after = simulate(lock, src, 5.0, 3, &deadline, &t, &k);
  EXPECT_TRUE(lock.locked());
  EXPECT_EQ(lock.locks(), 2u);
  for (const int64_t w : waitsAfter(after, t - 2.0)) {
    ASSERT_NEAR(static_cast<double>(w), static_cast<double>(lock.params().margin_ns), 3000.0);
  }
  expectSpacingBounded(before, lock.params());
  expectSpacingBounded(after, lock.params());
}

TEST(PhaseLock, FallsBackToThePlainGridWhenMocapJittersTooMuch) {
  PhaseLock lock(params());
  Source src;
  src.drift_ppm = 100.0;
  int64_t deadline = kP, k = 0;
  double t = 0;
  simulate(lock, src, 5.0, 1, &deadline, &t, &k);
  ASSERT_TRUE(lock.locked());
  src.jitter_ns = 250000.0;  // |N(0, 250 µs)|: the phase says nothing any more
  const LoopRun noisy = simulate(lock, src, 10.0, 4, &deadline, &t, &k);
  EXPECT_FALSE(lock.locked());
  EXPECT_EQ(lock.unlocks(), 1u);
  EXPECT_GT(lock.jitterNs(), static_cast<double>(lock.params().unlock_jitter_ns));
  // After the unlock (within the first second), no shift at all.
  for (size_t i = 1000; i < noisy.shifts.size(); ++i) ASSERT_EQ(noisy.shifts[i], 0) << i;
  expectSpacingBounded(noisy, lock.params());
}

TEST(PhaseLock, StepIsBoundedAndSumsToTheErrorItSteers) {
  // One frame error far off: the shift comes in max_step pieces, never more.
  PhaseLockParams p = params();
  p.lock_frames = 1;
  p.gain = 1.0;
  PhaseLock lock(p);
  // Jitter starts at P/4: feed steady frames until locked.
  int64_t grid = 0;
  while (!lock.locked()) {
    grid += 4 * kP;
    lock.onArrival(grid - p.margin_ns + 123456, grid);  // 123.456 µs after the target
  }
  int64_t total = 0;
  for (int i = 0; i < 100; ++i) {
    const int64_t s = lock.step(grid);
    ASSERT_LE(std::llabs(s), p.max_step_ns);
    total += s;
  }
  EXPECT_EQ(total, 123456);
  EXPECT_EQ(lock.phaseErrorNs(), 123456);
}

}  // namespace
