#include "controller_step.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <utility>

namespace softarm::daemon {
namespace {

// The Controller's input channels in the daemon's numbering.
constexpr std::pair<Input, InputChannel> kControllerInputs[] = {
    {Input::kMocap, InputChannel::kMocap},
    {Input::kContact, InputChannel::kContact},
    {Input::kTask, InputChannel::kTask},
    {Input::kValves, InputChannel::kValves},
};

}  // namespace

ControllerStep::ControllerStep(const ControllerConfig& config, DaemonCounters& counters)
    : controller_(config),
      n_(controller_.model().n()),
      counters_(counters),
      status_period_us_(std::llround(1e6 / config.status_rate)) {
  // Task messages decode into vectors; reserve them for a typical arm so the
  // common tasks do not grow them (tasks may allocate, this only makes it rarer).
  task_message_.q_constant.reserve(static_cast<size_t>(n_));
  task_message_.pressures.reserve(static_cast<size_t>(2 * n_));
  task_refused_reason_.reserve(DaemonCounters::kMaxRejectionText);
}

void ControllerStep::handleTask(const softarm::task_command_t& message, int64_t now_utime) {
  const char* refused = nullptr;
  if (!convertTask(message, n_, request_, rejection_)) {
    counters_.reject(rejection_.counter, InputChannel::kTask, now_utime, rejection_.reason.c_str());
    refused = rejection_.reason.c_str();
  } else if (request_.reset_fault) {
    const uint64_t judged = controller_.status().inputs[static_cast<size_t>(Input::kTask)].rejected;
    refused = controller_.resetFault(now_utime, message.utime);
    if (refused == nullptr) {
      counters_.add(DaemonCounter::kTaskResetFault);
    } else if (controller_.status().inputs[static_cast<size_t>(Input::kTask)].rejected == judged) {
      // Not the stamp (the Controller counted that): the fault persists.
      counters_.reject(DaemonCounter::kTaskResetFaultRefused, InputChannel::kTask, now_utime,
                       "task: RESET_FAULT refused", refused);
    }
  } else {
    request_.task.utime = message.utime;
    refused = controller_.submitTask(request_.task, now_utime);  // counted and reasoned by the Controller
  }
  if (refused == nullptr) {
    task_taken_id_ = message.id;
  } else {
    task_refused_id_ = message.id;
    task_refused_reason_.assign(refused, std::min(std::strlen(refused), DaemonCounters::kMaxRejectionText));
  }
  noteControllerRejections();
}

void ControllerStep::noteControllerRejections() {
  const ControllerStatus& s = controller_.status();
  for (const auto& [input, channel] : kControllerInputs) {
    const InputReport& r = s.inputs[static_cast<size_t>(input)];
    uint64_t& seen = controller_rejections_seen_[static_cast<size_t>(input)];
    if (r.rejected != seen) {
      seen = r.rejected;
      counters_.noteRejection(channel, r.last_rejection_utime, r.last_rejection);
    }
  }
}

bool ControllerStep::statusDue(int64_t now_utime) {
  if (status_started_ && now_utime < next_status_utime_) return false;
  next_status_utime_ = status_started_ ? next_status_utime_ + status_period_us_ : now_utime + status_period_us_;
  if (next_status_utime_ <= now_utime) next_status_utime_ = now_utime + status_period_us_;
  status_started_ = true;
  return true;
}

int64_t ControllerStep::mocapUtime() const {
  return controller_.estimator().initialized() ? controller_.estimator().lastFrameUtime() : 0;
}

LoopFigures ControllerStep::figures(const TimingStats* timing, int64_t overruns) const {
  LoopFigures f;
  f.timing = timing;
  f.overruns = overruns;
  f.task_taken_id = task_taken_id_;
  f.task_refused_id = task_refused_id_;
  f.task_refused_reason = task_refused_reason_.c_str();
  f.sim_clock_accepted = counters_.get(DaemonCounter::kSimClockAccepted);
  return f;
}

}  // namespace softarm::daemon
