// The offline clock mode: the plant alone, driven by a pressure schedule.
// Shared by `softarm-plant --clock offline` (LCM log + CSV) and the Python
// `softarm.simulate` (numpy arrays), so both see the same run.
#pragma once

#include <csignal>
#include <cstdint>

#include "softarm/plant/plant.hpp"
#include "softarm/plant/pressure_schedule.hpp"

namespace softarm::plant {

// Receives the run's outputs in time order (sensor messages by publish time).
class OfflineSink {
 public:
  virtual ~OfflineSink() = default;
  // A schedule row applied at t_ns (the row as scripted; the plant clamps it).
  virtual void command(int64_t t_ns, int64_t row, const Eigen::VectorXd& pressures) = 0;
  virtual void mocap(const MocapSample& sample) = 0;
  virtual void contact(const ContactSample& sample) = 0;
  virtual void event(const ContactEvent& event) = 0;
  // Ground truth at t = 0 and at the end of every period (and at the end).
  virtual void state(int64_t period_index, const PlantTruth& truth) = 0;
};

// Runs `plant` (fresh, at t = 0) to duration_ns: rows with time <= 0 apply at
// the start, every later row exactly at its time. Returns false if *stop
// became non-zero (checked once per period), true when the duration was reached.
bool runOffline(Plant& plant, const PressureSchedule& schedule, int64_t duration_ns,
                OfflineSink& sink, const volatile std::sig_atomic_t* stop = nullptr);

}  // namespace softarm::plant
