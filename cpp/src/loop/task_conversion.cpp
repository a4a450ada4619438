#include "task_conversion.hpp"

#include <cmath>
#include <memory>

#include "softarm/model.hpp"

namespace softarm::daemon {
namespace {

using softarm::task_command_t;

bool reject(TaskRejection& why, DaemonCounter counter, std::string reason) {
  why.counter = counter;
  why.reason = std::move(reason);
  return false;
}

bool allFinite(const double* v, size_t count) {
  for (size_t i = 0; i < count; ++i) {
    if (!std::isfinite(v[i])) return false;
  }
  return true;
}

bool messageFinite(const task_command_t& m) {
  if (!allFinite(m.q_constant.data(), static_cast<size_t>(m.num_segments))) return false;
  const double scalars[] = {m.cosine_offset, m.cosine_amplitude, m.cosine_period};
  if (!allFinite(scalars, 3)) return false;
  if (!allFinite(m.sample_times.data(), static_cast<size_t>(m.num_samples))) return false;
  for (int k = 0; k < m.num_samples; ++k) {
    if (!allFinite(m.sample_values[static_cast<size_t>(k)].data(), static_cast<size_t>(m.num_segments))) {
      return false;
    }
  }
  if (!allFinite(m.x_approach, 2) || !allFinite(m.x_target, 2)) return false;
  return allFinite(m.pressures.data(), static_cast<size_t>(m.num_chambers));
}

Eigen::VectorXd vectorOf(const std::vector<double>& v, int count) {
  return Eigen::Map<const Eigen::VectorXd>(v.data(), count);
}

bool buildReference(const task_command_t& m, int n, Task& task, TaskRejection& why) {
  try {
    switch (m.reference) {
      case task_command_t::REFERENCE_CONSTANT:
        if (m.num_segments != n) {
          return reject(why, DaemonCounter::kTaskWrongSize,
                        "task: CURVATURE with a constant reference needs num_segments = " +
                            std::to_string(n) + ", got " + std::to_string(m.num_segments));
        }
        task.reference = std::make_shared<CurvatureReference>(
            CurvatureReference::constant(vectorOf(m.q_constant, n)));
        return true;
      case task_command_t::REFERENCE_COSINE:
        task.reference = std::make_shared<CurvatureReference>(
            CurvatureReference::cosine(n, m.cosine_offset, m.cosine_amplitude, m.cosine_period));
        return true;
      case task_command_t::REFERENCE_SAMPLED: {
        if (m.num_segments != n || m.num_samples < 1) {
          return reject(why, DaemonCounter::kTaskWrongSize,
                        "task: CURVATURE with a sampled reference needs num_segments = " +
                            std::to_string(n) + " and num_samples >= 1, got " +
                            std::to_string(m.num_segments) + " and " + std::to_string(m.num_samples));
        }
        Eigen::MatrixXd values(m.num_samples, n);
        for (int k = 0; k < m.num_samples; ++k) {
          for (int i = 0; i < n; ++i) {
            values(k, i) = m.sample_values[static_cast<size_t>(k)][static_cast<size_t>(i)];
          }
        }
        task.reference = std::make_shared<CurvatureReference>(
            CurvatureReference::sampled(vectorOf(m.sample_times, m.num_samples), values));
        return true;
      }
      default:
        return reject(why, DaemonCounter::kTaskUnknownReference,
                      "task: unknown reference kind " + std::to_string(m.reference));
    }
  } catch (const InvalidParameter& e) {
    return reject(why, DaemonCounter::kTaskInvalid, std::string("task: reference ") + e.what());
  }
}

}  // namespace

bool convertTask(const task_command_t& m, int n, TaskRequest& out, TaskRejection& why) {
  out = TaskRequest{};
  if (m.num_segments != 0 && m.num_segments != n) {
    return reject(why, DaemonCounter::kTaskWrongSize,
                  "task: num_segments must be 0 or " + std::to_string(n) + ", got " +
                      std::to_string(m.num_segments));
  }
  if (m.num_chambers != 0 && m.num_chambers != 2 * n) {
    return reject(why, DaemonCounter::kTaskWrongSize,
                  "task: num_chambers must be 0 or " + std::to_string(2 * n) + ", got " +
                      std::to_string(m.num_chambers));
  }
  if (!messageFinite(m)) return reject(why, DaemonCounter::kTaskNonFinite, "task: non-finite value");

  Task& task = out.task;
  switch (m.mode) {
    case task_command_t::MODE_IDLE:
      task.mode = TaskMode::kIdle;
      return true;
    case task_command_t::MODE_HOLD:
      task.mode = TaskMode::kHold;
      return true;
    case task_command_t::MODE_RESET_FAULT:
      out.reset_fault = true;
      return true;
    case task_command_t::MODE_CURVATURE:
      task.mode = TaskMode::kCurvature;
      task.use_integral = m.use_integral;
      return buildReference(m, n, task, why);
    case task_command_t::MODE_IMPEDANCE:
      task.mode = TaskMode::kImpedance;
      task.use_integral = m.use_integral;
      task.surface = m.surface;
      task.x_approach = {m.x_approach[0], m.x_approach[1]};
      task.x_target = {m.x_target[0], m.x_target[1]};
      task.has_targets = !(task.x_approach.isZero(0.0) && task.x_target.isZero(0.0));
      return true;
    case task_command_t::MODE_PRESSURE:
      if (m.num_chambers != 2 * n) {
        return reject(why, DaemonCounter::kTaskWrongSize,
                      "task: PRESSURE needs num_chambers = " + std::to_string(2 * n) + ", got " +
                          std::to_string(m.num_chambers));
      }
      task.mode = TaskMode::kPressure;
      task.pressures = vectorOf(m.pressures, 2 * n);
      return true;
    default:
      return reject(why, DaemonCounter::kTaskUnknownMode, "task: unknown mode " + std::to_string(m.mode));
  }
}

}  // namespace softarm::daemon
