// SOFTARM_TASK → softarm::Task: the message's sizes, values and modes checked
// against the arm (n segments, 2n chambers) before the Controller sees them.
//
// Sizes: num_segments is 0 or n, num_chambers 0 or 2n; CURVATURE with a
// constant or sampled reference needs num_segments = n (sampled: at least one
// sample), PRESSURE needs num_chambers = 2n. Every double of the message must be
// finite, used by the mode or not (a NaN anywhere means a broken sender).
// IMPEDANCE: x_approach = x_target = (0, 0) means "the config's x0 and
// x_target" (the base point is no contact target); an empty surface name the
// config's default surface. The Controller then applies its own checks
// (limits, reach, the surface name) with its own reasons.
//
// Task handling is an operator event: building a reference allocates (the
// Controller copies it too). It runs outside the allocation-free tick.
#pragma once

#include <string>

#include "daemon_counters.hpp"
#include "softarm/controller.hpp"
#include "softarm/task_command_t.hpp"

namespace softarm::daemon {

struct TaskRequest {
  bool reset_fault = false;  // MODE_RESET_FAULT: Controller::resetFault, not submitTask
  Task task;
};

struct TaskRejection {
  DaemonCounter counter = DaemonCounter::kTaskInvalid;
  std::string reason;
};

// True and `out` filled when the message is a well-formed task for n
// segments; false with the counter and reason otherwise.
bool convertTask(const softarm::task_command_t& msg, int n, TaskRequest& out, TaskRejection& why);

}  // namespace softarm::daemon
