// The daemon's valve command as valve_command_t (<prefix>VALVE_CMD), encoded
// into a buffer sized at construction (2n chambers): the tick's command, the
// safe command of the shutdown (the configured safe action) and the last one
// again. The daemon's CommandPublisher sends it on LCM; the in-process closed
// loop hands the same message to the plant.
#pragma once

#include <cstdint>
#include <vector>

#include "softarm/controller.hpp"
#include "softarm/valve_command_t.hpp"

namespace softarm::daemon {

class CommandMessage {
 public:
  // The last command starts as p_bias on every chamber (what IDLE commands).
  CommandMessage(int n, double p_bias);

  // mocap_utime: utime of the newest mocap frame behind the estimate (0: none).
  void set(const ValveCommand& command, int64_t seq, int64_t mocap_utime);
  // HOLD: the last command's pressures held; VENT: p_bias on every chamber.
  void setSafe(int64_t utime, int64_t seq, SafeAction action);
  // Encodes the current message; false if it cannot.
  bool encode();

  const softarm::valve_command_t& message() const { return message_; }
  const uint8_t* data() const { return buffer_.data(); }
  int size() const { return size_; }

 private:
  double p_bias_;
  softarm::valve_command_t message_;
  std::vector<uint8_t> buffer_;
  int size_ = 0;
};

}  // namespace softarm::daemon
