#include "input_channels.hpp"

#include <time.h>

#include <cstring>

#include "sensor_conversion.hpp"
#include "wire_format.hpp"

namespace softarm::daemon {
namespace {

constexpr int kQueueCapacity = 256;  // LCM's per-subscription queue between drains

int64_t monotonicNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

const char* channelWhat(InputChannel c) {
  switch (c) {
    case InputChannel::kMocap: return "mocap: message rejected";
    case InputChannel::kContact: return "contact: message rejected";
    case InputChannel::kTask: return "task: message rejected";
    case InputChannel::kSimClock: return "sim_clock: message rejected";
    case InputChannel::kValves: return "valves: message rejected";
    case InputChannel::kCount: break;
  }
  return "input rejected";
}

}  // namespace

InputChannels::InputChannels(lcm_t* lcm, const ChannelNames& names, bool sim_clock, bool valves,
                             bool sim_link, DaemonCounters& counters, const int64_t* now_utime)
    : lcm_(lcm), names_(names), counters_(counters), now_utime_(now_utime) {
  for (RawMessage& m : mocap_.slots()) m.bytes.resize(kMaxMocapFrameBytes);
  mocap_message_.bodies.reserve(kMaxMocapBodies);
  frame_.bodies.reserve(kMaxMocapBodies);
  for (RawMessage& t : tasks_) t.bytes.resize(kTaskBytes);
  clock_.bytes.resize(kClockBytes);
  const auto add = [&](const std::string& channel, lcm_msg_handler_t handler) {
    lcm_subscription_t* s = lcm_subscribe(lcm_, channel.c_str(), handler, this);
    if (s != nullptr) {
      lcm_subscription_set_queue_capacity(s, kQueueCapacity);
      subscriptions_.push_back(s);
    }
  };
  // With the sim link nothing is subscribed: a subscription starts LCM's
  // receive thread, which then wakes for every datagram of the group — the
  // lockstep's own, several a tick. The scenario's tasks ride in the clocks.
  if (sim_link) return;
  add(names.mocap, &InputChannels::onMocap);
  add(names.contact, &InputChannels::onContact);
  add(names.task, &InputChannels::onTask);
  if (sim_clock) add(names.sim_clock, &InputChannels::onSimClock);
  if (valves) add(names.valve_state, &InputChannels::onValveState);
}

InputChannels::~InputChannels() {
  for (lcm_subscription_t* s : subscriptions_) lcm_unsubscribe(lcm_, s);
}

void InputChannels::onMocap(const lcm_recv_buf_t* rbuf, const char*, void* self) {
  static_cast<InputChannels*>(self)->mocap(rbuf->data, rbuf->data_size);
}
void InputChannels::onContact(const lcm_recv_buf_t* rbuf, const char*, void* self) {
  static_cast<InputChannels*>(self)->contact(rbuf->data, rbuf->data_size);
}
void InputChannels::onTask(const lcm_recv_buf_t* rbuf, const char*, void* self) {
  static_cast<InputChannels*>(self)->task(rbuf->data, rbuf->data_size);
}
void InputChannels::onSimClock(const lcm_recv_buf_t* rbuf, const char*, void* self) {
  static_cast<InputChannels*>(self)->simClock(rbuf->data, rbuf->data_size);
}

bool InputChannels::fromLink(const char* channel, const void* data, size_t size) {
  if (names_.sim_clock == channel) {
    simClock(data, size);
  } else if (names_.mocap == channel) {
    mocap(data, size);
  } else if (names_.contact == channel) {
    contact(data, size);
  } else {
    return false;
  }
  return true;
}

void InputChannels::onValveState(const lcm_recv_buf_t* rbuf, const char*, void* self) {
  static_cast<InputChannels*>(self)->valveState(rbuf->data, rbuf->data_size);
}

void InputChannels::wireReject(InputChannel channel, WireError error) {
  counters_.reject(wireCounter(channel, error), channel, *now_utime_, channelWhat(channel), toString(error));
}

// The callbacks run inside lcm_handle(), i.e. inside C code: nothing may throw
// out of them. After the layout check decode() cannot fail or allocate beyond
// the reserved capacity; the try blocks are the last line, not the logic.
void InputChannels::mocap(const void* data, size_t size) {
  const WireError e = checkMocapFrame(data, size);
  if (e != WireError::kNone) return wireReject(InputChannel::kMocap, e);
  bool dropped = false;
  RawMessage& slot = mocap_.pushSlot(dropped);
  if (dropped) counters_.add(DaemonCounter::kMocapSuperseded);
  std::memcpy(slot.bytes.data(), data, size);  // size <= kMaxMocapFrameBytes: checked
  slot.size = size;
}

void InputChannels::contact(const void* data, size_t size) {
  const WireError e = checkContactSensor(data, size);
  if (e != WireError::kNone) return wireReject(InputChannel::kContact, e);
  softarm::contact_sensor_t msg;
  if (msg.decode(data, 0, static_cast<int>(size)) != static_cast<int>(size)) {
    return wireReject(InputChannel::kContact, WireError::kTruncated);
  }
  bool dropped = false;
  contact_.pushSlot(dropped) = msg;
  if (dropped) counters_.add(DaemonCounter::kContactSuperseded);
}

void InputChannels::task(const void* data, size_t size) {
  if (size > kTaskBytes) {
    counters_.reject(DaemonCounter::kTaskTooLarge, InputChannel::kTask, *now_utime_,
                     "task: message rejected", "larger than 256 KiB");
    return;
  }
  if (task_count_ == kTaskQueue) {
    counters_.reject(DaemonCounter::kTaskQueueFull, InputChannel::kTask, *now_utime_,
                     "task: message rejected", "more tasks in one period than the queue holds");
    return;
  }
  RawMessage& slot = tasks_[(task_head_ + task_count_) % kTaskQueue];
  std::memcpy(slot.bytes.data(), data, size);
  slot.size = size;
  ++task_count_;
}

void InputChannels::valveState(const void* data, size_t size) {
  const WireError e = checkValveState(data, size, &valve_incoming_);
  if (e != WireError::kNone) return wireReject(InputChannel::kValves, e);
  bool dropped = false;  // the oldest goes, as for mocap
  valves_.pushSlot(dropped) = valve_incoming_;
  if (dropped) counters_.add(DaemonCounter::kValvesSuperseded);
}

void InputChannels::simClock(const void* data, size_t size) {
  if (size > kClockBytes) return wireReject(InputChannel::kSimClock, WireError::kTooMany);
  SimClockFields fields;
  const WireError e = checkSimClock(data, size, &fields);
  if (e != WireError::kNone) return wireReject(InputChannel::kSimClock, e);
  std::memcpy(clock_.bytes.data(), data, size);
  clock_.size = size;
  clock_header_.utime = fields.utime;
  clock_header_.seq = fields.seq;
  clock_header_.num_tasks = fields.num_tasks;
  clock_header_.received_ns = monotonicNs();
  clock_pending_ = true;
}

const MocapFrame* InputChannels::takeMocap() {
  while (const RawMessage* slot = mocap_.take()) {
    try {
      if (mocap_message_.decode(slot->bytes.data(), 0, static_cast<int>(slot->size)) !=
          static_cast<int>(slot->size)) {
        wireReject(InputChannel::kMocap, WireError::kBadCount);
        continue;
      }
    } catch (...) {
      wireReject(InputChannel::kMocap, WireError::kBadCount);
      continue;
    }
    toMocapFrame(mocap_message_, frame_);
    return &frame_;
  }
  return nullptr;
}

const ContactReading* InputChannels::takeContact() {
  const softarm::contact_sensor_t* m = contact_.take();
  if (m == nullptr) return nullptr;
  toContactReading(*m, reading_);
  return &reading_;
}

const ValveStateFields* InputChannels::takeValveState() {
  return valves_.take();  // not refilled before the next take: callbacks run only while draining
}

bool InputChannels::takeTask(softarm::task_command_t& out) {
  while (task_count_ > 0) {
    const RawMessage& slot = tasks_[task_head_];
    task_head_ = (task_head_ + 1) % kTaskQueue;
    --task_count_;
    const WireError e = checkTaskCommand(slot.bytes.data(), slot.size);
    if (e != WireError::kNone) {
      wireReject(InputChannel::kTask, e);
      continue;
    }
    try {
      if (out.decode(slot.bytes.data(), 0, static_cast<int>(slot.size)) == static_cast<int>(slot.size)) {
        return true;
      }
    } catch (...) {
      // A count the layout check let through but the allocator refused.
    }
    wireReject(InputChannel::kTask, WireError::kBadCount);
  }
  return false;
}

const InputChannels::ClockHeader& InputChannels::takeClock() {
  clock_pending_ = false;
  return clock_header_;
}

bool InputChannels::decodeClock(softarm::sim_clock_t& out) const {
  try {
    return out.decode(clock_.bytes.data(), 0, static_cast<int>(clock_.size)) == static_cast<int>(clock_.size);
  } catch (...) {
    return false;
  }
}

}  // namespace softarm::daemon
