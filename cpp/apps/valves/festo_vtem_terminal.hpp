// festo_vtem: a VTEM motion terminal running the proportional-pressure motion
// app (docs/VALVES.md). Slots of two valves; per slot three output words
// [command word, setpoint 1, setpoint 2] and three input words [status word,
// actual 1, actual 2], all slots in one FC16 and one read.
//
// Start-up, every slot together: command word = acknowledge_mode (setpoints
// 0) until every status mode reads it (acknowledge_timeout); then command
// word = app_id | app_start_control << 6 with the vent setpoints until every
// slot runs the app (mode app_id, state running_state; start_timeout). Each
// step is one request. Shut-down: setpoints 0 with the app's command word for
// exhaust_time, then command word = end_mode.
#pragma once

#include "terminal.hpp"

namespace softarm::valves {

class FestoVtemTerminal final : public Terminal {
 public:
  FestoVtemTerminal(const FestoVtemConfig& config, int valves, ModbusLink& link);
  void beginStart(int64_t now_ns) override;
  Step stepStart(int64_t now_ns, const uint16_t* vent, LinkResult* result) override;
  LinkResult write(const uint16_t* words) override;
  LinkResult read(ReadBack& back) override;
  void beginStop(int64_t now_ns) override;
  Step stepStop(int64_t now_ns, const uint16_t* zero, LinkResult* result) override;

  int slots() const { return slots_; }
  uint16_t runCommand() const { return run_command_; }

 private:
  enum class Phase { kAcknowledge, kWaitAcknowledged, kStartApp, kWaitRunning, kRunning, kExhaust, kEnded };

  // Writes `command` in every slot's command word with `setpoints` (per valve).
  LinkResult writeSlots(uint16_t command, const uint16_t* setpoints);
  LinkResult readInputs();
  // The first slot whose status word does not have `mode` (and `state` if
  // >= 0), or -1 when all do.
  int firstSlotNot(int mode, int state) const;
  Step timedOut(int slot, const char* what, double timeout);

  FestoVtemConfig config_;
  int slots_;
  uint16_t run_command_;
  Phase phase_ = Phase::kAcknowledge;
  int64_t phase_start_ns_ = 0;
  std::array<uint16_t, kMaxWords> out_{};
  std::array<uint16_t, kMaxWords> in_{};
  std::array<uint16_t, kMaxValves> zero_{};
};

}  // namespace softarm::valves
