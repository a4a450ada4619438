// What softarm-controller does at one tick, apart from the transport: its
// inputs handed to the Controller in the daemon's order — the tick's tasks
// (converted, judged, submitted; ids echoed as taken or refused), then every
// queued mocap frame, contact reading and valve state, judged at the tick's
// time — Controller::tick, the Controller's rejections noted in the daemon's
// counters, and when the status is due. The daemon's ControlLoop feeds it from
// its LCM input queues; the in-process closed loop (closed_loop.hpp) from the
// plant's messages directly: one piece of code for both (SPEC 14).
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "daemon_counters.hpp"
#include "softarm/controller.hpp"
#include "softarm/task_command_t.hpp"
#include "status_message.hpp"
#include "task_conversion.hpp"
#include "wire_format.hpp"

namespace softarm::daemon {

class ControllerStep {
 public:
  ControllerStep(const ControllerConfig& config, DaemonCounters& counters);

  // One task message: converted (sizes, values), judged and submitted by the
  // Controller (stamp, limits); its id is echoed as taken or refused.
  void handleTask(const softarm::task_command_t& message, int64_t now_utime);

  // One tick at now_utime. Inputs: takeTask(task_command_t&) -> bool,
  // takeMocap() -> const MocapFrame*, takeContact() -> const ContactReading*,
  // takeValveState() -> const ValveStateFields* (nullptr / false when none is
  // left). allocations(): the thread's allocation count (task handling may
  // allocate; it is counted apart from the tick).
  template <class Inputs, class AllocationCount>
  const ValveCommand& tick(int64_t now_utime, Inputs& inputs, AllocationCount allocations) {
    const uint64_t before_tasks = allocations();
    while (inputs.takeTask(task_message_)) handleTask(task_message_, now_utime);
    task_allocations_ += allocations() - before_tasks;
    // Every input that arrived since the last tick, in order, judged at now.
    while (const MocapFrame* frame = inputs.takeMocap()) controller_.ingestMocap(*frame, now_utime);
    while (const ContactReading* reading = inputs.takeContact()) controller_.ingestContact(*reading, now_utime);
    while (const ValveStateFields* v = inputs.takeValveState()) {
      // Maps of the parsed fields: no copy, no allocation.
      const Eigen::Map<const Eigen::VectorXd> setpoints(v->setpoints.data(), v->num_chambers);
      const Eigen::Map<const Eigen::VectorXd> actual(v->actual.data(), v->num_chambers);
      controller_.ingestValveState(setpoints, actual, v->utime, now_utime);
    }
    const ValveCommand& command = controller_.tick(now_utime, nullptr, nullptr);
    noteControllerRejections();
    return command;
  }

  // The Controller's rejections since the last call, into the daemon's counters.
  void noteControllerRejections();

  // True once per status period on the Controller's clock (the first tick's status included).
  bool statusDue(int64_t now_utime);

  // utime of the newest mocap frame behind the estimate (0: none), for the command.
  int64_t mocapUtime() const;
  // The loop's figures for the status (timing: the loop's own statistics).
  LoopFigures figures(const TimingStats* timing, int64_t overruns) const;

  Controller& controller() { return controller_; }
  const Controller& controller() const { return controller_; }
  DaemonCounters& counters() { return counters_; }
  void addTaskAllocations(uint64_t k) { task_allocations_ += k; }
  uint64_t taskAllocations() const { return task_allocations_; }

 private:
  Controller controller_;
  int n_;
  DaemonCounters& counters_;
  int64_t status_period_us_;
  int64_t next_status_utime_ = 0;
  bool status_started_ = false;
  std::array<uint64_t, static_cast<size_t>(Input::kCount)> controller_rejections_seen_{};
  int64_t task_taken_id_ = -1;
  int64_t task_refused_id_ = -1;
  std::string task_refused_reason_;
  uint64_t task_allocations_ = 0;
  softarm::task_command_t task_message_;
  TaskRequest request_;
  TaskRejection rejection_;
};

}  // namespace softarm::daemon
