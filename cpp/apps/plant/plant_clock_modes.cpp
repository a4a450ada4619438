#include "plant_clock_modes.hpp"

#include "common/clock.hpp"

#include <poll.h>
#include <time.h>

#include <cerrno>
#include <cinttypes>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>

#include "plant_messages.hpp"
#include "softarm/recorder_ack_t.hpp"
#include "softarm/terminal_pressures_t.hpp"
#include "softarm/plant/offline_run.hpp"

namespace softarm::plant_app {

volatile std::sig_atomic_t g_stop = 0;

namespace {

using apps::monotonicNs;
using apps::realtimeUs;

enum class Wait { kHandled, kIdle, kFailed };

// Receives the valve terminal's outlet pressures (plant.valves.input:
// terminal) and keeps the newest acceptable one; each malformed message
// (a valve the tubing needs is missing, a non-finite pressure: the library's
// TerminalCoupling judges) is counted on receipt and changes nothing.
class TerminalListener {
 public:
  explicit TerminalListener(const plant::PlantConfig& config)
      : coupling_(config.valves.tubing), chambers_(2 * config.n()) {}

  void handle(const lcm::ReceiveBuffer*, const std::string&, const softarm::terminal_pressures_t* msg) {
    ++received_;
    const int valves = static_cast<int>(std::min<size_t>(msg->pressures.size(),
                                                         static_cast<size_t>(std::max(msg->num_valves, 0))));
    switch (coupling_.map(msg->pressures.data(), valves, chambers_)) {
      case plant::TerminalRejection::kNone:
        message_ = *msg;
        fresh_ = true;
        break;
      case plant::TerminalRejection::kTooFewValves: ++too_few_valves_; break;
      case plant::TerminalRejection::kNonFinite: ++non_finite_; break;
    }
  }
  // Applies the newest acceptable message, if one came since the last call.
  void apply(plant::Plant& plant) {
    if (!fresh_) return;
    fresh_ = false;
    if (plant.setTerminalPressures(message_.pressures.data(), message_.num_valves) ==
        plant::TerminalRejection::kNone) {
      ++applied_;
    }
  }
  long received() const { return received_; }
  long applied() const { return applied_; }
  long tooFewValves() const { return too_few_valves_; }
  long nonFinite() const { return non_finite_; }

 private:
  plant::TerminalCoupling coupling_;
  Eigen::VectorXd chambers_;
  softarm::terminal_pressures_t message_{};
  bool fresh_ = false;
  long received_ = 0, applied_ = 0, too_few_valves_ = 0, non_finite_ = 0;
};

int wrongSizeError(const ValveListener& l, const MessageSink& out, int n) {
  std::fprintf(stderr,
               "softarm-plant: %s carries %d chambers but the plant has %d segments (%d chambers): "
               "the controller's and the plant's configs disagree on the number of segments\n",
               out.channel(Channel::kValveCmd).c_str(), l.wrongSize() < 0 ? 0 : l.wrongSize(), n,
               2 * n);
  return 2;
}

bool durationReached(const ClockOptions& o, int64_t t_ns) {
  return o.duration_ns >= 0 && t_ns >= o.duration_ns;
}

}  // namespace

std::vector<ScheduledTask> loadTaskSchedule(const std::string& path, int64_t period_ns) {
  lcm::LogFile log(path, "r");
  if (!log.good()) throw std::runtime_error("--tasks " + path + ": cannot open the LCM log");
  std::vector<ScheduledTask> tasks;
  for (const lcm::LogEvent* e = log.readNextEvent(); e != nullptr; e = log.readNextEvent()) {
    ScheduledTask t;
    if (e->timestamp < 0 ||
        t.message.decode(e->data, 0, static_cast<int>(e->datalen)) != static_cast<int>(e->datalen)) {
      throw std::runtime_error("--tasks " + path + ": event " + std::to_string(e->eventnum) +
                               " is not a task_command_t at a time >= 0");
    }
    t.tick = taskTick(e->timestamp, period_ns);
    if (!tasks.empty() && t.tick < tasks.back().tick) {
      throw std::runtime_error("--tasks " + path + ": event " + std::to_string(e->eventnum) +
                               " is earlier than the one before it");
    }
    tasks.push_back(std::move(t));
  }
  return tasks;
}

namespace {

// The recorder's acknowledgements (sim mode with a recorder in the lockstep).
class AckListener {
 public:
  void handle(const lcm::ReceiveBuffer*, const std::string&, const softarm::recorder_ack_t* msg) { take(*msg); }
  void take(const softarm::recorder_ack_t& msg) {
    if (msg.seq > acked_) acked_ = msg.seq;
  }
  int64_t acked() const { return acked_; }

 private:
  int64_t acked_ = -1;
};

enum class WaitResult { kAnswered, kStopped, kTimedOut, kFailed, kLinkClosed };

// sim with --sim-link-fd / --recorder-link-fd: the controller's commands and
// the recorder's acks arrive over links (common/sim_link.hpp), each frame on
// <prefix>VALVE_CMD decoded into the listener, each on <prefix>RECORDER_ACK
// into the acks; anything else is counted and dropped.
class LinkReader {
 public:
  LinkReader(apps::SimLink& link, const char* peer, const MessageOut& out, ValveListener* listener,
             AckListener* acks)
      : link_(link),
        peer_(peer),
        valve_channel_(out.channel(Channel::kValveCmd)),
        ack_channel_(out.channel(Channel::kRecorderAck)),
        listener_(listener),
        acks_(acks) {}

  int fileno() const { return link_.fileno(); }
  const char* peer() const { return peer_; }
  // Takes every frame queued; false once the peer closed its end.
  bool drain() {
    for (;;) {
      switch (link_.receive()) {
        case apps::SimLink::Receive::kNone: return true;
        case apps::SimLink::Receive::kMessage: take(); break;
        case apps::SimLink::Receive::kTruncated: ++other_; break;
        case apps::SimLink::Receive::kClosed:
        case apps::SimLink::Receive::kFailed: return false;
      }
    }
  }
  long other() const { return other_; }
  std::string closedText() const {
    return link_.errorText().empty() ? std::string("the ") + peer_ + " closed it" : link_.errorText();
  }

 private:
  void take() {
    const int size = static_cast<int>(link_.size());
    if (listener_ != nullptr && valve_channel_ == link_.channel() &&
        command_.decode(link_.data(), 0, size) == size) {
      listener_->take(command_);
    } else if (acks_ != nullptr && ack_channel_ == link_.channel() && ack_.decode(link_.data(), 0, size) == size) {
      acks_->take(ack_);
    } else {
      ++other_;
    }
  }

  apps::SimLink& link_;
  const char* peer_;
  const std::string& valve_channel_;
  const std::string& ack_channel_;
  ValveListener* listener_;
  AckListener* acks_;
  softarm::valve_command_t command_;
  softarm::recorder_ack_t ack_;
  long other_ = 0;
};

// Waits up to timeout_ns (SIGINT/SIGTERM unblocked meanwhile, so a signal
// ends the wait) for the links (sim with --sim-link-fd / --recorder-link-fd;
// a null one is skipped) and LCM (if `lcm`: in sim only when something is
// subscribed there, since asking LCM for its descriptor starts its receive
// thread), and handles what arrived: each link's whole queue, one LCM
// message. *closed: the reader whose peer closed its end, if one did.
Wait waitAndHandle(lcm::LCM* lcm, int64_t timeout_ns, const sigset_t& mask, LinkReader* const* links = nullptr,
                   int num_links = 0, const LinkReader** closed = nullptr) {
  pollfd fds[3];
  nfds_t count = 0;
  for (int i = 0; i < num_links; ++i) fds[count++] = pollfd{links[i] != nullptr ? links[i]->fileno() : -1, POLLIN, 0};
  if (lcm != nullptr) fds[count++] = pollfd{lcm->getFileno(), POLLIN, 0};
  if (timeout_ns < 0) timeout_ns = 0;
  const timespec ts{static_cast<time_t>(timeout_ns / 1000000000),
                    static_cast<long>(timeout_ns % 1000000000)};
  const int ready = ppoll(fds, count, &ts, &mask);
  if (ready < 0) return errno == EINTR ? Wait::kIdle : Wait::kFailed;
  if (ready == 0) return Wait::kIdle;
  Wait result = Wait::kIdle;
  for (int i = 0; i < num_links; ++i) {
    if (fds[i].revents == 0) continue;
    if (!links[i]->drain()) *closed = links[i];
    result = Wait::kHandled;
  }
  if (lcm != nullptr && (fds[count - 1].revents & POLLIN)) {
    if (lcm->handle() != 0) return Wait::kFailed;
    result = Wait::kHandled;
  }
  return result;
}

// Handles every LCM message already received; false on an LCM failure.
bool drainPending(lcm::LCM& lcm, const sigset_t& mask) {
  for (;;) {
    const Wait w = waitAndHandle(&lcm, 0, mask);
    if (w == Wait::kFailed) return false;
    if (w == Wait::kIdle) return true;
  }
}

// Waits (bounded by `timeout` wall seconds) until answered(), re-sending the
// clock every `resend_every` ns meanwhile (re-sends are transport: not logged).
// A wrong-sized command or a stop signal ends the wait too (the caller looks).
// What the link mode held back for the bus is published first.
template <class Answered>
WaitResult awaitAnswer(lcm::LCM* lcm, LinkReader* const* links, int num_links, MessageSink& out,
                       SimLockstep& lockstep, const Answered& answered, double timeout, int64_t resend_every,
                       const ClockOptions& options, const ValveListener& listener, const LinkReader** closed) {
  const int64_t start = monotonicNs();
  const int64_t deadline = start + std::llround(timeout * 1e9);
  int64_t next_resend = start + resend_every;
  for (;;) {
    out.flushBus();
    if (answered()) return WaitResult::kAnswered;
    if (*closed != nullptr || !out.linkGood()) return WaitResult::kLinkClosed;
    if (g_stop || listener.wrongSize() != 0) return WaitResult::kStopped;
    const int64_t now = monotonicNs();
    if (now >= deadline) return WaitResult::kTimedOut;
    if (now >= next_resend) {
      lockstep.resendClock();  // transport: not logged
      next_resend += resend_every;
      continue;
    }
    const int64_t wake = std::min(deadline, next_resend);
    if (waitAndHandle(lcm, wake - now, options.wait_mask, links, num_links, closed) == Wait::kFailed) {
      std::fprintf(stderr, "softarm-plant: LCM receive failed on %s\n", options.lcm_url.c_str());
      return WaitResult::kFailed;
    }
  }
}

int recorderTimeout(const MessageSink& out, int64_t seq, double timeout, int64_t t_ns,
                    const ClockOptions& options) {
  std::fprintf(stderr,
               "softarm-plant: no %s for seq %" PRId64 " within %.3g s (sim time %.6f s): "
               "is softarm-recorder running on %s (--recorder)?\n",
               out.channel(Channel::kRecorderAck).c_str(), seq, timeout, static_cast<double>(t_ns) * 1e-9,
               options.lcm_url.c_str());
  return 3;
}

int linkClosed(const MessageSink& out, const LinkReader* closed, int64_t seq) {
  std::fprintf(stderr, "softarm-plant: the sim link to the %s is gone at seq %" PRId64 " (%s)\n",
               closed != nullptr ? closed->peer() : "controller", seq,
               (closed != nullptr ? closed->closedText() : out.linkError()).c_str());
  return 3;
}

}  // namespace

int runSimClock(plant::Plant& plant, lcm::LCM& lcm, MessageSink& out, const ClockOptions& options) {
  const plant::PlantConfig& config = plant.config();
  const int n = plant.n();
  ValveListener listener(n);
  AckListener acks;
  // With a link the commands (the acks) come over it, not from the bus, where
  // the same messages also go, for the log and every other listener. With
  // both nothing is subscribed on LCM, and its receive thread never starts.
  std::unique_ptr<LinkReader> controller_link, recorder_link;
  lcm::Subscription* sub = nullptr;
  if (options.link != nullptr) {
    controller_link = std::make_unique<LinkReader>(*options.link, "controller", out, &listener, nullptr);
    out.attachLink(options.link);
  } else {
    sub = lcm.subscribe(out.channel(Channel::kValveCmd), &ValveListener::handle, &listener);
    sub->setQueueCapacity(1000);  // a burst of stray commands must not drop the awaited one
  }
  lcm::Subscription* ack_sub = nullptr;
  if (options.recorder_link != nullptr) {
    recorder_link = std::make_unique<LinkReader>(*options.recorder_link, "recorder", out, nullptr, &acks);
  } else if (options.recorder) {
    ack_sub = lcm.subscribe(out.channel(Channel::kRecorderAck), &AckListener::handle, &acks);
    ack_sub->setQueueCapacity(1000);
  }
  lcm::LCM* listened = sub != nullptr || ack_sub != nullptr ? &lcm : nullptr;
  LinkReader* links[2] = {controller_link.get(), recorder_link.get()};
  const LinkReader* closed = nullptr;
  SimLockstep lockstep(plant, out, options.tasks);
  const int64_t period = plant.periodNs();
  // A clock message can be lost (UDP; a flood on the bus): every clock is
  // re-sent until answered — seq 0 every 100 ms while the controller starts,
  // later ones every 50 ms. The controller answers a repeated seq with the
  // same command without ticking again.
  constexpr int64_t kStartupResendNs = 100000000;
  constexpr int64_t kResendNs = 50000000;
  const int64_t loop_start = monotonicNs();
  lockstep.start();
  int64_t k = 0;
  for (;; ++k) {
    const int64_t t_k = k * period;
    if (durationReached(options, t_k) || g_stop) break;
    lockstep.clock(k);
    listener.expect(k);
    const double timeout = k == 0 ? config.sim.startup_timeout : config.sim.reply_timeout;
    // The recorder only paces the lockstep: clock k needs its ack of k - window.
    const int64_t must_be_acked = k - options.recorder_window;
    const auto answered = [&] {
      return listener.received() && (!options.recorder || acks.acked() >= must_be_acked);
    };
    const int64_t resend_every = k == 0 ? kStartupResendNs : kResendNs;
    const WaitResult w = awaitAnswer(listened, links, 2, out, lockstep, answered, timeout, resend_every, options,
                                     listener, &closed);
    if (w == WaitResult::kFailed) return 3;
    if (w == WaitResult::kLinkClosed) return linkClosed(out, closed, k);
    if (w == WaitResult::kTimedOut) {
      if (!listener.received()) {
        std::fprintf(stderr,
                     "softarm-plant: no %s with seq %" PRId64 " within %.3g s after %s (sim time "
                     "%.6f s): is a controller running with --clock sim on %s%s?\n",
                     out.channel(Channel::kValveCmd).c_str(), k, timeout,
                     out.channel(Channel::kSimClock).c_str(), static_cast<double>(t_k) * 1e-9,
                     options.lcm_url.c_str(), controller_link ? " (and the other end of --sim-link-fd)" : "");
        return 3;
      }
      return recorderTimeout(out, must_be_acked, timeout, t_k, options);
    }
    if (listener.wrongSize() != 0) return wrongSizeError(listener, out, n);
    if (g_stop) break;
    lockstep.apply(listener, k);
    lockstep.finish(k);
  }
  out.flushBus();
  out.attachLink(nullptr);  // the controller may close the link now: re-sends go on the bus only
  if (options.recorder && k > 0 && !g_stop) {
    // The last clocks are in flight to the recorder (up to the window): the
    // run ends once it has them all (it acknowledges the newest when the bus
    // goes quiet), so no more than this last tick is unrecorded at exit.
    const auto recorded = [&] { return acks.acked() >= k - 1; };
    const double timeout = config.sim.reply_timeout;
    links[0] = nullptr;
    const WaitResult w =
        awaitAnswer(listened, links, 2, out, lockstep, recorded, timeout, kResendNs, options, listener, &closed);
    if (w == WaitResult::kFailed) return 3;
    if (w == WaitResult::kLinkClosed) return linkClosed(out, closed, k);
    if (w == WaitResult::kTimedOut) return recorderTimeout(out, k - 1, timeout, (k - 1) * period, options);
  }
  const double loop_s = static_cast<double>(monotonicNs() - loop_start) * 1e-9;
  std::fprintf(stderr, "softarm-plant: sim clock stopped at %.6f s after %" PRId64
                       " ticks in %.3f s wall (%ld stray commands ignored, %ld non-finite)\n",
               static_cast<double>(plant.nowNs()) * 1e-9, k, loop_s,
               listener.ignored() + (controller_link ? controller_link->other() : 0), listener.nonFinite());
  if (sub != nullptr) lcm.unsubscribe(sub);
  if (ack_sub != nullptr) lcm.unsubscribe(ack_sub);
  return 0;
}

int runWallClock(plant::Plant& plant, lcm::LCM& lcm, MessageSink& out, const ClockOptions& options) {
  const int n = plant.n();
  const plant::PlantConfig& config = plant.config();
  // Coupled to a valve terminal, the plant takes the terminal's pressures and
  // no valve command at all: the bridge turns the commands into them.
  const bool terminal = config.valves.input == plant::ValveInput::kTerminal;
  const std::string terminal_channel = config.lcm.channel_prefix + config.valves.terminal_channel;
  ValveListener listener(n);
  TerminalListener terminal_listener(config);
  lcm::Subscription* sub =
      terminal ? lcm.subscribe(terminal_channel, &TerminalListener::handle, &terminal_listener)
               : lcm.subscribe(out.channel(Channel::kValveCmd), &ValveListener::handle, &listener);
  const int64_t start = monotonicNs();
  OutputPump pump(plant, out, realtimeUs(), 1.0 / (1.0 + options.clock_drift_ppm * 1e-6));
  const int64_t period = plant.periodNs();
  long late_periods = 0;
  pump.publishDue(0);
  pump.publishState(0);
  int64_t k = 0;
  for (;; ++k) {
    const int64_t t_k = k * period;
    if (durationReached(options, t_k) || g_stop) break;
    const int64_t deadline = start + pump.wallNs(t_k + period);
    int64_t now = monotonicNs();
    if (now > deadline + period) ++late_periods;  // behind the wall clock: no wait, catch up
    while (now < deadline && !g_stop) {
      if (waitAndHandle(&lcm, deadline - now, options.wait_mask) == Wait::kFailed) {
        std::fprintf(stderr, "softarm-plant: LCM receive failed on %s\n", options.lcm_url.c_str());
        return 3;
      }
      if (listener.wrongSize() != 0) return wrongSizeError(listener, out, n);
      now = monotonicNs();
    }
    if (g_stop) break;
    // The command held over [t_k, t_k+1] is the one applied at t_k (causal).
    plant.advanceTo(t_k + period);
    pump.publishDue(t_k + period);
    pump.publishState(k + 1);
    // Drain what arrived meanwhile, then the newest command holds from t_k+1.
    if (!drainPending(lcm, options.wait_mask)) {
      std::fprintf(stderr, "softarm-plant: LCM receive failed on %s\n", options.lcm_url.c_str());
      return 3;
    }
    if (listener.wrongSize() != 0) return wrongSizeError(listener, out, n);
    terminal_listener.apply(plant);  // the newest terminal pressures hold from t_k+1
    if (listener.takeFresh()) {
      plant.setCommand(listener.pressures());
      out.send(Channel::kValveCmd, listener.message(), pump.utime(t_k + period), false);
    }
  }
  if (terminal) {
    std::fprintf(stderr,
                 "softarm-plant: wall clock stopped at %.6f s (%ld late periods; %s: %ld received, "
                 "%ld applied, %ld rejected with too few valves, %ld non-finite)\n",
                 static_cast<double>(plant.nowNs()) * 1e-9, late_periods, terminal_channel.c_str(),
                 terminal_listener.received(), terminal_listener.applied(),
                 terminal_listener.tooFewValves(), terminal_listener.nonFinite());
  } else {
    std::fprintf(stderr, "softarm-plant: wall clock stopped at %.6f s (%ld late periods, %ld non-finite "
                         "commands)\n",
                 static_cast<double>(plant.nowNs()) * 1e-9, late_periods, listener.nonFinite());
  }
  lcm.unsubscribe(sub);
  return 0;
}

namespace {

// Offline: the same messages as the other modes, into the log (no LCM).
class OfflineWriter : public plant::OfflineSink {
 public:
  OfflineWriter(plant::Plant& plant, MessageSink& out) : out_(out) {
    plant.prepare(sample_);
    prepare(mocap_, static_cast<int>(sample_.bodies.size()));
    prepare(state_, plant.n());
    prepare(command_, plant.n());
    command_.mode = softarm::valve_command_t::MODE_PRESSURE;
  }
  void command(int64_t t_ns, int64_t row, const Eigen::VectorXd& p) override {
    command_.utime = t_ns / 1000;
    command_.seq = row;
    for (Eigen::Index j = 0; j < p.size(); ++j) command_.pressures[static_cast<size_t>(j)] = p[j];
    out_.send(Channel::kValveCmd, command_, command_.utime);
  }
  void mocap(const plant::MocapSample& s) override {
    toMessage(s, s.capture_ns / 1000, mocap_);
    out_.send(Channel::kMocap, mocap_, s.publish_ns / 1000);
  }
  void contact(const plant::ContactSample& s) override {
    toMessage(s, s.sample_ns / 1000, contact_);
    out_.send(Channel::kContact, contact_, s.publish_ns / 1000);
  }
  void event(const plant::ContactEvent&) override {}
  void state(int64_t k, const plant::PlantTruth& truth) override {
    toMessage(truth, truth.t_ns / 1000, k, state_);
    out_.send(Channel::kPlantState, state_, truth.t_ns / 1000);
    out_.csvRow(truth);
  }

 private:
  MessageSink& out_;
  plant::MocapSample sample_;
  softarm::mocap_frame_t mocap_{};
  softarm::contact_sensor_t contact_{};
  softarm::plant_state_t state_{};
  softarm::valve_command_t command_{};
};

}  // namespace

int runOfflineClock(plant::Plant& plant, const plant::PressureSchedule& schedule,
                    int64_t duration_ns, MessageSink& out) {
  OfflineWriter writer(plant, out);
  const bool complete = plant::runOffline(plant, schedule, duration_ns, writer, &g_stop);
  const plant::PlantStats s = plant.stats();
  std::fprintf(stderr,
               "softarm-plant: offline run %s at %.6f s (%ld steps, %ld rhs evaluations, %" PRIu64
               " contact events, %" PRIu64 "/%" PRIu64 " mocap frames dropped)\n",
               complete ? "done" : "interrupted", static_cast<double>(plant.nowNs()) * 1e-9, s.steps,
               s.rhs_evaluations, s.contact_events, s.mocap_dropped, s.mocap_captured);
  return 0;
}

}  // namespace softarm::plant_app
