// The daemon's input channels: <prefix>MOCAP, <prefix>CONTACT, <prefix>TASK
// and, in sim mode, <prefix>SIM_CLOCK. The LCM callbacks check each payload's
// layout (wire_format.hpp) and keep every well-formed message, in order of
// receipt, in a fixed queue per channel (raw bytes, or the decoded reading);
// the loop takes them all at the next tick and hands each to the Controller,
// which judges its stamp against the tick's time. Nothing is judged by time
// here: a message stamped in the future must not make the good ones after it
// look old (no watermark moves before the Controller accepts a message).
//   mocap, contact  up to kQueue messages per period; beyond that the oldest
//                   is dropped unjudged (counted as superseded;
//                   loop/drop_oldest_queue.hpp, shared with the in-process loop);
//   task            every message (a task is a command: RESET_FAULT then
//                   CURVATURE in one period must both happen); a full queue
//                   rejects the newcomer;
//   valves          (controller.valves.monitor) up to kQueue valve states per
//                   period, as the fields the Controller judges (setpoints,
//                   actual, utime), like mocap;
//   sim clock       the newest clock (the sim loop ticks on each before it
//                   handles the next message), as raw bytes: the tasks it
//                   carries are decoded when the loop takes it.
// Wire rejections are counted by channel and reason in DaemonCounters, at the
// time of the last tick (`now_utime` given at construction). Nothing allocates
// after construction, whatever arrives: counts are bounded by the datagram
// before decode() sizes anything, and the buffers are reserved for the limits
// (kMaxMocapBodies bodies, kTaskBytes per task, kMaxClockTasks per clock).
#pragma once

#include <lcm/lcm.h>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "daemon_counters.hpp"
#include "drop_oldest_queue.hpp"
#include "wire_format.hpp"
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
        valve_state(prefix + "VALVE_STATE"),
        status(prefix + "STATUS") {}
  std::string mocap, contact, task, sim_clock, valve_cmd, valve_state, status;
};

class InputChannels {
 public:
  static constexpr size_t kQueue = loop::kSensorQueue;
  static constexpr size_t kTaskQueue = 8;
  static constexpr size_t kTaskBytes = 256 * 1024;
  static constexpr size_t kClockBytes = 256 * 1024;

  // Subscribes on `lcm` (the sim clock only with sim_clock, the valve states
  // only with valves; nothing at all with sim_link: mocap, contact and the
  // clock come over the link, fromLink(), and tasks only in clocks); counts into `counters`
  // with the time *now_utime (the loop's last tick). `names` must outlive it.
  InputChannels(lcm_t* lcm, const ChannelNames& names, bool sim_clock, bool valves, bool sim_link,
                DaemonCounters& counters, const int64_t* now_utime);
  ~InputChannels();
  InputChannels(const InputChannels&) = delete;
  InputChannels& operator=(const InputChannels&) = delete;

  // The oldest queued mocap frame / contact reading, or nullptr when none is
  // left. The pointer is valid until the next call.
  const MocapFrame* takeMocap();
  const ContactReading* takeContact();
  // The oldest queued valve state, or nullptr (valid until the next call).
  const ValveStateFields* takeValveState();

  // The oldest queued task: true with `out` decoded; false when the queue is
  // empty. Tasks whose layout is bad are counted and skipped.
  bool takeTask(softarm::task_command_t& out);

  // A message that came over the sim link, as if LCM had delivered it on
  // `channel`: false (nothing kept) for a channel the link does not carry.
  bool fromLink(const char* channel, const void* data, size_t size);

  bool clockPending() const { return clock_pending_; }
  struct ClockHeader {
    int64_t utime = 0, seq = 0;
    int32_t num_tasks = 0;
    int64_t received_ns = 0;  // CLOCK_MONOTONIC at receipt [ns]
  };
  // Takes the pending clock: its fixed fields (decoded without allocating).
  const ClockHeader& takeClock();
  // The whole last taken clock, tasks included (decoding allocates for the
  // tasks: call it only when header.num_tasks > 0, inside task handling).
  bool decodeClock(softarm::sim_clock_t& out) const;

 private:
  static void onMocap(const lcm_recv_buf_t* rbuf, const char* channel, void* self);
  static void onContact(const lcm_recv_buf_t* rbuf, const char* channel, void* self);
  static void onTask(const lcm_recv_buf_t* rbuf, const char* channel, void* self);
  static void onSimClock(const lcm_recv_buf_t* rbuf, const char* channel, void* self);
  static void onValveState(const lcm_recv_buf_t* rbuf, const char* channel, void* self);
  void valveState(const void* data, size_t size);
  void mocap(const void* data, size_t size);
  void contact(const void* data, size_t size);
  void task(const void* data, size_t size);
  void simClock(const void* data, size_t size);
  void wireReject(InputChannel channel, WireError error);

  lcm_t* lcm_;
  const ChannelNames& names_;
  DaemonCounters& counters_;
  std::vector<lcm_subscription_t*> subscriptions_;

  const int64_t* now_utime_;

  struct RawMessage {
    std::vector<uint8_t> bytes;
    size_t size = 0;
  };
  loop::DropOldestQueue<RawMessage, kQueue> mocap_;
  softarm::mocap_frame_t mocap_message_;
  MocapFrame frame_;

  loop::DropOldestQueue<softarm::contact_sensor_t, kQueue> contact_;
  ContactReading reading_;

  loop::DropOldestQueue<ValveStateFields, kQueue> valves_;
  ValveStateFields valve_incoming_;

  std::array<RawMessage, kTaskQueue> tasks_;
  size_t task_head_ = 0, task_count_ = 0;

  RawMessage clock_;
  ClockHeader clock_header_;
  bool clock_pending_ = false;
};

}  // namespace softarm::daemon
