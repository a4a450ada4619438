#include "input_channels.hpp"

#include <time.h>

#include <cstring>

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
  }
  return "input rejected";
}

}  // namespace

InputChannels::InputChannels(lcm_t* lcm, const ChannelNames& names, bool sim_clock,
                             DaemonCounters& counters)
    : lcm_(lcm), counters_(counters) {
  mocap_scratch_.bodies.reserve(kMaxMocapBodies);
  mocap_pending_.bodies.reserve(kMaxMocapBodies);
  frame_.bodies.reserve(kMaxMocapBodies);
  for (RawTask& t : tasks_) t.bytes.resize(kTaskBytes);
  const auto add = [&](const std::string& channel, lcm_msg_handler_t handler) {
    lcm_subscription_t* s = lcm_subscribe(lcm_, channel.c_str(), handler, this);
    if (s != nullptr) {
      lcm_subscription_set_queue_capacity(s, kQueueCapacity);
      subscriptions_.push_back(s);
    }
  };
  add(names.mocap, &InputChannels::onMocap);
  add(names.contact, &InputChannels::onContact);
  add(names.task, &InputChannels::onTask);
  if (sim_clock) add(names.sim_clock, &InputChannels::onSimClock);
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

void InputChannels::wireReject(InputChannel channel, WireError error) {
  counters_.reject(wireCounter(channel, error), channelWhat(channel), toString(error));
}

// The callbacks run inside lcm_handle(), i.e. inside C code: nothing may throw
// out of them. After the layout check decode() cannot fail or allocate beyond
// the reserved capacity; the try blocks are the last line, not the logic.
void InputChannels::mocap(const void* data, size_t size) {
  const WireError e = checkMocapFrame(data, size);
  if (e != WireError::kNone) return wireReject(InputChannel::kMocap, e);
  try {
    if (mocap_scratch_.decode(data, 0, static_cast<int>(size)) != static_cast<int>(size)) {
      return wireReject(InputChannel::kMocap, WireError::kBadCount);
    }
  } catch (...) {
    return wireReject(InputChannel::kMocap, WireError::kBadCount);
  }
  if (mocap_waiting_) {
    if (mocap_scratch_.utime <= mocap_pending_.utime) {
      counters_.reject(DaemonCounter::kMocapOutOfOrder, "mocap: frame not newer than the one waiting");
      return;
    }
    counters_.add(DaemonCounter::kMocapSuperseded);
  }
  std::swap(mocap_scratch_, mocap_pending_);  // swaps the vectors' storage: no allocation
  mocap_waiting_ = true;
}

void InputChannels::contact(const void* data, size_t size) {
  const WireError e = checkContactSensor(data, size);
  if (e != WireError::kNone) return wireReject(InputChannel::kContact, e);
  softarm::contact_sensor_t msg;
  if (msg.decode(data, 0, static_cast<int>(size)) != static_cast<int>(size)) {
    return wireReject(InputChannel::kContact, WireError::kTruncated);
  }
  if (contact_waiting_) {
    if (msg.utime <= contact_pending_.utime) {
      counters_.reject(DaemonCounter::kContactOutOfOrder,
                       "contact: reading not newer than the one waiting");
      return;
    }
    counters_.add(DaemonCounter::kContactSuperseded);
  }
  contact_pending_ = msg;
  contact_waiting_ = true;
}

void InputChannels::task(const void* data, size_t size) {
  if (size > kTaskBytes) {
    counters_.reject(DaemonCounter::kTaskTooLarge, "task: message rejected", "larger than 256 KiB");
    return;
  }
  if (task_count_ == kTaskQueue) {
    counters_.reject(DaemonCounter::kTaskQueueFull, "task: message rejected",
                     "more tasks in one period than the queue holds");
    return;
  }
  RawTask& slot = tasks_[(task_head_ + task_count_) % kTaskQueue];
  std::memcpy(slot.bytes.data(), data, size);
  slot.size = size;
  ++task_count_;
}

void InputChannels::simClock(const void* data, size_t size) {
  const WireError e = checkSimClock(data, size);
  if (e != WireError::kNone) return wireReject(InputChannel::kSimClock, e);
  softarm::sim_clock_t msg;
  if (msg.decode(data, 0, static_cast<int>(size)) != static_cast<int>(size)) {
    return wireReject(InputChannel::kSimClock, WireError::kTruncated);
  }
  clock_ = msg;
  clock_pending_ = true;
  clock_received_ns_ = monotonicNs();
}

const MocapFrame* InputChannels::takeMocap() {
  if (!mocap_waiting_) return nullptr;
  mocap_waiting_ = false;
  const softarm::mocap_frame_t& m = mocap_pending_;
  frame_.utime = m.utime;
  frame_.bodies.resize(static_cast<size_t>(m.num_bodies));  // within the reserved capacity
  for (int b = 0; b < m.num_bodies; ++b) {
    const softarm::mocap_body_t& in = m.bodies[static_cast<size_t>(b)];
    MocapBody& out = frame_.bodies[static_cast<size_t>(b)];
    out.id = in.id;
    out.position = {in.position[0], in.position[1], in.position[2]};
    out.orientation = {in.orientation[0], in.orientation[1], in.orientation[2], in.orientation[3]};
    out.tracked = in.tracked;
  }
  return &frame_;
}

const ContactReading* InputChannels::takeContact() {
  if (!contact_waiting_) return nullptr;
  contact_waiting_ = false;
  reading_.utime = contact_pending_.utime;
  reading_.force = {contact_pending_.force[0], contact_pending_.force[1]};
  reading_.in_contact = contact_pending_.in_contact;
  return &reading_;
}

bool InputChannels::takeTask(softarm::task_command_t& out) {
  while (task_count_ > 0) {
    const RawTask& slot = tasks_[task_head_];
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

const softarm::sim_clock_t& InputChannels::takeClock(int64_t* received_ns) {
  clock_pending_ = false;
  *received_ns = clock_received_ns_;
  return clock_;
}

}  // namespace softarm::daemon
