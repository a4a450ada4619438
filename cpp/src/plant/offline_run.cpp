#include "softarm/plant/offline_run.hpp"

#include <algorithm>
#include <stdexcept>

namespace softarm::plant {
namespace {

// Every output published up to t_ns, merged by publish time (mocap first on a tie).
void drain(Plant& plant, int64_t t_ns, OfflineSink& sink, MocapSample& mocap) {
  ContactSample contact;
  ContactEvent event;
  while (plant.popEvent(event)) sink.event(event);
  for (;;) {
    const int64_t m = plant.nextMocapPublishNs(), c = plant.nextContactPublishNs();
    if (m > t_ns && c > t_ns) break;
    if (m <= c) {
      plant.popMocap(t_ns, mocap);
      sink.mocap(mocap);
    } else {
      plant.popContact(t_ns, contact);
      sink.contact(contact);
    }
  }
}

}  // namespace

bool runOffline(Plant& plant, const PressureSchedule& schedule, int64_t duration_ns,
                OfflineSink& sink, const volatile std::sig_atomic_t* stop) {
  if (plant.nowNs() != 0) throw std::invalid_argument("runOffline: the plant must be at t = 0");
  if (duration_ns < 0) throw std::invalid_argument("runOffline: negative duration");
  MocapSample mocap;
  plant.prepare(mocap);
  const int rows = schedule.rows();
  int row = 0;
  auto apply = [&](int r) {
    const Eigen::VectorXd p = schedule.pressures.row(r).transpose();
    plant.setCommand(p);
    sink.command(plant.nowNs(), r, p);
  };
  for (; row < rows && schedule.times_ns[static_cast<size_t>(row)] <= 0; ++row) apply(row);
  drain(plant, 0, sink, mocap);
  sink.state(0, plant.truth());
  if (duration_ns == 0) return true;
  const int64_t period = plant.periodNs();
  for (int64_t k = 1;; ++k) {
    const int64_t t_end = std::min(k * period, duration_ns);
    for (; row < rows && schedule.times_ns[static_cast<size_t>(row)] <= t_end; ++row) {
      const int64_t t_row = schedule.times_ns[static_cast<size_t>(row)];
      plant.advanceTo(t_row);
      drain(plant, t_row, sink, mocap);
      apply(row);
    }
    plant.advanceTo(t_end);
    drain(plant, t_end, sink, mocap);
    sink.state(k, plant.truth());
    if (t_end >= duration_ns) return true;
    if (stop != nullptr && *stop != 0) return false;
  }
}

}  // namespace softarm::plant
