#include "lcm_bus.hpp"

#include <poll.h>

#include <stdexcept>

namespace softarm::apps {

LcmBus::LcmBus(const std::string& url, bool receive) {
  lcm_ = lcm_create(url.c_str());
  if (lcm_ == nullptr) throw std::runtime_error("cannot open LCM at " + url);
  if (receive) fd_ = lcm_get_fileno(lcm_);
}

LcmBus::~LcmBus() {
  if (lcm_ != nullptr) lcm_destroy(lcm_);
}

int LcmBus::handleOne() {
  if (fd_ < 0) return 0;
  pollfd p{fd_, POLLIN, 0};
  const int ready = ::poll(&p, 1, 0);
  if (ready < 0) return 0;  // EINTR: nothing handled, the loop looks again
  if (ready == 0 || !(p.revents & POLLIN)) return 0;
  return lcm_handle(lcm_) == 0 ? 1 : -1;
}

int LcmBus::drain(int max, bool* hit_limit) {
  *hit_limit = false;
  for (int handled = 0; handled < max; ++handled) {
    const int r = handleOne();
    if (r < 0) return -1;
    if (r == 0) return handled;
  }
  *hit_limit = true;
  return max;
}

namespace {
void ignoreMessage(const lcm_recv_buf_t*, const char*, void* seen) { *static_cast<bool*>(seen) = true; }
}  // namespace

bool LcmBus::warmUp(const std::string& channel, const std::vector<uint8_t>& payload, int timeout_ms) {
  if (fd_ < 0) {
    return lcm_publish(lcm_, channel.c_str(), payload.data(), static_cast<unsigned int>(payload.size())) == 0;
  }
  bool seen = false;
  lcm_subscription_t* s = lcm_subscribe(lcm_, channel.c_str(), &ignoreMessage, &seen);
  if (s == nullptr) return false;
  if (lcm_publish(lcm_, channel.c_str(), payload.data(), static_cast<unsigned int>(payload.size())) == 0) {
    for (int waited = 0; !seen && waited < timeout_ms; waited += 10) {
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 10) > 0 && (p.revents & POLLIN)) lcm_handle(lcm_);
    }
  }
  lcm_unsubscribe(lcm_, s);
  return seen;
}

bool LcmBus::publish(const std::string& channel, const uint8_t* data, int size) {
  return lcm_publish(lcm_, channel.c_str(), data, static_cast<unsigned int>(size)) == 0;
}

}  // namespace softarm::apps
