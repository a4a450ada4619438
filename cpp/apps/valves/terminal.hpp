// The one small interface between the bridge's loop and a terminal's protocol
// (SPEC 11, the way ros2_control's hardware interfaces separate a device from
// the loop driving it): start-up, write setpoints, read back, shut-down, in
// terminal words, one word per valve. Adding a terminal type is adding one
// implementation (festo_cpx_terminal, festo_vtem_terminal, generic_terminal).
//
// Start-up and shut-down are stepped: the loop calls them once per cycle, each
// step is at most one request, so LCM keeps being served while a terminal
// takes its time (the VTEM app start). Nothing here allocates after
// construction.
#pragma once

#include <array>
#include <cstdint>
#include <memory>

#include "modbus_link.hpp"
#include "valves_config.hpp"

namespace softarm::valves {

inline constexpr int kMaxValves = 125;  // a read of one word per valve fits one request
inline constexpr int kMaxWords = 125;   // Modbus' largest read (FC16 writes: 123)

struct ReadBack {
  std::array<uint16_t, kMaxValves> actual{};      // per valve, terminal words
  std::array<int32_t, kMaxValves> diagnostics{};  // per valve diagnostic / status word, -1: none
  int32_t status_word = -1;                       // VTEM: slot 0's; others 0
};

enum class Step { kDone, kPending, kFailed };

class Terminal {
 public:
  Terminal(ModbusLink& link, int valves) : link_(link), valves_(valves) {}
  virtual ~Terminal() = default;
  Terminal(const Terminal&) = delete;
  Terminal& operator=(const Terminal&) = delete;

  int valves() const { return valves_; }

  // After every (re)connect, before the first stepStart().
  virtual void beginStart(int64_t /*now_ns*/) {}
  // One step of the profile's start-up; kDone: cyclic exchange may begin.
  // `vent` holds the words the start-up writes as setpoints where it writes
  // any. kFailed: error() says why (and *result what the link said).
  // Default: none (the terminal takes setpoints once connected).
  virtual Step stepStart(int64_t /*now_ns*/, const uint16_t* /*vent*/, LinkResult* result) {
    *result = LinkResult::kOk;
    return Step::kDone;
  }

  // The cycle: one request each where the profile allows.
  virtual LinkResult write(const uint16_t* words) = 0;
  virtual LinkResult read(ReadBack& back) = 0;

  // One step of the shut-down sequence (setpoints `zero` = exhaust). kDone:
  // the terminal may be left.
  virtual void beginStop(int64_t /*now_ns*/) {}
  // Default: the exhaust setpoints written once.
  virtual Step stepStop(int64_t /*now_ns*/, const uint16_t* zero, LinkResult* result) {
    *result = write(zero);
    return *result == LinkResult::kOk ? Step::kDone : Step::kFailed;
  }

  const char* error() const { return error_; }

 protected:
  ModbusLink& link_;
  const int valves_;
  char error_[256] = "";
};

std::unique_ptr<Terminal> makeTerminal(const TerminalConfig& config, int valves, ModbusLink& link);

}  // namespace softarm::valves
