#include "recorder.hpp"

#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <vector>

#include "softarm/recorder_ack_t.hpp"
#include "softarm/sim_clock_t.hpp"

namespace softarm::recorder {
namespace {

// LCM's per-subscription queue between lcm_handle() calls: the lockstep keeps
// it short, this only makes sure a burst outside it (a flood of tasks) is kept.
constexpr int kQueueCapacity = 100000;

}  // namespace

Recorder::Recorder(lcm_t* lcm, const std::string& path, const std::string& prefix, bool ack,
                   int64_t ack_every, apps::SimLink* ack_link)
    : lcm_(lcm),
      clock_channel_(prefix + "SIM_CLOCK"),
      ack_channel_(prefix + "RECORDER_ACK"),
      ack_(ack),
      ack_link_(ack_link),
      ack_every_(ack_every < 1 ? 1 : ack_every) {
  log_ = lcm_eventlog_create(path.c_str(), "w");
  if (log_ == nullptr) throw std::runtime_error("cannot create the log " + path + ": " + std::strerror(errno));
  // A buffer for ~1000 events (the loop flushes every 1000 and on quiet):
  // one write per flush, not one per few events.
  std::setvbuf(log_->f, nullptr, _IOFBF, 1 << 18);
  subscription_ = lcm_subscribe(lcm_, ".*", &Recorder::onMessage, this);
  if (subscription_ == nullptr) {
    lcm_eventlog_destroy(log_);
    throw std::runtime_error("cannot subscribe to the bus");
  }
  lcm_subscription_set_queue_capacity(subscription_, kQueueCapacity);
}

Recorder::~Recorder() {
  if (subscription_ != nullptr) lcm_unsubscribe(lcm_, subscription_);
  if (log_ != nullptr) lcm_eventlog_destroy(log_);  // flushes and closes
}

void Recorder::onMessage(const lcm_recv_buf_t* rbuf, const char* channel, void* self) {
  static_cast<Recorder*>(self)->record(rbuf, channel);
}

void Recorder::record(const lcm_recv_buf_t* rbuf, const char* channel) {
  lcm_eventlog_event_t event{};
  event.eventnum = events_;
  event.timestamp = rbuf->recv_utime;
  event.channellen = static_cast<int32_t>(std::strlen(channel));
  event.datalen = static_cast<int32_t>(rbuf->data_size);
  event.channel = const_cast<char*>(channel);
  event.data = rbuf->data;
  if (lcm_eventlog_write_event(log_, &event) != 0) {
    if (!failed_) std::fprintf(stderr, "softarm-recorder: writing the log failed: %s\n", std::strerror(errno));
    failed_ = true;
    return;
  }
  ++events_;
  if (ack_ && clock_channel_ == channel) onClock(rbuf);
}

// A message on the clock channel that is not a sim_clock_t is recorded but
// not acknowledged.
void Recorder::onClock(const lcm_recv_buf_t* rbuf) {
  const int size = static_cast<int>(rbuf->data_size);
  try {
    if (clock_.decode(rbuf->data, 0, size) != size) return;
  } catch (...) {
    return;  // a count the generated decoder refused
  }
  if (clock_.seq <= pending_seq_) {
    // A re-sent clock: the plant got no answer to it, maybe for want of an
    // ack (lost, or not due yet). Everything up to the newest clock is
    // recorded: say so at once.
    acknowledge(pending_seq_, pending_utime_);
    return;
  }
  pending_seq_ = clock_.seq;
  pending_utime_ = clock_.utime;
  if (pending_seq_ % ack_every_ == 0) acknowledge(pending_seq_, pending_utime_);
}

void Recorder::acknowledgePending() {
  if (ack_ && ackPending()) acknowledge(pending_seq_, pending_utime_);
}

void Recorder::acknowledge(int64_t seq, int64_t utime) {
  // Received and written to the log (its stdio buffer: flushed on quiet, every
  // 1000 events and at exit) — out of the socket, so nothing can overflow.
  softarm::recorder_ack_t ack{};
  ack.utime = utime;
  ack.seq = seq;
  ack.events = events_;
  uint8_t buffer[64];
  const int ack_size = ack.getEncodedSize();
  if (ack_size > static_cast<int>(sizeof buffer) || ack.encode(buffer, 0, ack_size) != ack_size) {
    if (!failed_) std::fprintf(stderr, "softarm-recorder: encoding %s failed\n", ack_channel_.c_str());
    failed_ = true;
    return;
  }
  // The link first: the plant waits on it. A plant that has ended closed its
  // end; the bus still gets the ack (the harness follows the log's acks).
  if (ack_link_ != nullptr && !ack_link_->send(ack_channel_, buffer, static_cast<size_t>(ack_size))) {
    std::fprintf(stderr, "softarm-recorder: the ack link to the plant is closed at seq %lld (%s)\n",
                 static_cast<long long>(seq), ack_link_->errorText().c_str());
    ack_link_ = nullptr;
  }
  if (lcm_publish(lcm_, ack_channel_.c_str(), buffer, static_cast<unsigned int>(ack_size)) != 0) {
    if (!failed_) std::fprintf(stderr, "softarm-recorder: publishing %s failed\n", ack_channel_.c_str());
    failed_ = true;
    return;
  }
  acked_seq_ = seq;
  ++acks_;
}

void Recorder::flush() { std::fflush(log_->f); }

}  // namespace softarm::recorder
