#include "wire_format.hpp"

#include <cstring>

#include "softarm/contact_sensor_t.hpp"
#include "softarm/mocap_frame_t.hpp"
#include "softarm/sim_clock_t.hpp"
#include "softarm/task_command_t.hpp"
#include "softarm/valve_state_t.hpp"

namespace softarm::daemon {
namespace {

// Encoded sizes of the fixed parts (LCM: big-endian, no padding, nested
// structs without their own fingerprint).
constexpr size_t kFingerprint = 8;
constexpr size_t kInt64 = 8, kInt32 = 4, kInt8 = 1, kDouble = 8, kBoolean = 1;
constexpr size_t kMocapBody = kInt32 + 3 * kDouble + 4 * kDouble + kBoolean;

class Cursor {
 public:
  Cursor(const void* data, size_t size) : p_(static_cast<const uint8_t*>(data)), left_(size) {}

  bool fingerprint(int64_t expected) {
    if (left_ < kFingerprint) return false;
    uint64_t v = 0;
    for (size_t i = 0; i < kFingerprint; ++i) v = (v << 8) | p_[i];
    advance(kFingerprint);
    return v == static_cast<uint64_t>(expected);
  }
  bool skip(uint64_t bytes) {
    if (bytes > left_) return false;
    advance(static_cast<size_t>(bytes));
    return true;
  }
  bool int64(int64_t* out) {
    if (left_ < kInt64) return false;
    uint64_t v = 0;
    for (size_t i = 0; i < kInt64; ++i) v = (v << 8) | p_[i];
    std::memcpy(out, &v, sizeof v);
    advance(kInt64);
    return true;
  }
  bool int32(int32_t* out) {
    if (left_ < kInt32) return false;
    const uint32_t v = (uint32_t{p_[0]} << 24) | (uint32_t{p_[1]} << 16) | (uint32_t{p_[2]} << 8) | p_[3];
    std::memcpy(out, &v, sizeof v);
    advance(kInt32);
    return true;
  }
  bool float64(double* out) {
    int64_t bits = 0;
    if (!int64(&bits)) return false;
    std::memcpy(out, &bits, sizeof bits);
    return true;
  }
  const uint8_t* here() const { return p_; }
  size_t left() const { return left_; }

 private:
  void advance(size_t n) {
    p_ += n;
    left_ -= n;
  }
  const uint8_t* p_;
  size_t left_;
};

WireError done(const Cursor& c) { return c.left() == 0 ? WireError::kNone : WireError::kTrailingBytes; }

// A fixed-size message: fingerprint and exactly `body` bytes.
WireError fixedSize(const void* data, size_t size, int64_t hash, size_t body) {
  Cursor c(data, size);
  if (size < kFingerprint) return WireError::kTruncated;
  if (!c.fingerprint(hash)) return WireError::kBadFingerprint;
  if (!c.skip(body)) return WireError::kTruncated;
  return done(c);
}

// A count followed by count elements of `element` bytes.
WireError countedArray(Cursor& c, int32_t* count, size_t element) {
  if (!c.int32(count)) return WireError::kTruncated;
  if (*count < 0) return WireError::kBadCount;
  if (!c.skip(static_cast<uint64_t>(*count) * element)) return WireError::kTruncated;
  return WireError::kNone;
}

}  // namespace

const char* toString(WireError e) {
  switch (e) {
    case WireError::kNone: return "ok";
    case WireError::kBadFingerprint: return "bad_fingerprint";
    case WireError::kTruncated: return "truncated";
    case WireError::kTrailingBytes: return "trailing_bytes";
    case WireError::kBadCount: return "bad_count";
    case WireError::kTooMany: return "too_many";
  }
  return "?";
}

WireError checkMocapFrame(const void* data, size_t size) {
  Cursor c(data, size);
  if (size < kFingerprint) return WireError::kTruncated;
  if (!c.fingerprint(softarm::mocap_frame_t::getHash())) return WireError::kBadFingerprint;
  if (!c.skip(kInt64)) return WireError::kTruncated;
  int32_t bodies = 0;
  if (!c.int32(&bodies)) return WireError::kTruncated;
  if (bodies < 0) return WireError::kBadCount;
  if (bodies > kMaxMocapBodies) return WireError::kTooMany;
  if (!c.skip(static_cast<uint64_t>(bodies) * kMocapBody)) return WireError::kTruncated;
  return done(c);
}

WireError checkContactSensor(const void* data, size_t size) {
  return fixedSize(data, size, softarm::contact_sensor_t::getHash(), kInt64 + 2 * kDouble + kBoolean);
}

namespace {

// The body of a task_command_t (after its fingerprint, or nested in a
// sim_clock_t, where nested structs carry none).
WireError checkTaskBody(Cursor& c) {
  if (!c.skip(kInt64 + kInt64 + kInt8 + kInt8)) return WireError::kTruncated;  // utime, id, mode, reference
  int32_t segments = 0, samples = 0, length = 0, chambers = 0;
  if (WireError e = countedArray(c, &segments, kDouble); e != WireError::kNone) return e;
  if (!c.skip(3 * kDouble)) return WireError::kTruncated;  // cosine offset, amplitude, period
  if (WireError e = countedArray(c, &samples, kDouble); e != WireError::kNone) return e;
  // sample_values[num_samples][num_segments]
  if (!c.skip(static_cast<uint64_t>(samples) * static_cast<uint64_t>(segments) * kDouble)) {
    return WireError::kTruncated;
  }
  if (!c.skip(kBoolean)) return WireError::kTruncated;  // use_integral
  // string: int32 length including the terminating NUL, then the bytes.
  if (!c.int32(&length)) return WireError::kTruncated;
  if (length < 1) return WireError::kBadCount;
  if (static_cast<size_t>(length) > c.left()) return WireError::kTruncated;
  if (c.here()[length - 1] != 0) return WireError::kBadCount;
  c.skip(static_cast<uint64_t>(length));
  if (!c.skip(4 * kDouble)) return WireError::kTruncated;  // x_approach, x_target
  return countedArray(c, &chambers, kDouble);
}

}  // namespace

WireError checkSimClock(const void* data, size_t size, SimClockFields* fields) {
  Cursor c(data, size);
  if (size < kFingerprint) return WireError::kTruncated;
  if (!c.fingerprint(softarm::sim_clock_t::getHash())) return WireError::kBadFingerprint;
  int64_t utime = 0, seq = 0;
  if (!c.int64(&utime) || !c.int64(&seq)) return WireError::kTruncated;
  int32_t tasks = 0;
  if (!c.int32(&tasks)) return WireError::kTruncated;
  if (tasks < 0) return WireError::kBadCount;
  if (tasks > kMaxClockTasks) return WireError::kTooMany;
  for (int32_t k = 0; k < tasks; ++k) {
    if (WireError e = checkTaskBody(c); e != WireError::kNone) return e;
  }
  if (WireError e = done(c); e != WireError::kNone) return e;
  if (fields != nullptr) *fields = SimClockFields{utime, seq, tasks};
  return WireError::kNone;
}

namespace {

// string: int32 length including the terminating NUL, then the bytes.
WireError checkString(Cursor& c) {
  int32_t length = 0;
  if (!c.int32(&length)) return WireError::kTruncated;
  if (length < 1) return WireError::kBadCount;
  if (static_cast<size_t>(length) > c.left()) return WireError::kTruncated;
  if (c.here()[length - 1] != 0) return WireError::kBadCount;
  c.skip(static_cast<uint64_t>(length));
  return WireError::kNone;
}

}  // namespace

WireError checkValveState(const void* data, size_t size, ValveStateFields* fields) {
  Cursor c(data, size);
  if (size < kFingerprint) return WireError::kTruncated;
  if (!c.fingerprint(softarm::valve_state_t::getHash())) return WireError::kBadFingerprint;
  int64_t utime = 0;
  if (!c.int64(&utime)) return WireError::kTruncated;
  // cycle, command_seq, command_utime, connection, source, estop_latched
  if (!c.skip(3 * kInt64 + 2 * kInt8 + kBoolean)) return WireError::kTruncated;
  int32_t chambers = 0;
  if (!c.int32(&chambers)) return WireError::kTruncated;
  if (chambers < 0) return WireError::kBadCount;
  if (chambers > kMaxValveChambers) return WireError::kTooMany;
  if (!c.skip(static_cast<uint64_t>(chambers) * kDouble)) return WireError::kTruncated;  // requested
  ValveStateFields local;
  ValveStateFields& f = fields != nullptr ? *fields : local;
  for (int32_t j = 0; j < chambers; ++j) {
    if (!c.float64(&f.setpoints[static_cast<size_t>(j)])) return WireError::kTruncated;
  }
  for (int32_t j = 0; j < chambers; ++j) {
    if (!c.float64(&f.actual[static_cast<size_t>(j)])) return WireError::kTruncated;
  }
  if (!c.skip(static_cast<uint64_t>(chambers) * kBoolean + kInt32)) return WireError::kTruncated;  // limited, status_word
  int32_t valves = 0, counters = 0;
  if (WireError e = countedArray(c, &valves, kInt32); e != WireError::kNone) return e;  // diagnostics
  if (WireError e = checkString(c); e != WireError::kNone) return e;                    // last_error
  if (!c.int32(&counters)) return WireError::kTruncated;
  if (counters < 0) return WireError::kBadCount;
  for (int32_t k = 0; k < counters; ++k) {
    if (WireError e = checkString(c); e != WireError::kNone) return e;  // counter_names
  }
  if (!c.skip(static_cast<uint64_t>(counters) * kInt64)) return WireError::kTruncated;  // counter_values
  if (WireError e = done(c); e != WireError::kNone) return e;
  f.utime = utime;
  f.num_chambers = chambers;
  return WireError::kNone;
}

WireError checkTaskCommand(const void* data, size_t size) {
  Cursor c(data, size);
  if (size < kFingerprint) return WireError::kTruncated;
  if (!c.fingerprint(softarm::task_command_t::getHash())) return WireError::kBadFingerprint;
  if (WireError e = checkTaskBody(c); e != WireError::kNone) return e;
  return done(c);
}

}  // namespace softarm::daemon
