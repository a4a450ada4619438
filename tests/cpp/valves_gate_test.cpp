// softarm-valves' command gate: what a valve_command_t / estop_t must be to
// count, against messages encoded by the generated LCM types (the daemon's and
// `softarm estop`'s encoder), and the timeout and e-stop rules of SPEC 11.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <vector>

#include "command_gate.hpp"
#include "softarm/estop_t.hpp"
#include "softarm/valve_command_t.hpp"

#include "test_util.hpp"

namespace softarm::valves {
namespace {

constexpr int64_t kMs = 1000000;

ValvesConfig config() {
  const std::string path = softarm::testing::uniqueTempPath("valves_gate_test.yaml");
  std::ofstream(path) << "terminal:\n  host: 127.0.0.1\nchambers:\n  valves: [0, 1]\n"
                         "limits:\n  max_pressure: [150, 90]\n  slew_rate: 100\n  vent_pressure: 50\n"
                         "safety:\n  command_timeout: 0.1\n";
  return loadValvesConfig(path);
}

std::vector<uint8_t> encodeCommand(std::vector<double> p, int64_t seq = 7) {
  softarm::valve_command_t m;
  m.utime = 1234;
  m.seq = seq;
  m.mode = softarm::valve_command_t::MODE_CONTROL;
  m.num_chambers = static_cast<int32_t>(p.size());
  m.pressures = std::move(p);
  m.mocap_utime = 0;
  std::vector<uint8_t> b(static_cast<size_t>(m.getEncodedSize()));
  m.encode(b.data(), 0, static_cast<int>(b.size()));
  return b;
}

std::vector<uint8_t> encodeEstop(int8_t action) {
  softarm::estop_t m;
  m.utime = 1;
  m.action = action;
  m.source = "test";
  std::vector<uint8_t> b(static_cast<size_t>(m.getEncodedSize()));
  m.encode(b.data(), 0, static_cast<int>(b.size()));
  return b;
}

TEST(ValvesGate, ValidatesSizeFinitenessAndEachChambersRange) {
  const ValvesConfig c = config();
  BridgeCounters k;
  CommandGate gate(c, k);
  EXPECT_EQ(gate.decide(0), Source::kVentStartup);
  const auto send = [&](std::vector<double> p) {
    const auto b = encodeCommand(std::move(p));
    gate.onCommand(b.data(), b.size(), 0);
  };
  send({10.0});
  send({10.0, 10.0, 10.0});
  send({10.0, std::nan("")});
  send({std::numeric_limits<double>::infinity(), 10.0});
  send({10.0, 91.0});  // chamber 1's max is 90
  send({-0.5, 10.0});
  const std::vector<uint8_t> garbage(30, 0);
  gate.onCommand(garbage.data(), garbage.size(), 0);
  auto truncated = encodeCommand({10.0, 10.0});
  truncated.pop_back();
  gate.onCommand(truncated.data(), truncated.size(), 0);
  EXPECT_EQ(k.get(Counter::kRejectedSize), 2);
  EXPECT_EQ(k.get(Counter::kRejectedNonfinite), 2);
  EXPECT_EQ(k.get(Counter::kRejectedRange), 2);
  EXPECT_EQ(k.get(Counter::kRejectedMalformed), 2);
  EXPECT_EQ(k.get(Counter::kCommandsApplied), 0);
  EXPECT_EQ(gate.decide(0), Source::kVentStartup);
  send({150.0, 90.0});
  EXPECT_EQ(k.get(Counter::kCommandsApplied), 1);
  EXPECT_EQ(gate.decide(0), Source::kCommand);
  EXPECT_EQ(gate.seq(), 7);
  EXPECT_EQ(gate.requested()[0], 150.0);
  EXPECT_EQ(gate.requested()[1], 90.0);
  EXPECT_EQ(k.get(Counter::kCommandsReceived), 9);
}

TEST(ValvesGate, TimeoutVentsAndIsCountedOnce) {
  const ValvesConfig c = config();
  BridgeCounters k;
  CommandGate gate(c, k);
  const auto b = encodeCommand({60.0, 60.0});
  gate.onCommand(b.data(), b.size(), 1000 * kMs);
  EXPECT_EQ(gate.decide(1000 * kMs + 99 * kMs), Source::kCommand);
  EXPECT_EQ(gate.decide(1000 * kMs + 100 * kMs), Source::kVentTimeout);
  EXPECT_EQ(gate.decide(1000 * kMs + 200 * kMs), Source::kVentTimeout);
  EXPECT_EQ(k.get(Counter::kCommandTimeouts), 1);
  gate.onCommand(b.data(), b.size(), 1300 * kMs);
  EXPECT_EQ(gate.decide(1300 * kMs), Source::kCommand);
}

TEST(ValvesGate, EstopLatchesUntilResetAndDropsTheCommandInForce) {
  const ValvesConfig c = config();
  BridgeCounters k;
  CommandGate gate(c, k);
  const auto cmd = encodeCommand({60.0, 60.0});
  gate.onCommand(cmd.data(), cmd.size(), 0);
  const auto stop = encodeEstop(softarm::estop_t::ACTION_STOP);
  gate.onEstop(stop.data(), stop.size());
  EXPECT_EQ(gate.decide(0), Source::kVentEstop);
  gate.onCommand(cmd.data(), cmd.size(), 0);
  EXPECT_EQ(k.get(Counter::kIgnoredEstop), 1);
  EXPECT_EQ(gate.decide(0), Source::kVentEstop);
  const auto reset = encodeEstop(softarm::estop_t::ACTION_RESET);
  gate.onEstop(reset.data(), reset.size());
  EXPECT_FALSE(gate.estopLatched());
  EXPECT_NE(gate.decide(0), Source::kCommand);  // the old command does not resume
  gate.onCommand(cmd.data(), cmd.size(), 0);
  EXPECT_EQ(gate.decide(0), Source::kCommand);
  EXPECT_EQ(k.get(Counter::kEstops), 1);
  EXPECT_EQ(k.get(Counter::kEstopResets), 1);
}

}  // namespace
}  // namespace softarm::valves
