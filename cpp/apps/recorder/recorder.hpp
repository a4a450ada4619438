// softarm-recorder's core: every message on the bus into an LCM log (the
// format lcm-logger writes: lcm-logplayer, lcm-spy and the Python EventLog
// read it), and — in the sim lockstep — an acknowledgement of each
// SOFTARM_SIM_CLOCK once everything received up to it is in the log.
//
// Why a recorder of our own: lcm-logger sits outside the lockstep. A sim run
// publishes ~17 000 messages per wall second while the plant and the daemon
// keep both cores busy, and a logger that falls behind loses what overflows
// its socket (measured: up to 250 of 12 000 plant states per run). With the
// plant sending clock k only once this recorder has acknowledged clock
// k - W (softarm-plant --recorder-window W; W = 0: every clock before the
// next), no more than W + 1 ticks of messages (≈ 5 datagrams each) are ever
// in flight to the recorder, whatever the load: the log is complete by
// construction, and the harness checks it against the plant's own record.
//
// Acknowledging a window instead of every clock takes the recorder off the
// lockstep's critical path (the plant no longer waits for its round trip each
// tick) and its acks off the bus (every process on the group receives every
// datagram). It acknowledges a clock when its seq is a multiple of `every`,
// when it is a re-sent clock (at once: the plant is waiting), and when the bus
// has been quiet since an unacknowledged clock (the run's last clocks: the
// plant waits for them before it ends).
#pragma once

#include <lcm/lcm.h>
#include <lcm/eventlog.h>

#include <cstdint>
#include <string>

#include "common/sim_link.hpp"
#include "softarm/sim_clock_t.hpp"

namespace softarm::recorder {

class Recorder {
 public:
  // Opens `path` for writing (throws std::runtime_error). ack: publish
  // <prefix>RECORDER_ACK for the <prefix>SIM_CLOCKs recorded, each whose seq
  // is a multiple of ack_every (>= 1) and each re-sent one.
  // ack_link: each ack also goes over this link to the plant (--ack-link-fd;
  // common/sim_link.hpp), before the bus; not owned, may be null.
  Recorder(lcm_t* lcm, const std::string& path, const std::string& prefix, bool ack, int64_t ack_every = 1,
           apps::SimLink* ack_link = nullptr);
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  int64_t events() const { return events_; }
  int64_t acks() const { return acks_; }
  bool failed() const { return failed_; }  // a write or an ack failed
  // Flushes the log writer to the file (the loop does so on quiet, every 1000 events and at exit).
  void flush();
  // A clock is recorded but not acknowledged yet (its seq was not a multiple of ack_every).
  bool ackPending() const { return pending_seq_ > acked_seq_; }
  // The bus is quiet: acknowledges the newest clock recorded, if it is not yet.
  void acknowledgePending();

 private:
  static void onMessage(const lcm_recv_buf_t* rbuf, const char* channel, void* self);
  void record(const lcm_recv_buf_t* rbuf, const char* channel);
  void onClock(const lcm_recv_buf_t* rbuf);
  void acknowledge(int64_t seq, int64_t utime);

  lcm_t* lcm_;
  lcm_eventlog_t* log_ = nullptr;
  lcm_subscription_t* subscription_ = nullptr;
  softarm::sim_clock_t clock_;  // the clock being acknowledged, decoded
  std::string clock_channel_, ack_channel_;
  bool ack_;
  apps::SimLink* ack_link_;
  int64_t ack_every_;
  int64_t pending_seq_ = -1, pending_utime_ = 0;  // the newest clock recorded
  int64_t acked_seq_ = -1;                        // the newest clock acknowledged
  int64_t events_ = 0, acks_ = 0;
  bool failed_ = false;
};

}  // namespace softarm::recorder
