#include "command_publisher.hpp"

namespace softarm::daemon {

CommandPublisher::CommandPublisher(LcmBus& bus, std::string channel, int n, double p_bias)
    : bus_(bus), channel_(std::move(channel)), message_(n, p_bias) {}

bool CommandPublisher::send() {
  if (!message_.encode()) return false;
  if (link_ != nullptr && link_good_ &&
      !link_->send(channel_, message_.data(), static_cast<size_t>(message_.size()))) {
    link_good_ = false;
  }
  return bus_.publish(channel_, message_.data(), message_.size());
}

bool CommandPublisher::publish(const ValveCommand& command, int64_t seq, int64_t mocap_utime) {
  message_.set(command, seq, mocap_utime);
  return send();
}

bool CommandPublisher::republishLast() { return send(); }

bool CommandPublisher::publishSafe(int64_t utime, int64_t seq, SafeAction action) {
  message_.setSafe(utime, seq, action);
  return send();
}

}  // namespace softarm::daemon
