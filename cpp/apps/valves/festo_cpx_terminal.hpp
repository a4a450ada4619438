// festo_cpx: a CPX terminal with VPPM proportional pressure regulators
// (docs/VALVES.md). Setpoints: one word per valve from output_address +
// output_offset, one FC16 (or one FC6 per valve); read-back: per valve
// [actual, setpoint, diagnostic] from input_address + input_offset, one
// request. No start-up sequence; shut-down writes the exhaust setpoints once.
#pragma once

#include "terminal.hpp"

namespace softarm::valves {

class FestoCpxTerminal final : public Terminal {
 public:
  FestoCpxTerminal(const FestoCpxConfig& config, int valves, ModbusLink& link);
  LinkResult write(const uint16_t* words) override;
  LinkResult read(ReadBack& back) override;

 private:
  FestoCpxConfig config_;
  std::array<uint16_t, kMaxWords> buffer_{};
};

}  // namespace softarm::valves
