#include "status_message.hpp"

#include <algorithm>
#include <cstring>

namespace softarm::daemon {
namespace {

static_assert(static_cast<int>(InputChannel::kMocap) == static_cast<int>(Input::kMocap) &&
                  static_cast<int>(InputChannel::kContact) == static_cast<int>(Input::kContact) &&
                  static_cast<int>(InputChannel::kTask) == static_cast<int>(Input::kTask),
              "the daemon's channels start with the Controller's inputs");

// The Controller's report behind a daemon channel (the sim clock has none).
const InputReport* controllerReport(const ControllerStatus& s, InputChannel channel) {
  switch (channel) {
    case InputChannel::kMocap: return &s.inputs[static_cast<size_t>(Input::kMocap)];
    case InputChannel::kContact: return &s.inputs[static_cast<size_t>(Input::kContact)];
    case InputChannel::kTask: return &s.inputs[static_cast<size_t>(Input::kTask)];
    case InputChannel::kValves: return &s.inputs[static_cast<size_t>(Input::kValves)];
    case InputChannel::kSimClock:
    case InputChannel::kCount: break;
  }
  return nullptr;
}

void setText(std::string& s, const char* text) {
  s.assign(text, std::min(StatusMessage::kMaxText, std::strlen(text)));
}

void copy(const Eigen::VectorXd& from, std::vector<double>& to) {
  for (size_t i = 0; i < to.size(); ++i) to[i] = from[static_cast<Eigen::Index>(i)];
}

void copy2(const Eigen::Vector2d& from, double* to) {
  to[0] = from[0];
  to[1] = from[1];
}

}  // namespace

StatusMessage::StatusMessage(int n, const CounterTable& table) : table_(table) {
  softarm::controller_status_t& m = message_;
  m = softarm::controller_status_t{};
  m.num_segments = n;
  for (auto* v : {&m.q, &m.dq, &m.q_ref, &m.dq_ref, &m.tau, &m.tau_filtered, &m.integral_q}) {
    v->assign(static_cast<size_t>(n), 0.0);
  }
  m.saturated.assign(static_cast<size_t>(n), 0);
  m.num_chambers = 2 * n;
  m.pressures.assign(static_cast<size_t>(2 * n), 0.0);
  m.num_counters = static_cast<int32_t>(table.names().size());
  m.counter_names = table.names();
  m.counter_values.assign(table.names().size(), 0);
  m.transitions.resize(kTransitions);
  m.num_channels = static_cast<int32_t>(kInputChannels);
  m.channels.resize(kInputChannels);
  for (size_t c = 0; c < kInputChannels; ++c) {
    m.channels[c] = softarm::input_channel_status_t{};
    m.channels[c].name = toString(static_cast<InputChannel>(c));
  }
  m.task_taken_id = m.task_refused_id = -1;

  // Size the buffer for the largest message: every text at its limit, every
  // transition slot used. Then the texts go back to empty, keeping capacity.
  const std::string longest(kMaxText, 'x');
  m.fault_reason = m.last_rejection = m.task_refused_reason = longest;
  for (auto& t : m.transitions) t.reason = longest;
  for (auto& c : m.channels) c.last_rejection = longest;
  m.num_transitions = kTransitions;
  buffer_.resize(static_cast<size_t>(m.getEncodedSize()));
  m.fault_reason.clear();
  m.last_rejection.clear();
  m.task_refused_reason.clear();
  for (auto& t : m.transitions) t.reason.clear();
  for (auto& c : m.channels) c.last_rejection.clear();
  m.num_transitions = 0;
}

bool StatusMessage::encode(const Controller& controller, const LoopFigures& loop,
                           const DaemonCounters& counters) {
  const ControllerStatus& s = controller.status();
  softarm::controller_status_t& m = message_;
  m.utime = s.utime;
  m.tick = static_cast<int64_t>(s.tick);
  m.state = static_cast<int8_t>(s.state);
  m.task_mode = static_cast<int8_t>(s.task_mode);
  setText(m.fault_reason, s.fault_reason);
  setText(m.last_rejection, counters.lastRejection().c_str());

  copy(s.q, m.q);
  copy(s.dq, m.dq);
  copy(s.q_ref, m.q_ref);
  copy(s.dq_ref, m.dq_ref);
  copy(s.tau, m.tau);
  copy(s.tau_filtered, m.tau_filtered);
  copy(s.integral_q, m.integral_q);
  for (size_t i = 0; i < m.saturated.size(); ++i) m.saturated[i] = s.saturated[static_cast<Eigen::Index>(i)];
  copy(s.pressures, m.pressures);

  copy2(s.x, m.x);
  copy2(s.x_d, m.x_d);
  copy2(s.n_par, m.n_par);
  copy2(s.n_perp, m.n_perp);
  m.integral_c = s.integral_c;
  m.in_contact = s.in_contact;
  copy2(s.contact_force, m.contact_force);
  m.mocap_age = s.mocap_age;

  const TimingStats& t = *loop.timing;
  const TimingSummary period = t.sinceStart(TimingStats::kPeriod);
  const TimingSummary compute = t.sinceStart(TimingStats::kCompute);
  const TimingSummary period_1s = t.lastSecond(TimingStats::kPeriod);
  const TimingSummary compute_1s = t.lastSecond(TimingStats::kCompute);
  m.period_p50 = period.p50_us;
  m.period_p99 = period.p99_us;
  m.period_max = period.max_us;
  m.compute_p50 = compute.p50_us;
  m.compute_p99 = compute.p99_us;
  m.compute_max = compute.max_us;
  m.period_p50_1s = period_1s.p50_us;
  m.period_p99_1s = period_1s.p99_us;
  m.period_max_1s = period_1s.max_us;
  m.compute_p50_1s = compute_1s.p50_us;
  m.compute_p99_1s = compute_1s.p99_us;
  m.compute_max_1s = compute_1s.max_us;
  const TimingSummary wake = t.sinceStart(TimingStats::kWakeLatency);
  const TimingSummary wake_1s = t.lastSecond(TimingStats::kWakeLatency);
  m.wakeup_p50 = wake.p50_us;
  m.wakeup_p99 = wake.p99_us;
  m.wakeup_max = wake.max_us;
  m.wakeup_p50_1s = wake_1s.p50_us;
  m.wakeup_p99_1s = wake_1s.p99_us;
  m.wakeup_max_1s = wake_1s.max_us;
  m.overruns = loop.overruns;

  table_.fill(s, counters, m.counter_values.data());

  for (size_t c = 0; c < kInputChannels; ++c) {
    const auto channel = static_cast<InputChannel>(c);
    softarm::input_channel_status_t& out = m.channels[c];
    const RejectionText& last = counters.lastRejection(channel);
    setText(out.last_rejection, last.text.c_str());
    out.last_rejection_utime = last.utime;
    out.rejected = static_cast<int64_t>(counters.rejected(channel));
    if (channel == InputChannel::kSimClock) {
      out.accepted = static_cast<int64_t>(loop.sim_clock_accepted);  // it defines the time: offset 0
      continue;
    }
    const InputReport& r = *controllerReport(s, channel);
    out.accepted = static_cast<int64_t>(r.accepted);
    out.rejected += static_cast<int64_t>(r.rejected);
    out.offset_last = r.offset_last;
    out.offset_min = r.seen ? r.offset_min : 0.0;
    out.offset_max = r.seen ? r.offset_max : 0.0;
  }
  m.task_taken_id = loop.task_taken_id;
  m.task_refused_id = loop.task_refused_id;
  setText(m.task_refused_reason, loop.task_refused_reason);

  m.transitions_total = static_cast<int64_t>(controller.transitionCount());
  const size_t kept = controller.transitionsKept();
  const size_t shown = std::min<size_t>(kept, kTransitions);
  m.num_transitions = static_cast<int32_t>(shown);
  for (size_t i = 0; i < shown; ++i) {
    const ControllerTransition& tr = controller.transition(kept - shown + i);
    softarm::contact_transition_t& out = m.transitions[i];
    out.utime = tr.utime;
    out.from_state = static_cast<int8_t>(tr.from);
    out.to_state = static_cast<int8_t>(tr.to);
    setText(out.reason, tr.reason);
  }

  size_ = m.getEncodedSize();
  return size_ <= static_cast<int>(buffer_.size()) && m.encode(buffer_.data(), 0, size_) == size_;
}

}  // namespace softarm::daemon
