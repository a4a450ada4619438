// softarm-recorder's core: every message on the bus into an LCM log (the
// format lcm-logger writes: lcm-logplayer, lcm-spy and the Python EventLog
// read it), and — in the sim lockstep — an acknowledgement of each
// SOFTARM_SIM_CLOCK once everything received up to it is in the log.
//
// Why a recorder of our own: lcm-logger sits outside the lockstep. A sim run
// publishes ~17 000 messages per wall second while the plant and the daemon
// keep both cores busy, and a logger that falls behind loses what overflows
// its socket (measured: up to 250 of 12 000 plant states per run). With the
// plant waiting for this recorder's ack of clock k before it sends clock k+1,
// no more than one tick of messages (≈ 10) is ever in flight to the recorder,
// whatever the load: the log is complete by construction, and the harness
// checks it against the plant's own record.
#pragma once

#include <lcm/lcm.h>
#include <lcm/eventlog.h>

#include <cstdint>
#include <string>

#include "softarm/sim_clock_t.hpp"

namespace softarm::recorder {

class Recorder {
 public:
  // Opens `path` for writing (throws std::runtime_error). ack: publish
  // <prefix>RECORDER_ACK for every <prefix>SIM_CLOCK recorded.
  Recorder(lcm_t* lcm, const std::string& path, const std::string& prefix, bool ack);
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  int64_t events() const { return events_; }
  int64_t acks() const { return acks_; }
  bool failed() const { return failed_; }  // a write or an ack failed
  // Flushes the log writer to the file (the loop does so on quiet, every 1000 events and at exit).
  void flush();

 private:
  static void onMessage(const lcm_recv_buf_t* rbuf, const char* channel, void* self);
  void record(const lcm_recv_buf_t* rbuf, const char* channel);
  void acknowledge(const lcm_recv_buf_t* rbuf);

  lcm_t* lcm_;
  lcm_eventlog_t* log_ = nullptr;
  lcm_subscription_t* subscription_ = nullptr;
  softarm::sim_clock_t clock_;  // the clock being acknowledged, decoded
  std::string clock_channel_, ack_channel_;
  bool ack_;
  int64_t events_ = 0, acks_ = 0;
  bool failed_ = false;
};

}  // namespace softarm::recorder
