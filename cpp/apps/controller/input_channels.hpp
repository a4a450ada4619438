// The daemon's input channels: <prefix>MOCAP, <prefix>CONTACT, <prefix>TASK
// and, in sim mode, <prefix>SIM_CLOCK. The LCM callbacks check each payload's
// layout (wire_format.hpp), decode it into preallocated messages and keep:
//   mocap, contact  the newest message (by utime) since the loop last took one;
//                   a message replaced before the tick counts as superseded, one
//                   older than the one waiting as time_backwards;
//   task            every message, in order, as raw bytes in a fixed queue (a task
//                   is a command: RESET_FAULT then CURVATURE in one period must
//                   both happen); decoded when the loop takes it;
//   sim clock       the newest clock and when it was received.
// Every rejection is counted by channel and reason in DaemonCounters. Nothing
// allocates after construction, whatever arrives: counts are bounded by the
// datagram before decode() sizes anything, and the buffers are reserved for
// the limits (kMaxMocapBodies bodies, kTaskBytes per task).
#pragma once

#include <lcm/lcm.h>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "daemon_counters.hpp"
#include "softarm/contact_sensor_t.hpp"
#include "softarm/controller.hpp"
#include "softarm/mocap_frame_t.hpp"
#include "softarm/sim_clock_t.hpp"
#include "softarm/task_command_t.hpp"

namespace softarm::daemon {

struct ChannelNames {
  explicit ChannelNames(const std::string& prefix)
      : mocap(prefix + "MOCAP"),
        contact(prefix + "CONTACT"),
        task(prefix + "TASK"),
        sim_clock(prefix + "SIM_CLOCK"),
        valve_cmd(prefix + "VALVE_CMD"),
        status(prefix + "STATUS") {}
  std::string mocap, contact, task, sim_clock, valve_cmd, status;
};

class InputChannels {
 public:
  static constexpr size_t kTaskQueue = 8;
  static constexpr size_t kTaskBytes = 256 * 1024;

  // Subscribes on `lcm` (the sim clock only with sim_clock); counts into `counters`.
  InputChannels(lcm_t* lcm, const ChannelNames& names, bool sim_clock, DaemonCounters& counters);
  ~InputChannels();
  InputChannels(const InputChannels&) = delete;
  InputChannels& operator=(const InputChannels&) = delete;

  // The newest mocap frame / contact reading since the last call, or nullptr.
  const MocapFrame* takeMocap();
  const ContactReading* takeContact();

  // The oldest queued task: true with `out` decoded; false when the queue is
  // empty. Tasks whose layout is bad are counted and skipped.
  bool takeTask(softarm::task_command_t& out);

  bool clockPending() const { return clock_pending_; }
  // The pending clock and the CLOCK_MONOTONIC time it was received [ns].
  const softarm::sim_clock_t& takeClock(int64_t* received_ns);

 private:
  static void onMocap(const lcm_recv_buf_t* rbuf, const char* channel, void* self);
  static void onContact(const lcm_recv_buf_t* rbuf, const char* channel, void* self);
  static void onTask(const lcm_recv_buf_t* rbuf, const char* channel, void* self);
  static void onSimClock(const lcm_recv_buf_t* rbuf, const char* channel, void* self);
  void mocap(const void* data, size_t size);
  void contact(const void* data, size_t size);
  void task(const void* data, size_t size);
  void simClock(const void* data, size_t size);
  void wireReject(InputChannel channel, WireError error);

  lcm_t* lcm_;
  DaemonCounters& counters_;
  std::vector<lcm_subscription_t*> subscriptions_;

  softarm::mocap_frame_t mocap_scratch_, mocap_pending_;
  bool mocap_waiting_ = false;
  MocapFrame frame_;

  softarm::contact_sensor_t contact_pending_{};
  bool contact_waiting_ = false;
  ContactReading reading_;

  struct RawTask {
    std::vector<uint8_t> bytes;
    size_t size = 0;
  };
  std::array<RawTask, kTaskQueue> tasks_;
  size_t task_head_ = 0, task_count_ = 0;

  softarm::sim_clock_t clock_{};
  bool clock_pending_ = false;
  int64_t clock_received_ns_ = 0;
};

}  // namespace softarm::daemon
