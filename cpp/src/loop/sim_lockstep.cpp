#include "sim_lockstep.hpp"

#include <cmath>

#include "plant_messages.hpp"

namespace softarm::plant_app {

void ValveListener::take(const softarm::valve_command_t& msg) {
  if (msg.num_chambers != 2 * n_) {
    if (wrong_size_ == 0) wrong_size_ = msg.num_chambers == 0 ? -1 : msg.num_chambers;
    return;
  }
  if (lockstep_ && msg.seq != expected_) {
    ++ignored_;  // a late duplicate or a stray command
    return;
  }
  bool finite = true;
  for (int j = 0; j < 2 * n_; ++j) finite = finite && std::isfinite(msg.pressures[static_cast<size_t>(j)]);
  if (!finite) {
    ++non_finite_;
    if (lockstep_) received_ = true;  // answered, but nothing to apply: the last command holds
    return;
  }
  for (int j = 0; j < 2 * n_; ++j) pressures_[j] = msg.pressures[static_cast<size_t>(j)];
  message_ = msg;
  received_ = true;
  fresh_ = true;
}

OutputPump::OutputPump(plant::Plant& plant, MessageOut& out, int64_t utime_base, double wall_per_sim)
    : plant_(plant), out_(out), base_(utime_base), wall_per_sim_(wall_per_sim) {
  plant.prepare(sample_);
  prepare(mocap_, static_cast<int>(sample_.bodies.size()));
  prepare(state_, plant.n());
}

void OutputPump::publishDue(int64_t up_to_ns) {
  plant::ContactEvent event;
  while (plant_.popEvent(event)) {
  }  // the modes are visible in plant_state; the events are for offline analysis
  for (;;) {
    const int64_t m = plant_.nextMocapPublishNs(), c = plant_.nextContactPublishNs();
    if (m > up_to_ns && c > up_to_ns) break;
    if (m <= c) {
      plant_.popMocap(up_to_ns, sample_);
      toMessage(sample_, utime(sample_.capture_ns), mocap_);
      out_.send(Channel::kMocap, mocap_, utime(sample_.publish_ns));
    } else {
      plant_.popContact(up_to_ns, contact_sample_);
      toMessage(contact_sample_, utime(contact_sample_.sample_ns), contact_);
      out_.send(Channel::kContact, contact_, utime(contact_sample_.publish_ns));
    }
  }
}

void OutputPump::publishState(int64_t seq) {
  const plant::PlantTruth& truth = plant_.truth();
  toMessage(truth, utime(truth.t_ns), seq, state_);
  out_.send(Channel::kPlantState, state_, utime(truth.t_ns));
  out_.csvRow(truth);
}

SimLockstep::SimLockstep(plant::Plant& plant, MessageOut& out, const std::vector<ScheduledTask>& tasks)
    : plant_(plant), out_(out), tasks_(tasks), period_(plant.periodNs()), pump_(plant, out, 0) {}

void SimLockstep::start() {
  pump_.publishDue(0);
  pump_.publishState(0);
}

const softarm::sim_clock_t& SimLockstep::clock(int64_t k) {
  clock_.seq = k;
  clock_.utime = k * period_ / 1000;
  clock_.tasks.clear();
  while (next_task_ < tasks_.size() && tasks_[next_task_].tick <= k) {
    clock_.tasks.push_back(tasks_[next_task_++].message);
    clock_.tasks.back().utime = clock_.utime;
  }
  clock_.num_tasks = static_cast<int32_t>(clock_.tasks.size());
  out_.send(Channel::kSimClock, clock_, clock_.utime);
  return clock_;
}

void SimLockstep::resendClock() { out_.send(Channel::kSimClock, clock_, clock_.utime, true, false); }

void SimLockstep::apply(ValveListener& listener, int64_t k) {
  if (!listener.takeFresh()) return;
  plant_.setCommand(listener.pressures());
  out_.send(Channel::kValveCmd, listener.message(), k * period_ / 1000, false);
}

void SimLockstep::finish(int64_t k) {
  plant_.advanceTo(k * period_ + period_);
  pump_.publishDue(k * period_ + period_);
  pump_.publishState(k + 1);
}

}  // namespace softarm::plant_app
