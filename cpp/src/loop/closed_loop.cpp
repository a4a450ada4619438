#include "closed_loop.hpp"

#include <chrono>
#include <cmath>
#include <cstring>
#include <memory>
#include <stdexcept>

#include "command_message.hpp"
#include "controller_step.hpp"
#include "daemon_counters.hpp"
#include "drop_oldest_queue.hpp"
#include "event_log.hpp"
#include "message_out.hpp"
#include "sensor_conversion.hpp"
#include "sim_lockstep.hpp"
#include "softarm/contact_sensor_t.hpp"
#include "softarm/controller_config.hpp"
#include "softarm/mocap_frame_t.hpp"
#include "softarm/plant/plant_config.hpp"
#include "softarm/sim_clock_t.hpp"
#include "status_message.hpp"
#include "timing_stats.hpp"
#include "wire_format.hpp"

namespace softarm::loop {
namespace {

using daemon::DaemonCounter;
using plant_app::Channel;

// The daemon's side of the messages the plant publishes: the queues of its
// input channels (apps/controller/input_channels.hpp), by the same rule
// (drop_oldest_queue.hpp: up to kSensorQueue mocap frames and contact readings
// per period, the oldest dropped beyond that and counted as superseded),
// decoded as the daemon decodes them. The plant's messages are well-formed by
// construction: there is no layout to check.
class Inputs {
 public:
  explicit Inputs(daemon::DaemonCounters& counters) : counters_(counters) {
    for (std::vector<uint8_t>& slot : mocap_.slots()) slot.reserve(daemon::kMaxMocapFrameBytes);
    mocap_message_.bodies.reserve(static_cast<size_t>(daemon::kMaxMocapBodies));
    frame_.bodies.reserve(static_cast<size_t>(daemon::kMaxMocapBodies));
  }

  void mocap(const uint8_t* data, int size) {
    bool dropped = false;
    mocap_.pushSlot(dropped).assign(data, data + size);
    if (dropped) counters_.add(DaemonCounter::kMocapSuperseded);
  }
  void contact(const uint8_t* data, int size) {
    softarm::contact_sensor_t msg;
    if (msg.decode(data, 0, size) != size) throw std::runtime_error("closed loop: a contact message does not decode");
    bool dropped = false;
    contact_.pushSlot(dropped) = msg;
    if (dropped) counters_.add(DaemonCounter::kContactSuperseded);
  }

  bool takeTask(softarm::task_command_t&) { return false; }  // a sim run's tasks ride in the clock
  const MocapFrame* takeMocap() {
    const std::vector<uint8_t>* bytes = mocap_.take();
    if (bytes == nullptr) return nullptr;
    if (mocap_message_.decode(bytes->data(), 0, static_cast<int>(bytes->size())) != static_cast<int>(bytes->size())) {
      throw std::runtime_error("closed loop: a mocap message does not decode");
    }
    daemon::toMocapFrame(mocap_message_, frame_);
    return &frame_;
  }
  const ContactReading* takeContact() {
    const softarm::contact_sensor_t* reading = contact_.take();
    if (reading == nullptr) return nullptr;
    daemon::toContactReading(*reading, reading_);
    return &reading_;
  }
  const daemon::ValveStateFields* takeValveState() { return nullptr; }  // no valve bridge in a sim run

 private:
  daemon::DaemonCounters& counters_;
  DropOldestQueue<std::vector<uint8_t>, kSensorQueue> mocap_;
  DropOldestQueue<softarm::contact_sensor_t, kSensorQueue> contact_;
  softarm::mocap_frame_t mocap_message_;
  MocapFrame frame_;
  ContactReading reading_;
};

// Where the plant's messages go in-process: the log (and memory), and the
// daemon's inputs; the clock is kept for the daemon's tick.
class LoopOut : public plant_app::MessageOut {
 public:
  LoopOut(const std::string& prefix, const ClosedLoopOptions& options, Inputs& inputs, ClosedLoopResult& result)
      : MessageOut(prefix), status_channel_(prefix + "STATUS"), inputs_(inputs), result_(result),
        keep_(options.keep_events) {
    if (!options.log_path.empty()) {
      log_ = std::make_unique<plant_app::EventLogWriter>(options.log_path);
    }
  }

  void logStatus(int64_t utime, const uint8_t* data, int size) { record(status_channel_, utime, data, size); }
  const std::vector<uint8_t>& clock() const { return clock_; }

 protected:
  void deliver(Channel c, const uint8_t* data, int size, int64_t log_utime, bool publish, bool log) override {
    if (log) record(channel(c), log_utime, data, size);
    if (!publish) return;
    switch (c) {
      case Channel::kMocap: inputs_.mocap(data, size); break;
      case Channel::kContact: inputs_.contact(data, size); break;
      case Channel::kSimClock: clock_.assign(data, data + size); break;
      default: break;  // the ground truth and the rest: for the log only
    }
  }

 private:
  void record(const std::string& name, int64_t utime, const uint8_t* data, int size) {
    if (log_) log_->write(name, utime, data, size);
    if (keep_) result_.events.push_back(LoggedEvent{name, utime, std::vector<uint8_t>(data, data + size)});
  }

  std::string status_channel_;
  Inputs& inputs_;
  ClosedLoopResult& result_;
  bool keep_;
  std::unique_ptr<plant_app::EventLogWriter> log_;
  std::vector<uint8_t> clock_;
};

std::vector<plant_app::ScheduledTask> schedule(const std::vector<TaskEvent>& events, int64_t period_ns) {
  std::vector<plant_app::ScheduledTask> tasks;
  for (size_t i = 0; i < events.size(); ++i) {
    plant_app::ScheduledTask t;
    const int size = static_cast<int>(events[i].message.size());
    if (events[i].utime < 0 || t.message.decode(events[i].message.data(), 0, size) != size) {
      throw std::invalid_argument("tasks[" + std::to_string(i) + "] is not a task_command_t at a time >= 0");
    }
    t.tick = plant_app::taskTick(events[i].utime, period_ns);
    if (!tasks.empty() && t.tick < tasks.back().tick) {
      throw std::invalid_argument("tasks[" + std::to_string(i) + "] is earlier than the one before it");
    }
    tasks.push_back(std::move(t));
  }
  return tasks;
}

}  // namespace

ClosedLoopResult runClosedLoop(const ClosedLoopOptions& options) {
  const ControllerConfig controller_config = loadControllerConfig(options.controller_config);
  const plant::PlantConfig plant_config = plant::loadPlantConfig(options.plant_config);
  plant::Plant plant(plant_config, options.seed);
  const std::vector<plant_app::ScheduledTask> tasks = schedule(options.tasks, std::llround(plant_config.period * 1e9));
  const int64_t duration_ns = std::llround(options.duration * 1e9);
  const int n = plant.n();

  ClosedLoopResult result;
  daemon::DaemonCounters counters;
  daemon::ControllerStep step(controller_config, counters);
  if (step.controller().model().n() != n) {  // softarm-plant --expect-segments
    throw std::invalid_argument(options.plant_config + ": robot.segments: is " + std::to_string(n) +
                                " but the controller's config has " +
                                std::to_string(step.controller().model().n()) + " segments");
  }
  if (std::llround(1e6 / controller_config.rate) * 1000 != plant.periodNs()) {
    throw std::invalid_argument(options.controller_config + ": controller.rate: one period is not the plant's "
                                "plant.period (the lockstep ticks both at once)");
  }
  const daemon::CounterTable table(false);  // no allocation probe in-process (nor in a harness run)
  daemon::StatusMessage status(n, table);
  daemon::CommandMessage command(n, controller_config.actuation.p_bias);
  const auto timing = std::make_unique<daemon::TimingStats>();  // wall-time figures: none in-process
  Inputs inputs(counters);
  LoopOut out(plant_config.lcm.channel_prefix, options, inputs, result);
  plant_app::SimLockstep lockstep(plant, out, tasks);
  plant_app::ValveListener listener(n);
  softarm::sim_clock_t clock;
  softarm::valve_command_t received;
  const auto no_probe = [] { return uint64_t{0}; };

  const auto publishStatus = [&] {
    if (!status.encode(step.controller(), step.figures(timing.get(), 0), counters)) {
      throw std::runtime_error("closed loop: the status does not encode");
    }
    out.logStatus(step.controller().status().utime, status.data(), status.size());
  };

  const auto wall_start = std::chrono::steady_clock::now();
  const int64_t period = plant.periodNs();
  lockstep.start();
  int64_t k = 0;
  for (;; ++k) {
    if (duration_ns >= 0 && k * period >= duration_ns) break;
    // The plant: the clock of tick k. The daemon (ControlLoop::onClock): the
    // lockstep's next clock, its tasks decoded and taken before the tick.
    const softarm::sim_clock_t& sent = lockstep.clock(k);
    const int64_t utime = sent.utime;
    counters.add(DaemonCounter::kSimClockAccepted);
    if (sent.num_tasks > 0) {
      const std::vector<uint8_t>& bytes = out.clock();
      const int size = static_cast<int>(bytes.size());
      if (clock.decode(bytes.data(), 0, size) != size) throw std::runtime_error("closed loop: a clock does not decode");
      for (const softarm::task_command_t& t : clock.tasks) step.handleTask(t, utime);
    }
    // The daemon's tick (ControlLoop::tick) and its command.
    const ValveCommand& c = step.tick(utime, inputs, no_probe);
    command.set(c, k, step.mocapUtime());
    if (!command.encode()) throw std::runtime_error("closed loop: the valve command does not encode");
    if (step.statusDue(utime)) publishStatus();
    // The plant takes the command as from the wire.
    if (received.decode(command.data(), 0, command.size()) != command.size()) {
      throw std::runtime_error("closed loop: the valve command does not decode");
    }
    listener.expect(k);
    listener.take(received);
    lockstep.apply(listener, k);
    lockstep.finish(k);
  }
  publishStatus();  // the daemon's last status, at its shutdown
  result.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  result.ticks = k;
  result.sim_seconds = static_cast<double>(plant.nowNs()) * 1e-9;
  result.non_finite_commands = listener.nonFinite();
  result.plant = plant.stats();
  return result;
}

}  // namespace softarm::loop
