#include "festo_vtem_terminal.hpp"

#include <cstdio>

namespace softarm::valves {
namespace {

int modeOf(uint16_t status) { return status & 0x3f; }
int stateOf(uint16_t status) { return (status >> 6) & 0x3; }

}  // namespace

FestoVtemTerminal::FestoVtemTerminal(const FestoVtemConfig& config, int valves, ModbusLink& link)
    : Terminal(link, valves),
      config_(config),
      slots_((valves + 1) / 2),
      run_command_(static_cast<uint16_t>(config.app_id | (config.app_start_control << 6))) {}

LinkResult FestoVtemTerminal::writeSlots(uint16_t command, const uint16_t* setpoints) {
  for (int s = 0; s < slots_; ++s) {
    const size_t at = static_cast<size_t>(3 * s);
    out_[at] = command;
    out_[at + 1] = setpoints[2 * s];
    out_[at + 2] = 2 * s + 1 < valves_ ? setpoints[2 * s + 1] : 0;  // an odd count leaves one unused
  }
  return link_.write(16, config_.output_address + config_.output_offset, 3 * slots_, out_.data());
}

LinkResult FestoVtemTerminal::readInputs() {
  return link_.read(config_.read_function, config_.input_address + config_.input_offset, 3 * slots_, in_.data());
}

int FestoVtemTerminal::firstSlotNot(int mode, int state) const {
  for (int s = 0; s < slots_; ++s) {
    const uint16_t status = in_[static_cast<size_t>(3 * s)];
    if (modeOf(status) != mode || (state >= 0 && stateOf(status) != state)) return s;
  }
  return -1;
}

Step FestoVtemTerminal::timedOut(int slot, const char* what, double timeout) {
  const uint16_t status = in_[static_cast<size_t>(3 * slot)];
  std::snprintf(error_, sizeof error_,
                "festo_vtem start-up: slot %d (valves %d, %d) %s within %g s: last status word %u "
                "(0x%04x: mode %d, state %d)",
                slot, 2 * slot, 2 * slot + 1, what, timeout, status, status, modeOf(status), stateOf(status));
  return Step::kFailed;
}

void FestoVtemTerminal::beginStart(int64_t now_ns) {
  phase_ = Phase::kAcknowledge;
  phase_start_ns_ = now_ns;
  error_[0] = '\0';
}

Step FestoVtemTerminal::stepStart(int64_t now_ns, const uint16_t* vent, LinkResult* result) {
  *result = LinkResult::kOk;
  const auto elapsed = [&] { return static_cast<double>(now_ns - phase_start_ns_) * 1e-9; };
  switch (phase_) {
    case Phase::kAcknowledge:
      *result = writeSlots(static_cast<uint16_t>(config_.acknowledge_mode), zero_.data());
      if (*result != LinkResult::kOk) return Step::kFailed;
      phase_ = Phase::kWaitAcknowledged;
      phase_start_ns_ = now_ns;
      return Step::kPending;
    case Phase::kWaitAcknowledged: {
      *result = readInputs();
      if (*result != LinkResult::kOk) return Step::kFailed;
      const int slot = firstSlotNot(config_.acknowledge_mode, -1);
      if (slot >= 0) {
        if (elapsed() >= config_.acknowledge_timeout) {
          return timedOut(slot, "did not acknowledge its errors (mode acknowledge_mode)",
                          config_.acknowledge_timeout);
        }
        return Step::kPending;
      }
      phase_ = Phase::kStartApp;
      phase_start_ns_ = now_ns;
      [[fallthrough]];
    }
    case Phase::kStartApp:
      *result = writeSlots(run_command_, vent);
      if (*result != LinkResult::kOk) return Step::kFailed;
      phase_ = Phase::kWaitRunning;
      return Step::kPending;
    case Phase::kWaitRunning: {
      *result = readInputs();
      if (*result != LinkResult::kOk) return Step::kFailed;
      const int slot = firstSlotNot(config_.app_id, config_.running_state);
      if (slot >= 0) {
        if (elapsed() >= config_.start_timeout) {
          return timedOut(slot, "did not run the proportional-pressure app (app_id, running_state)",
                          config_.start_timeout);
        }
        return Step::kPending;
      }
      phase_ = Phase::kRunning;
      return Step::kDone;
    }
    default:
      return Step::kDone;
  }
}

LinkResult FestoVtemTerminal::write(const uint16_t* words) { return writeSlots(run_command_, words); }

LinkResult FestoVtemTerminal::read(ReadBack& back) {
  const LinkResult r = readInputs();
  if (r != LinkResult::kOk) return r;
  for (int k = 0; k < valves_; ++k) {
    const size_t slot = static_cast<size_t>(3 * (k / 2));
    back.actual[static_cast<size_t>(k)] = in_[slot + 1 + static_cast<size_t>(k % 2)];
    back.diagnostics[static_cast<size_t>(k)] = in_[slot];  // the slot's status word
  }
  back.status_word = in_[0];
  return r;
}

void FestoVtemTerminal::beginStop(int64_t now_ns) {
  phase_ = Phase::kExhaust;
  phase_start_ns_ = now_ns;
}

Step FestoVtemTerminal::stepStop(int64_t now_ns, const uint16_t* zero, LinkResult* result) {
  if (phase_ == Phase::kExhaust &&
      static_cast<double>(now_ns - phase_start_ns_) * 1e-9 < config_.exhaust_time) {
    *result = writeSlots(run_command_, zero);
    return *result == LinkResult::kOk ? Step::kPending : Step::kFailed;
  }
  *result = writeSlots(static_cast<uint16_t>(config_.end_mode), zero);
  phase_ = Phase::kEnded;
  return *result == LinkResult::kOk ? Step::kDone : Step::kFailed;
}

}  // namespace softarm::valves
