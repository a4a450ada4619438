// softarm-valves' terminal profiles at the register level, over real TCP and
// real libmodbus against an in-process libmodbus server that records every
// request: which function code, which address, which words; the VTEM start-up
// and shut-down order and its timeouts; the link's classification of
// exceptions, slow answers and lost connections; reconnecting to a restarted
// server. The references are docs/VALVES.md's register maps, written out here.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <string>
#include <thread>

#include "festo_vtem_terminal.hpp"
#include "modbus_link.hpp"
#include "modbus_test_server.hpp"
#include "terminal.hpp"
#include "valve_limits.hpp"
#include "valves_config.hpp"

#include "test_util.hpp"

namespace softarm::valves {
namespace {

using softarm::test::ModbusTestServer;
using softarm::test::Request;
using namespace std::chrono_literals;

int64_t nowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

ValvesConfig loadText(const std::string& text) {
  const std::string path = softarm::testing::uniqueTempPath("valves_test.yaml");
  std::ofstream(path) << text;
  return loadValvesConfig(path);
}

std::string configText(const std::string& profile_section, int chambers = 4) {
  std::string valves;
  for (int j = 0; j < chambers; ++j) valves += (j ? ", " : "") + std::to_string(j);
  return "terminal:\n  host: 127.0.0.1\n  port: 1502\n" + profile_section + "chambers:\n  valves: [" + valves +
         "]\nlimits:\n  max_pressure: 150.0\n  slew_rate: 2000.0\n  vent_pressure: 50.0\n";
}

struct Fixture {
  ModbusTestServer server;
  ValvesConfig config;
  ModbusLink link;
  std::unique_ptr<Terminal> terminal;
  explicit Fixture(const std::string& profile_section, int chambers = 4)
      : config(loadText(configText(profile_section, chambers))),
        link("127.0.0.1", server.port(), 1, 0.5),
        terminal(makeTerminal(config.terminal, chambers, link)) {
    EXPECT_EQ(link.connect(), LinkResult::kOk);
  }
};

TEST(ValvesTerminal, FestoCpxWritesOneFc16AtOutputOffsetAndReadsThreeWordsPerValve) {
  Fixture f("  profile: festo_cpx\n");
  // Read-back map: valve k at 45392 + 3 + 3k: [actual, setpoint, diagnostic].
  for (int k = 0; k < 4; ++k) {
    f.server.setInput(45395 + 3 * k, static_cast<uint16_t>(1000 + k));
    f.server.setInput(45395 + 3 * k + 1, 7);
    f.server.setInput(45395 + 3 * k + 2, static_cast<uint16_t>(40 + k));
  }
  const uint16_t words[4] = {500, 600, 700, 800};
  ASSERT_EQ(f.terminal->write(words), LinkResult::kOk);
  ReadBack back;
  ASSERT_EQ(f.terminal->read(back), LinkResult::kOk);
  const std::vector<Request> r = f.server.requests();
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r[0].function, 16);
  EXPECT_EQ(r[0].address, 40003);
  EXPECT_EQ(r[0].values, (std::vector<uint16_t>{500, 600, 700, 800}));
  EXPECT_EQ(r[1].function, 4);
  EXPECT_EQ(r[1].address, 45395);
  EXPECT_EQ(r[1].count, 12);
  for (int k = 0; k < 4; ++k) {
    EXPECT_EQ(back.actual[static_cast<size_t>(k)], 1000 + k);
    EXPECT_EQ(back.diagnostics[static_cast<size_t>(k)], 40 + k);
  }
  EXPECT_EQ(back.status_word, 0);
}

TEST(ValvesTerminal, FestoCpxFc6AndHoldingReadsFollowTheirKeys) {
  Fixture f("  profile: festo_cpx\n  festo_cpx:\n    output_offset: 5\n    write_function: 6\n"
            "    input_offset: 0\n    read_function: 3\n", 2);
  const uint16_t words[2] = {11, 22};
  ASSERT_EQ(f.terminal->write(words), LinkResult::kOk);
  ReadBack back;
  ASSERT_EQ(f.terminal->read(back), LinkResult::kOk);
  const std::vector<Request> r = f.server.requests();
  ASSERT_EQ(r.size(), 3u);
  EXPECT_EQ(r[0].function, 6);
  EXPECT_EQ(r[0].address, 40006);
  EXPECT_EQ(r[0].values, std::vector<uint16_t>{11});
  EXPECT_EQ(r[1].function, 6);
  EXPECT_EQ(r[1].address, 40007);
  EXPECT_EQ(r[1].values, std::vector<uint16_t>{22});
  EXPECT_EQ(r[2].function, 3);
  EXPECT_EQ(r[2].address, 45392);
  EXPECT_EQ(r[2].count, 6);
}

TEST(ValvesTerminal, GenericStridesAndDiagnostics) {
  Fixture f("  profile: generic\n  generic:\n    write_function: 6\n    setpoint_address: 100\n"
            "    setpoint_stride: 4\n    read_function: 4\n    actual_address: 300\n    actual_stride: 2\n"
            "    diagnostic_offset: 1\n", 2);
  f.server.setInput(300, 1234);
  f.server.setInput(301, 9);
  f.server.setInput(302, 4321);
  f.server.setInput(303, 8);
  const uint16_t words[2] = {1, 2};
  ASSERT_EQ(f.terminal->write(words), LinkResult::kOk);
  ReadBack back;
  ASSERT_EQ(f.terminal->read(back), LinkResult::kOk);
  const std::vector<Request> r = f.server.requests();
  ASSERT_EQ(r.size(), 3u);
  EXPECT_EQ(r[0].address, 100);
  EXPECT_EQ(r[1].address, 104);
  EXPECT_EQ(r[2].function, 4);
  EXPECT_EQ(r[2].address, 300);
  EXPECT_EQ(r[2].count, 4);  // (2 - 1) * 2 + 1 + 1
  EXPECT_EQ(back.actual[0], 1234);
  EXPECT_EQ(back.actual[1], 4321);
  EXPECT_EQ(back.diagnostics[0], 9);
  EXPECT_EQ(back.diagnostics[1], 8);
}

// A VTEM slot as its manual describes it: mode 62 acknowledges; app 3 with
// control 3 starts (running after `start_reads` status reads); mode 61 ends.
void playVtem(ModbusTestServer& server, int slots, int start_reads, bool never_run = false) {
  auto reads = std::make_shared<int>(0);
  server.on_request = [=](const Request& r, modbus_mapping_t* map) {
    for (int s = 0; s < slots; ++s) {
      const uint16_t command = map->tab_registers[40001 + 3 * s];
      uint16_t& status = map->tab_input_registers[45392 + 3 * s];
      if (command == 62) status = 62;
      else if (command == 61) status = 61;
      else if (command == (3 | 3 << 6)) {
        if (r.function == 4 && ++*reads > start_reads && !never_run) status = 3 | 3 << 6;
        else if ((status & 0x3f) != 3) status = 3;  // app selected, not yet running
      }
    }
  };
}

TEST(ValvesTerminal, FestoVtemStartUpAcknowledgesThenStartsTheAppAndWaitsForRunning) {
  Fixture f("  profile: festo_vtem\n", 4);  // 4 valves: 2 slots
  playVtem(f.server, 2, 2);
  const uint16_t vent[4] = {500, 500, 500, 501};
  LinkResult result;
  f.terminal->beginStart(nowNs());
  Step step = Step::kPending;
  for (int i = 0; i < 50 && step == Step::kPending; ++i) step = f.terminal->stepStart(nowNs(), vent, &result);
  ASSERT_EQ(step, Step::kDone) << f.terminal->error();
  const std::vector<Request> r = f.server.requests();
  ASSERT_GE(r.size(), 4u);
  // 1: acknowledge in every slot, setpoints 0.
  EXPECT_EQ(r[0].function, 16);
  EXPECT_EQ(r[0].address, 40001);
  EXPECT_EQ(r[0].values, (std::vector<uint16_t>{62, 0, 0, 62, 0, 0}));
  // 2: status read until every slot reads mode 62.
  EXPECT_EQ(r[1].function, 4);
  EXPECT_EQ(r[1].address, 45392);
  EXPECT_EQ(r[1].count, 6);
  // 3: app 3 | control 3 << 6 = 195 with the vent setpoints.
  EXPECT_EQ(r[2].function, 16);
  EXPECT_EQ(r[2].values, (std::vector<uint16_t>{195, 500, 500, 195, 500, 501}));
  // then reads until running, and nothing else.
  for (size_t i = 3; i < r.size(); ++i) EXPECT_EQ(r[i].function, 4);
  EXPECT_EQ(r.size(), 3u + 3u);  // running at the third read after the start

  // The cycle: one FC16 of 195 + setpoints per slot, one read; actuals by slot.
  f.server.clearRequests();
  f.server.setInput(45393, 111);
  f.server.setInput(45394, 222);
  f.server.setInput(45396, 333);
  f.server.setInput(45397, 444);
  const uint16_t words[4] = {10, 20, 30, 40};
  ASSERT_EQ(f.terminal->write(words), LinkResult::kOk);
  ReadBack back;
  ASSERT_EQ(f.terminal->read(back), LinkResult::kOk);
  EXPECT_EQ(f.server.requests()[0].values, (std::vector<uint16_t>{195, 10, 20, 195, 30, 40}));
  EXPECT_EQ(back.actual[0], 111);
  EXPECT_EQ(back.actual[1], 222);
  EXPECT_EQ(back.actual[2], 333);
  EXPECT_EQ(back.actual[3], 444);
  EXPECT_EQ(back.diagnostics[3], 195);  // the slot's status word
  EXPECT_EQ(back.status_word, 195);

  // Shut-down: setpoints 0 with 195 for exhaust_time (0.5 s), then 61.
  f.server.clearRequests();
  const uint16_t zero[4] = {0, 0, 0, 0};
  const int64_t t0 = nowNs();
  f.terminal->beginStop(t0);
  step = Step::kPending;
  int64_t ended = 0;
  while (step == Step::kPending) {
    std::this_thread::sleep_for(20ms);
    step = f.terminal->stepStop(nowNs(), zero, &result);
    ended = nowNs();
  }
  ASSERT_EQ(step, Step::kDone);
  const std::vector<Request> s = f.server.requests();
  ASSERT_GE(s.size(), 2u);
  for (size_t i = 0; i + 1 < s.size(); ++i) EXPECT_EQ(s[i].values, (std::vector<uint16_t>{195, 0, 0, 195, 0, 0}));
  EXPECT_EQ(s.back().values, (std::vector<uint16_t>{61, 0, 0, 61, 0, 0}));
  EXPECT_GE(static_cast<double>(ended - t0) * 1e-9, 0.5);
}

// Steps a start-up every 5 ms until it is not pending (or 10 s).
Step runStart(Terminal& terminal, const uint16_t* vent, LinkResult* result) {
  terminal.beginStart(nowNs());
  Step step = Step::kPending;
  const auto t0 = std::chrono::steady_clock::now();
  while (step == Step::kPending && std::chrono::steady_clock::now() - t0 < 10s) {
    step = terminal.stepStart(nowNs(), vent, result);
    std::this_thread::sleep_for(5ms);
  }
  return step;
}

TEST(ValvesTerminal, FestoVtemStartTimeoutNamesTheSlotAndItsStatusWord) {
  Fixture f("  profile: festo_vtem\n  festo_vtem:\n    start_timeout: 0.2\n", 4);
  playVtem(f.server, 2, 0, /*never_run=*/true);
  const uint16_t vent[4] = {500, 500, 500, 500};
  LinkResult result;
  const Step step = runStart(*f.terminal, vent, &result);
  ASSERT_EQ(step, Step::kFailed);
  EXPECT_EQ(result, LinkResult::kOk);  // the terminal answered; it just never ran
  const std::string error = f.terminal->error();
  EXPECT_NE(error.find("slot 0"), std::string::npos) << error;
  EXPECT_NE(error.find("status word 3 "), std::string::npos) << error;
  EXPECT_NE(error.find("0.2 s"), std::string::npos) << error;
}

TEST(ValvesTerminal, FestoVtemAcknowledgeTimeout) {
  Fixture f("  profile: festo_vtem\n  festo_vtem:\n    acknowledge_timeout: 0.1\n", 2);
  // No state machine: the status word stays 0.
  const uint16_t vent[2] = {500, 500};
  LinkResult result;
  const Step step = runStart(*f.terminal, vent, &result);
  ASSERT_EQ(step, Step::kFailed);
  EXPECT_NE(std::string(f.terminal->error()).find("acknowledge"), std::string::npos) << f.terminal->error();
  for (const Request& r : f.server.requests()) EXPECT_NE(r.values.empty() ? 0 : r.values[0], 195);
}

TEST(ValvesLink, ExceptionsAndSlowAnswersAreClassifiedAndTheLinkRecovers) {
  ModbusTestServer server;
  ModbusLink link("127.0.0.1", server.port(), 1, 0.05);
  ASSERT_EQ(link.connect(), LinkResult::kOk);
  uint16_t words[4] = {1, 2, 3, 4};
  server.setException(4);
  EXPECT_EQ(link.write(16, 40003, 4, words), LinkResult::kException);
  EXPECT_EQ(link.lastExceptionCode(), 4);
  EXPECT_TRUE(link.connected());
  server.setException(0);
  server.setDelay(200ms);
  EXPECT_EQ(link.read(4, 45395, 4, words), LinkResult::kTimeout);
  EXPECT_TRUE(link.connected());
  server.setDelay(0ms);
  std::this_thread::sleep_for(300ms);  // the late answer arrives and is flushed before the next request
  server.setInput(45395, 77);
  EXPECT_EQ(link.read(4, 45395, 4, words), LinkResult::kOk);
  EXPECT_EQ(words[0], 77);
}

TEST(ValvesLink, LostConnectionThenReconnectToARestartedServer) {
  auto server = std::make_unique<ModbusTestServer>();
  const int port = server->port();
  ModbusLink link("127.0.0.1", port, 1, 0.2);
  ASSERT_EQ(link.connect(), LinkResult::kOk);
  uint16_t words[2] = {5, 6};
  server->dropNext();
  EXPECT_EQ(link.write(16, 40003, 2, words), LinkResult::kDisconnected);
  EXPECT_FALSE(link.connected());
  server.reset();
  EXPECT_EQ(link.connect(), LinkResult::kDisconnected);  // nobody listens
  server = std::make_unique<ModbusTestServer>(port);
  ASSERT_EQ(link.connect(), LinkResult::kOk);
  EXPECT_EQ(link.write(16, 40003, 2, words), LinkResult::kOk);
  EXPECT_EQ(server->holding(40004), 6);
}

TEST(ValvesLimits, ScalingClampSlewAndVent) {
  ValvesConfig c = loadText(
      "terminal:\n  host: 127.0.0.1\n  rate: 100\n  scale: 10\n  festo_cpx:\n    range: [0, 120]\n"
      "chambers:\n  valves: [1, 0]\nlimits:\n  max_pressure: [150, 100]\n  slew_rate: 1000\n"
      "  vent_pressure: 50\n");
  ValveLimits limits(c);
  EXPECT_EQ(limits.toWord(123.44), 1234);  // kPa -> mbar, rounded
  EXPECT_EQ(limits.toWord(123.46), 1235);
  EXPECT_DOUBLE_EQ(limits.fromWord(1234), 123.4);
  double sp[2];
  uint8_t lim[2];
  // From the vent (50): at most 1000 kPa/s / 100 Hz = 10 kPa per cycle.
  const double want[2] = {55.0, 200.0};
  limits.applyCommand(want, sp, lim);
  EXPECT_DOUBLE_EQ(sp[0], 55.0);
  EXPECT_EQ(lim[0], 0);
  EXPECT_DOUBLE_EQ(sp[1], 60.0);
  EXPECT_EQ(lim[1], 1);
  for (int i = 0; i < 20; ++i) limits.applyCommand(want, sp, lim);
  EXPECT_DOUBLE_EQ(sp[1], 100.0);  // chamber 1's own max_pressure
  const double high[2] = {149.0, 0.0};
  for (int i = 0; i < 20; ++i) limits.applyCommand(high, sp, lim);
  EXPECT_DOUBLE_EQ(sp[0], 120.0);  // the terminal's range
  EXPECT_EQ(lim[0], 1);
  limits.applySafe(50.0, sp, lim);  // vent at once, no slew
  EXPECT_DOUBLE_EQ(sp[0], 50.0);
  EXPECT_DOUBLE_EQ(sp[1], 50.0);
}

}  // namespace
}  // namespace softarm::valves
