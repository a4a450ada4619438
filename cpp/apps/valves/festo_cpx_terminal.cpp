#include "festo_cpx_terminal.hpp"

namespace softarm::valves {

FestoCpxTerminal::FestoCpxTerminal(const FestoCpxConfig& config, int valves, ModbusLink& link)
    : Terminal(link, valves), config_(config) {}

LinkResult FestoCpxTerminal::write(const uint16_t* words) {
  return link_.write(config_.write_function, config_.output_address + config_.output_offset, valves_, words);
}

LinkResult FestoCpxTerminal::read(ReadBack& back) {
  const LinkResult r = link_.read(config_.read_function, config_.input_address + config_.input_offset,
                                  3 * valves_, buffer_.data());
  if (r != LinkResult::kOk) return r;
  for (int k = 0; k < valves_; ++k) {
    back.actual[static_cast<size_t>(k)] = buffer_[static_cast<size_t>(3 * k)];
    back.diagnostics[static_cast<size_t>(k)] = buffer_[static_cast<size_t>(3 * k + 2)];
  }
  back.status_word = 0;
  return r;
}

}  // namespace softarm::valves
