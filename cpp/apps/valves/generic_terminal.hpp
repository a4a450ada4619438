// generic: explicit registers (docs/VALVES.md). Setpoints from
// setpoint_address, setpoint_stride apart (one FC16 of contiguous words, or
// one FC6 per valve); actuals from actual_address, actual_stride apart, with
// an optional diagnostic word diagnostic_offset after each, in one read.
#pragma once

#include "terminal.hpp"

namespace softarm::valves {

class GenericTerminal final : public Terminal {
 public:
  GenericTerminal(const GenericConfig& config, int valves, ModbusLink& link);
  LinkResult write(const uint16_t* words) override;
  LinkResult read(ReadBack& back) override;

 private:
  GenericConfig config_;
  int read_words_;
  std::array<uint16_t, kMaxWords> buffer_{};
};

}  // namespace softarm::valves
