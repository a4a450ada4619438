#include "generic_terminal.hpp"

#include <algorithm>

namespace softarm::valves {

GenericTerminal::GenericTerminal(const GenericConfig& config, int valves, ModbusLink& link)
    : Terminal(link, valves),
      config_(config),
      read_words_((valves - 1) * config.actual_stride + 1 + std::max(0, config.diagnostic_offset)) {}

LinkResult GenericTerminal::write(const uint16_t* words) {
  return link_.write(config_.write_function, config_.setpoint_address, valves_, words, config_.setpoint_stride);
}

LinkResult GenericTerminal::read(ReadBack& back) {
  const LinkResult r = link_.read(config_.read_function, config_.actual_address, read_words_, buffer_.data());
  if (r != LinkResult::kOk) return r;
  for (int k = 0; k < valves_; ++k) {
    const size_t at = static_cast<size_t>(k * config_.actual_stride);
    back.actual[static_cast<size_t>(k)] = buffer_[at];
    back.diagnostics[static_cast<size_t>(k)] =
        config_.diagnostic_offset >= 0 ? buffer_[at + static_cast<size_t>(config_.diagnostic_offset)] : -1;
  }
  back.status_word = 0;
  return r;
}

}  // namespace softarm::valves
