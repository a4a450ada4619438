#include "command_gate.hpp"

#include <cmath>
#include <cstring>

#include "softarm/estop_t.hpp"
#include "softarm/valve_command_t.hpp"

namespace softarm::valves {
namespace {

// LCM's wire format is big-endian.
uint64_t be64(const uint8_t* p) {
  uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v = (v << 8) | p[i];
  return v;
}
int32_t be32(const uint8_t* p) {
  return static_cast<int32_t>((uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | p[3]);
}
double beDouble(const uint8_t* p) {
  const uint64_t bits = be64(p);
  double d;
  std::memcpy(&d, &bits, sizeof d);
  return d;
}

// valve_command_t: hash, utime, seq, mode (1), num_chambers (4), pressures, mocap_utime.
constexpr size_t kCommandFixed = 8 + 8 + 8 + 1 + 4 + 8;
// estop_t: hash, utime, action (1), source (4-byte length incl. NUL, bytes).
constexpr size_t kEstopFixed = 8 + 8 + 1 + 4;

}  // namespace

CommandGate::CommandGate(const ValvesConfig& config, BridgeCounters& counters)
    : counters_(counters),
      max_pressure_(config.limits.max_pressure),
      pressures_(static_cast<size_t>(config.chambers()), config.limits.vent_pressure),
      incoming_(static_cast<size_t>(config.chambers()), 0.0),
      timeout_ns_(std::llround(config.safety.command_timeout * 1e9)) {}

void CommandGate::onCommand(const void* data, size_t size, int64_t received_ns) {
  counters_.add(Counter::kCommandsReceived);
  if (estop_) return counters_.add(Counter::kIgnoredEstop);
  const auto* p = static_cast<const uint8_t*>(data);
  if (size < kCommandFixed ||
      be64(p) != static_cast<uint64_t>(softarm::valve_command_t::getHash())) {
    return counters_.add(Counter::kRejectedMalformed);
  }
  const int32_t n = be32(p + 25);
  if (n < 0 || size != kCommandFixed + 8 * static_cast<size_t>(n)) return counters_.add(Counter::kRejectedMalformed);
  if (static_cast<size_t>(n) != pressures_.size()) return counters_.add(Counter::kRejectedSize);
  for (size_t j = 0; j < incoming_.size(); ++j) {
    const double x = beDouble(p + 29 + 8 * j);
    if (!std::isfinite(x)) return counters_.add(Counter::kRejectedNonfinite);
    if (x < 0.0 || x > max_pressure_[j]) return counters_.add(Counter::kRejectedRange);
    incoming_[j] = x;
  }
  pressures_.swap(incoming_);
  utime_ = static_cast<int64_t>(be64(p + 8));
  seq_ = static_cast<int64_t>(be64(p + 16));
  received_ns_ = received_ns;
  has_command_ = ever_ = true;
  timed_out_ = false;
  counters_.add(Counter::kCommandsApplied);
}

void CommandGate::onEstop(const void* data, size_t size) {
  const auto* p = static_cast<const uint8_t*>(data);
  if (size < kEstopFixed || be64(p) != static_cast<uint64_t>(softarm::estop_t::getHash())) {
    return counters_.add(Counter::kRejectedMalformed);
  }
  const int32_t length = be32(p + 17);
  if (length < 1 || size != kEstopFixed + static_cast<size_t>(length)) return counters_.add(Counter::kRejectedMalformed);
  const int8_t action = static_cast<int8_t>(p[16]);
  if (action == softarm::estop_t::ACTION_STOP) {
    counters_.add(Counter::kEstops);
    estop_ = true;
  } else if (action == softarm::estop_t::ACTION_RESET) {
    counters_.add(Counter::kEstopResets);
    if (estop_) {
      estop_ = false;
      has_command_ = false;  // vent until a fresh command
    }
  } else {
    counters_.add(Counter::kRejectedMalformed);
  }
}

Source CommandGate::decide(int64_t now_ns) {
  if (estop_) return Source::kVentEstop;
  if (!has_command_) return ever_ ? Source::kVentTimeout : Source::kVentStartup;
  if (now_ns - received_ns_ >= timeout_ns_) {
    if (!timed_out_) counters_.add(Counter::kCommandTimeouts);
    timed_out_ = true;
    return Source::kVentTimeout;
  }
  return Source::kCommand;
}

}  // namespace softarm::valves
