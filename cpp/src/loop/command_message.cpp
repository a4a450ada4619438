#include "command_message.hpp"

namespace softarm::daemon {

CommandMessage::CommandMessage(int n, double p_bias) : p_bias_(p_bias) {
  message_.utime = 0;
  message_.seq = -1;
  message_.mode = softarm::valve_command_t::MODE_IDLE;
  message_.num_chambers = 2 * n;
  message_.pressures.assign(static_cast<size_t>(2 * n), p_bias);
  message_.mocap_utime = 0;
  buffer_.resize(static_cast<size_t>(message_.getEncodedSize()));
}

bool CommandMessage::encode() {
  size_ = message_.getEncodedSize();  // fixed: 2n chambers
  return message_.encode(buffer_.data(), 0, size_) == size_;
}

void CommandMessage::set(const ValveCommand& command, int64_t seq, int64_t mocap_utime) {
  message_.utime = command.utime;
  message_.seq = seq;
  message_.mode = static_cast<int8_t>(command.mode);
  for (size_t j = 0; j < message_.pressures.size(); ++j) {
    message_.pressures[j] = command.pressures[static_cast<Eigen::Index>(j)];
  }
  message_.mocap_utime = mocap_utime;
}

void CommandMessage::setSafe(int64_t utime, int64_t seq, SafeAction action) {
  message_.utime = utime;
  message_.seq = seq;
  if (action == SafeAction::kHold) {
    // The Controller's "last safe pressures" are what it commanded last: its
    // command outside FAULT, or the held pressures inside it.
    message_.mode = softarm::valve_command_t::MODE_HOLD;
  } else {
    message_.mode = softarm::valve_command_t::MODE_VENT;
    for (double& p : message_.pressures) p = p_bias_;
  }
}

}  // namespace softarm::daemon
