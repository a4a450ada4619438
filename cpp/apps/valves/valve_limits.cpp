#include "valve_limits.hpp"

#include <algorithm>
#include <cmath>

namespace softarm::valves {

ValveLimits::ValveLimits(const ValvesConfig& config)
    : max_pressure_(config.limits.max_pressure),
      max_step_(config.limits.slew_rate),
      last_(static_cast<size_t>(config.chambers()), config.limits.vent_pressure),
      vent_(config.limits.vent_pressure),
      range_min_(config.terminal.range[0]),
      range_max_(config.terminal.range[1]),
      scale_(config.terminal.scale),
      offset_(config.terminal.offset) {
  for (double& step : max_step_) step /= config.terminal.rate;  // kPa/s -> kPa per cycle
}

void ValveLimits::applyCommand(const double* requested, double* setpoints, uint8_t* limited) {
  for (size_t j = 0; j < last_.size(); ++j) {
    const double want = requested[j];
    double p = std::clamp(want, 0.0, max_pressure_[j]);
    p = std::clamp(p, last_[j] - max_step_[j], last_[j] + max_step_[j]);
    p = std::clamp(p, range_min_, range_max_);
    limited[j] = p != want;
    setpoints[j] = last_[j] = p;
  }
}

void ValveLimits::applySafe(double pressure, double* setpoints, uint8_t* limited) {
  const double p = std::clamp(pressure, range_min_, range_max_);
  for (size_t j = 0; j < last_.size(); ++j) {
    limited[j] = p != pressure;
    setpoints[j] = last_[j] = p;
  }
}

uint16_t ValveLimits::toWord(double kpa) const {
  return static_cast<uint16_t>(std::clamp(std::round(kpa * scale_ + offset_), 0.0, 65535.0));
}

double ValveLimits::fromWord(uint16_t word) const { return (static_cast<double>(word) - offset_) / scale_; }

}  // namespace softarm::valves
