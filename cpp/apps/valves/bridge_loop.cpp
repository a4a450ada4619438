#include "bridge_loop.hpp"

#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>

#include "common/clock.hpp"

namespace softarm::valves {
namespace {

using apps::monotonicNs;

timespec toTimespec(int64_t ns) {
  return timespec{static_cast<time_t>(ns / 1000000000), static_cast<long>(ns % 1000000000)};
}

int64_t seconds(double s) { return std::llround(s * 1e9); }

}  // namespace

BridgeLoop::BridgeLoop(const ValvesConfig& config, apps::LcmBus& bus, apps::SdNotifier& notifier)
    : config_(config),
      bus_(bus),
      notifier_(notifier),
      gate_(config, counters_),
      limits_(config),
      link_(config.terminal.host, config.terminal.port, config.terminal.unit_id, config.terminal.response_timeout),
      terminal_(makeTerminal(config.terminal, config.chambers(), link_)),
      publisher_(bus, config.lcm.channel_prefix + "VALVE_STATE", config.chambers(), probe_.available()),
      n_(config.chambers()),
      period_ns_(std::llround(1e9 / config.terminal.rate)),
      backoff_ns_(seconds(config.safety.reconnect_initial)),
      setpoints_(static_cast<size_t>(n_), config.limits.vent_pressure),
      actual_(static_cast<size_t>(n_), std::nan("")),
      limited_(static_cast<size_t>(n_), 0),
      words_(static_cast<size_t>(n_), 0),
      vent_words_(static_cast<size_t>(n_), limits_.toWord(config.limits.vent_pressure)),
      zero_words_(static_cast<size_t>(n_), limits_.toWord(0.0)) {
  command_subscription_ = lcm_subscribe(bus.get(), (config.lcm.channel_prefix + "VALVE_CMD").c_str(), &onCommand, this);
  estop_subscription_ = lcm_subscribe(bus.get(), (config.lcm.channel_prefix + "ESTOP").c_str(), &onEstop, this);
  if (command_subscription_ == nullptr || estop_subscription_ == nullptr) {
    throw std::runtime_error("cannot subscribe to " + config.lcm.channel_prefix + "VALVE_CMD / ESTOP");
  }
  // Exhaust and vent setpoints in valve order are the same word everywhere;
  // a command's go through the chamber -> valve map in cycle().
}

BridgeLoop::~BridgeLoop() {
  lcm_unsubscribe(bus_.get(), command_subscription_);
  lcm_unsubscribe(bus_.get(), estop_subscription_);
}

void BridgeLoop::onCommand(const lcm_recv_buf_t* rbuf, const char*, void* self) {
  // LCM stamps the datagram's receipt on CLOCK_REALTIME: moved to the
  // monotonic scale (a command that waited in the socket is that much older).
  const int64_t now_ns = monotonicNs();
  const int64_t waited_ns = std::max<int64_t>(0, (apps::realtimeUs() - rbuf->recv_utime) * 1000);
  static_cast<BridgeLoop*>(self)->gate_.onCommand(rbuf->data, rbuf->data_size, now_ns - std::min(waited_ns, now_ns));
}

void BridgeLoop::onEstop(const lcm_recv_buf_t* rbuf, const char*, void* self) {
  static_cast<BridgeLoop*>(self)->gate_.onEstop(rbuf->data, rbuf->data_size);
}

void BridgeLoop::sleepUntil(int64_t deadline_ns, const volatile std::sig_atomic_t* stop) {
  const timespec ts = toTimespec(deadline_ns);
  int rc;
  do {
    rc = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
  } while (rc == EINTR && (stop == nullptr || !*stop));
}

void BridgeLoop::run(const volatile std::sig_atomic_t* stop, const std::vector<uint8_t>& startup_message) {
  bus_.warmUp(config_.lcm.channel_prefix + "VALVES_STARTUP", startup_message, 200);
  allocations_base_ = probe_.count();
  int64_t deadline = monotonicNs();
  next_watchdog_ns_ = deadline;
  while (!*stop) {
    sleepUntil(deadline, stop);
    if (*stop) break;
    cycle(monotonicNs());
    deadline += period_ns_;
    const int64_t done = monotonicNs();
    if (done >= deadline) {
      // The next deadline is gone already: skip it and any later passed ones.
      const int64_t missed = (done - deadline) / period_ns_ + 1;
      deadline += missed * period_ns_;
      counters_.add(Counter::kMissedCycles, missed);
    }
  }
}

void BridgeLoop::cycle(int64_t now_ns) {
  counters_.add(Counter::kCycles);
  bool hit_limit = false;
  bus_.drain(1000, &hit_limit);
  const Source source = gate_.decide(now_ns);
  if (source == Source::kCommand) {
    limits_.applyCommand(gate_.requested(), setpoints_.data(), limited_.data());
  } else {
    limits_.applySafe(limits_.vent(), setpoints_.data(), limited_.data());
  }
  for (int j = 0; j < n_; ++j) {
    words_[static_cast<size_t>(config_.valves[static_cast<size_t>(j)])] = limits_.toWord(setpoints_[static_cast<size_t>(j)]);
  }
  exchange(now_ns);
  publish(source);
  watchdog(monotonicNs());
}

void BridgeLoop::countFailure(LinkResult r, Counter kind) {
  counters_.add(kind);
  if (r == LinkResult::kException) counters_.add(Counter::kModbusExceptions);
  if (r == LinkResult::kTimeout) counters_.add(Counter::kTimeouts);
  publisher_.setError(link_.lastError());
}

void BridgeLoop::lost(int64_t now_ns, LinkResult why) {
  if (why == LinkResult::kDisconnected && connection_ != Connection::kConnecting &&
      connection_ != Connection::kReconnecting) {
    counters_.add(Counter::kDisconnects);
  }
  link_.close();
  if (connection_ != Connection::kConnecting) connection_ = Connection::kReconnecting;
  next_attempt_ns_ = now_ns + backoff_ns_;
  backoff_ns_ = std::min(2 * backoff_ns_, seconds(config_.safety.reconnect_max));
}

void BridgeLoop::exchange(int64_t now_ns) {
  std::fill(actual_.begin(), actual_.end(), std::nan(""));
  back_.status_word = -1;
  std::fill(back_.diagnostics.begin(), back_.diagnostics.end(), -1);
  if (connection_ == Connection::kConnecting || connection_ == Connection::kReconnecting) {
    if (now_ns < next_attempt_ns_) return;
    if (link_.connect() != LinkResult::kOk) {
      publisher_.setError(link_.lastError());
      return lost(now_ns, LinkResult::kError);
    }
    terminal_->beginStart(now_ns);
    connection_ = Connection::kStarting;
  }
  if (connection_ == Connection::kStarting) {
    LinkResult r = LinkResult::kOk;
    const Step step = terminal_->stepStart(now_ns, vent_words_.data(), &r);
    if (step == Step::kPending) return;
    if (step == Step::kFailed) {
      if (r != LinkResult::kOk) {
        countFailure(r, Counter::kWriteErrors);
        return lost(now_ns, r);
      }
      if (!started_once_) throw StartupError(terminal_->error());
      publisher_.setError(terminal_->error());
      return lost(now_ns, LinkResult::kError);
    }
    if (started_once_) counters_.add(Counter::kReconnects);
    started_once_ = true;
    connection_ = Connection::kRunning;
    backoff_ns_ = seconds(config_.safety.reconnect_initial);
    publisher_.setError("");
  }
  const LinkResult w = terminal_->write(words_.data());
  if (w != LinkResult::kOk) {
    countFailure(w, Counter::kWriteErrors);
    if (w == LinkResult::kDisconnected) lost(now_ns, w);
    return;  // a timed-out write's read would only wait for the same terminal
  }
  const LinkResult r = terminal_->read(back_);
  if (r != LinkResult::kOk) {
    countFailure(r, Counter::kReadErrors);
    if (r == LinkResult::kDisconnected) lost(now_ns, r);
    return;
  }
  for (int j = 0; j < n_; ++j) {
    actual_[static_cast<size_t>(j)] =
        limits_.fromWord(back_.actual[static_cast<size_t>(config_.valves[static_cast<size_t>(j)])]);
  }
}

void BridgeLoop::publish(Source source) {
  softarm::valve_state_t& m = publisher_.message();
  m.utime = apps::realtimeUs();
  m.cycle = counters_.get(Counter::kCycles);
  const bool command = source == Source::kCommand;
  m.command_seq = command ? gate_.seq() : -1;
  m.command_utime = command ? gate_.utime() : 0;
  m.connection = static_cast<int8_t>(connection_);
  m.source = static_cast<int8_t>(source);
  m.estop_latched = gate_.estopLatched();
  for (size_t j = 0; j < static_cast<size_t>(n_); ++j) {
    m.requested[j] = command ? gate_.requested()[j] : setpoints_[j];
    m.setpoints[j] = setpoints_[j];
    m.actual[j] = actual_[j];
    m.limited[j] = limited_[j];
    m.diagnostics[j] = back_.diagnostics[static_cast<size_t>(config_.valves[j])];
  }
  m.status_word = back_.status_word;
  if (probe_.available()) counters_.set(Counter::kHeapAllocations, static_cast<int64_t>(probe_.count() - allocations_base_));
  publisher_.publish(counters_);
}

void BridgeLoop::watchdog(int64_t now_ns) {
  const int64_t interval = notifier_.watchdogIntervalNs();
  if (interval <= 0 || now_ns < next_watchdog_ns_) return;
  notifier_.notify("WATCHDOG=1");
  next_watchdog_ns_ = now_ns + interval;
}

void BridgeLoop::shutdown() {
  connection_ = connection_ == Connection::kRunning ? Connection::kStopping : connection_;
  // The vent, at once (no slew), as one cycle.
  limits_.applySafe(limits_.vent(), setpoints_.data(), limited_.data());
  std::fill(words_.begin(), words_.end(), vent_words_[0]);
  const bool running = connection_ == Connection::kStopping;
  if (running) {
    const LinkResult w = terminal_->write(words_.data());
    if (w != LinkResult::kOk) countFailure(w, Counter::kWriteErrors);
  }
  publish(Source::kVentStartup);
  if (!running) return;  // no terminal to take a shut-down sequence
  // Exhaust (0 kPa) and the profile's end, one step per cycle from the next.
  int64_t deadline = monotonicNs() + period_ns_;
  sleepUntil(deadline, nullptr);
  terminal_->beginStop(monotonicNs());
  limits_.applySafe(0.0, setpoints_.data(), limited_.data());
  for (;;) {
    bool hit_limit = false;
    bus_.drain(1000, &hit_limit);
    LinkResult r = LinkResult::kOk;
    const Step step = terminal_->stepStop(monotonicNs(), zero_words_.data(), &r);
    if (step == Step::kFailed) countFailure(r, Counter::kWriteErrors);
    publish(Source::kExhaust);
    watchdog(monotonicNs());
    if (step != Step::kPending) break;
    deadline += period_ns_;
    sleepUntil(deadline, nullptr);
  }
}

}  // namespace softarm::valves
