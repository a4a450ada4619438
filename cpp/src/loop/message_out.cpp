#include "message_out.hpp"

namespace softarm::plant_app {

MessageOut::MessageOut(const std::string& prefix) : buffer_(4096) {
  const char* names[] = {"MOCAP", "CONTACT", "VALVE_CMD", "PLANT_STATE", "SIM_CLOCK", "RECORDER_ACK"};
  for (int c = 0; c < static_cast<int>(Channel::kCount); ++c) channels_[c] = prefix + names[c];
}

}  // namespace softarm::plant_app
