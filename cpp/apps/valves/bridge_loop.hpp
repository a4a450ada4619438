// The bridge's fixed-rate cycle (SPEC 11): clock_nanosleep on absolute
// CLOCK_MONOTONIC deadlines at terminal.rate (missed deadlines are skipped and
// counted, never caught up in a burst). Each cycle: take what LCM has
// (commands, e-stops), decide the setpoints (command / vent / e-stop vent),
// apply the bridge's limits, then with the terminal: connect (capped
// exponential back-off after a loss), step its start-up, or write the
// setpoints and read the actuals back; publish SOFTARM_VALVE_STATE. The LCM
// side is served every cycle whatever the terminal does.
//
// On stop: one cycle of vent, then the profile's shut-down sequence, cycle by
// cycle (setpoints 0, VTEM: exhaust_time, end mode).
#pragma once

#include <lcm/lcm.h>

#include <csignal>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <vector>

#include "bridge_counters.hpp"
#include "command_gate.hpp"
#include "common/allocation_probe.hpp"
#include "common/lcm_bus.hpp"
#include "common/sd_notify.hpp"
#include "modbus_link.hpp"
#include "terminal.hpp"
#include "valve_limits.hpp"
#include "valve_state_publisher.hpp"
#include "valves_config.hpp"

namespace softarm::valves {

// The terminal refused its first start-up (exit 1, the message names the slot).
class StartupError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class BridgeLoop {
 public:
  BridgeLoop(const ValvesConfig& config, apps::LcmBus& bus, apps::SdNotifier& notifier);
  ~BridgeLoop();

  // Publishes startup_message on <prefix>VALVES_STARTUP (valves_startup_t,
  // which also warms LCM up), then runs until *stop; throws StartupError if
  // the terminal's first start-up fails.
  void run(const volatile std::sig_atomic_t* stop, const std::vector<uint8_t>& startup_message);
  // Vent, then the profile's shut-down sequence (bounded by its own times).
  void shutdown();

  const BridgeCounters& counters() const { return counters_; }

 private:
  enum class Connection : int8_t { kConnecting = 0, kStarting = 1, kRunning = 2, kReconnecting = 3, kStopping = 4 };

  static void onCommand(const lcm_recv_buf_t* rbuf, const char* channel, void* self);
  static void onEstop(const lcm_recv_buf_t* rbuf, const char* channel, void* self);

  void cycle(int64_t now_ns);
  void exchange(int64_t now_ns);
  void lost(int64_t now_ns, LinkResult why);
  void countFailure(LinkResult r, Counter kind);
  void publish(Source source);
  void sleepUntil(int64_t deadline_ns, const volatile std::sig_atomic_t* stop);
  void watchdog(int64_t now_ns);

  const ValvesConfig& config_;
  apps::LcmBus& bus_;
  apps::SdNotifier& notifier_;
  apps::AllocationProbe probe_;
  BridgeCounters counters_;
  CommandGate gate_;
  ValveLimits limits_;
  ModbusLink link_;
  std::unique_ptr<Terminal> terminal_;
  ValveStatePublisher publisher_;
  lcm_subscription_t* command_subscription_ = nullptr;
  lcm_subscription_t* estop_subscription_ = nullptr;

  const int n_;
  const int64_t period_ns_;
  Connection connection_ = Connection::kConnecting;
  bool started_once_ = false;
  int64_t next_attempt_ns_ = 0;
  int64_t backoff_ns_;
  int64_t next_watchdog_ns_ = 0;
  uint64_t allocations_base_ = 0;

  std::vector<double> setpoints_, actual_;
  std::vector<uint8_t> limited_;
  std::vector<uint16_t> words_, vent_words_, zero_words_;
  ReadBack back_;
};

}  // namespace softarm::valves
