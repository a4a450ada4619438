// Checks of a received LCM payload's layout before the generated decode()
// touches it. The generated C++ decoders trust the wire: they resize vectors
// to the counts they read (a negative or huge num_* means std::length_error or
// an allocation of gigabytes) and a string length of 0 makes assign() throw.
// Walking the layout first — fingerprint, every count against the bytes that
// remain, string terminators, exact total size — makes decode() safe and
// bounded by the datagram, and names what is wrong with a bad message.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace softarm::daemon {

enum class WireError {
  kNone,
  kBadFingerprint,  // another type, or garbage
  kTruncated,       // shorter than its own counts say
  kTrailingBytes,   // longer than its own counts say
  kBadCount,        // a negative count or string length, a string without its terminator
  kTooMany,         // a count above the daemon's limit for that array
};

const char* toString(WireError e);  // "bad_fingerprint", "truncated", ...

// Limits of what the daemon accepts (and preallocates for).
inline constexpr int32_t kMaxMocapBodies = 256;
inline constexpr int32_t kMaxClockTasks = 8;  // tasks carried by one sim clock
// Encoded size of a mocap frame with kMaxMocapBodies bodies.
inline constexpr size_t kMaxMocapFrameBytes = 8 + 8 + 4 + static_cast<size_t>(kMaxMocapBodies) * (4 + 7 * 8 + 1);

WireError checkMocapFrame(const void* data, size_t size);
WireError checkContactSensor(const void* data, size_t size);
// The fixed fields of a sim_clock_t, read by the layout check (no decode).
struct SimClockFields {
  int64_t utime = 0, seq = 0;
  int32_t num_tasks = 0;
};
WireError checkSimClock(const void* data, size_t size, SimClockFields* fields = nullptr);
WireError checkTaskCommand(const void* data, size_t size);

// What the daemon takes of a valve_state_t (SOFTARM_VALVE_STATE, the valve
// bridge's; the rest — texts, counters — is walked over, never decoded, so
// judging a state allocates nothing).
inline constexpr int32_t kMaxValveChambers = 64;
struct ValveStateFields {
  int64_t utime = 0;
  int32_t num_chambers = 0;
  std::array<double, kMaxValveChambers> setpoints{}, actual{};
};
WireError checkValveState(const void* data, size_t size, ValveStateFields* fields = nullptr);

}  // namespace softarm::daemon
