// The bridge's own limits on what reaches the valves (SPEC 11), whatever the
// daemon sends: per chamber a maximum pressure (below the arm's burst
// pressure) and a slew rate per cycle, then the terminal's range. Vent and
// exhaust are the bridge's own safe pressures: written at once, no slew.
// Then kPa <-> terminal words (round(p * scale + offset), 16-bit).
#pragma once

#include <cstdint>
#include <vector>

#include "valves_config.hpp"

namespace softarm::valves {

class ValveLimits {
 public:
  explicit ValveLimits(const ValvesConfig& config);

  int chambers() const { return static_cast<int>(max_pressure_.size()); }
  double vent() const { return vent_; }

  // A commanded pressure per chamber -> the setpoint to write: clamped to
  // [0, max_pressure], slew-limited from the last setpoint, clamped to the
  // range. limited[j] = 1 where that changed it.
  void applyCommand(const double* requested, double* setpoints, uint8_t* limited);
  // Every chamber at `pressure` (vent or exhaust), at once; the slew limit
  // restarts from there.
  void applySafe(double pressure, double* setpoints, uint8_t* limited);

  uint16_t toWord(double kpa) const;
  double fromWord(uint16_t word) const;

 private:
  std::vector<double> max_pressure_, max_step_, last_;
  double vent_, range_min_, range_max_, scale_, offset_;
};

}  // namespace softarm::valves
