// The daemons' LCM connection through the C API: lcm_handle() dispatches to C
// callbacks with the channel as a char* (the C++ wrapper builds a std::string
// per message), and lcm_publish() sends a buffer the caller encoded into.
// Receiving never blocks: the loop polls the file descriptor first.
#pragma once

#include <lcm/lcm.h>

#include <cstdint>
#include <string>
#include <vector>

namespace softarm::apps {

class LcmBus {
 public:
  // throws std::runtime_error if LCM cannot start. receive = false: publish
  // only — LCM's receive thread never starts (asking for the descriptor or
  // subscribing would start it), fileno() is -1 and nothing is ever handled.
  explicit LcmBus(const std::string& url, bool receive = true);
  ~LcmBus();
  LcmBus(const LcmBus&) = delete;
  LcmBus& operator=(const LcmBus&) = delete;

  lcm_t* get() { return lcm_; }
  int fileno() const { return fd_; }

  // Handles one message if one is queued: 1 handled, 0 nothing queued, -1 LCM error.
  int handleOne();
  // Handles queued messages, at most `max`; returns how many, -1 on an LCM error.
  // *hit_limit is set when messages may remain.
  int drain(int max, bool* hit_limit);

  bool publish(const std::string& channel, const uint8_t* data, int size);

  // Start-up: publishes one message on `channel`, subscribed for the purpose,
  // and handles it when it loops back (waiting up to timeout_ms). The first
  // lcm_handle() of a process makes glib allocate LCM's handle mutex; doing it
  // here keeps that out of the loop. True if the message came back (publish
  // only: true if it was published).
  bool warmUp(const std::string& channel, const std::vector<uint8_t>& payload, int timeout_ms);

 private:
  lcm_t* lcm_ = nullptr;
  int fd_ = -1;
};

}  // namespace softarm::apps
