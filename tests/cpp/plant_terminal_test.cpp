// The plant coupled to a valve terminal (plant.valves.input: terminal): the
// terminal's outlet pressures are the chamber pressures as given — no lag of
// the plant's own, no clamp — through the tubing map, held between messages;
// malformed messages change nothing. The config keys and their errors.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "softarm/plant/plant.hpp"
#include "softarm/plant/plant_config.hpp"

namespace {

using softarm::plant::Plant;
using softarm::plant::PlantConfig;
using softarm::plant::TerminalRejection;

std::string config(const std::string& valves) {
  return "robot: {segments: 2, lengths: 0.1, masses: 0.05, stiffness: 0.4, damping: 0.03, "
         "actuator_gain: 0.004}\n"
         "plant:\n  period: 0.001\n  mocap: {dropout: 0.0}\n"
         "  valves: " + valves + "\n";
}

PlantConfig parse(const std::string& text) { return softarm::plant::parsePlantConfigText(text, "t.yaml"); }

std::string errorOf(const std::string& valves) {
  try {
    parse(config(valves));
  } catch (const softarm::ConfigError& e) {
    return e.key();
  }
  return "(no error)";
}

TEST(PlantTerminalConfig, DefaultsAreTodaysCommandInput) {
  const PlantConfig c = parse(config("{}"));
  EXPECT_EQ(c.valves.input, softarm::plant::ValveInput::kCommand);
  EXPECT_EQ(c.valves.terminal_channel, "TERMINAL_PRESSURES");
  EXPECT_EQ(c.valves.tubing, (std::vector<int>{0, 1, 2, 3}));
  const PlantConfig t = parse(config("{input: terminal, terminal_channel: TP2, tubing: [7, 0, 3, 2]}"));
  EXPECT_EQ(t.valves.input, softarm::plant::ValveInput::kTerminal);
  EXPECT_EQ(t.valves.terminal_channel, "TP2");
  EXPECT_EQ(t.valves.tubing, (std::vector<int>{7, 0, 3, 2}));
}

TEST(PlantTerminalConfig, ErrorsNameTheirKey) {
  EXPECT_EQ(errorOf("{input: modbus}"), "plant.valves.input");
  EXPECT_EQ(errorOf("{terminal_channel: ''}"), "plant.valves.terminal_channel");
  EXPECT_EQ(errorOf("{tubing: [0, 1, 2]}"), "plant.valves.tubing");
  EXPECT_EQ(errorOf("{tubing: 3}"), "plant.valves.tubing");
  EXPECT_EQ(errorOf("{tubing: [0, 1, 1, 2]}"), "plant.valves.tubing[2]");
  EXPECT_EQ(errorOf("{tubing: [0, -1, 2, 3]}"), "plant.valves.tubing[1]");
  EXPECT_EQ(errorOf("{tubing: [0, 1, x, 3]}"), "plant.valves.tubing[2]");
}

TEST(PlantTerminal, PressuresAreAppliedAsGivenWithoutLag) {
  Plant plant(parse(config("{input: terminal, time_constant: 0.5, p_max: 150.0}")));
  // Before the first message: the initial pressures (default 50 kPa).
  EXPECT_EQ(plant.truth().pressures, Eigen::VectorXd::Constant(4, 50.0));
  // 160 kPa is above p_max: the terminal's pressure is physics, not a command to clamp.
  const double valves[] = {61.25, 38.5, 160.0, 0.0};
  ASSERT_EQ(plant.setTerminalPressures(valves, 4), TerminalRejection::kNone);
  const Eigen::VectorXd expected = (Eigen::VectorXd(4) << 61.25, 38.5, 160.0, 0.0).finished();
  EXPECT_EQ(plant.truth().pressures, expected);  // at once: no lag (T = 0.5 s would be ~0 % there)
  for (int64_t t = 1; t <= 50; ++t) {
    plant.advanceTo(t * 1000000);
    ASSERT_EQ(plant.truth().pressures, expected) << "held exactly at t = " << t << " ms";
  }
}

TEST(PlantTerminal, MotionMatchesACommandPlantAtThosePressures) {
  // Independent reference: a command-input plant that starts at the same
  // pressures and is commanded them has constant p(t) too (its lag has no
  // transient), so both integrate the same ODE.
  const std::string p = "[70.0, 30.0, 65.0, 35.0]";
  Plant terminal(parse(config("{input: terminal}")));
  Plant command(parse(config("{}") + "  initial: {pressures: " + p + "}\n"));
  const double valves[] = {70.0, 30.0, 65.0, 35.0};
  ASSERT_EQ(terminal.setTerminalPressures(valves, 4), TerminalRejection::kNone);
  command.setCommand((Eigen::VectorXd(4) << 70.0, 30.0, 65.0, 35.0).finished());
  terminal.advanceTo(300000000);
  command.advanceTo(300000000);
  EXPECT_GT(std::abs(terminal.truth().q[0]), 0.05);  // it did bend
  EXPECT_NEAR((terminal.truth().q - command.truth().q).norm(), 0.0, 1e-6);
  EXPECT_NEAR((terminal.truth().dq - command.truth().dq).norm(), 0.0, 1e-5);
}

TEST(PlantTerminal, TubingMapsValvesToChambers) {
  // A subset of an 8-valve terminal, out of order: chamber j <- valve tubing[j].
  Plant plant(parse(config("{input: terminal, tubing: [5, 0, 7, 2]}")));
  const double valves[] = {10.0, 11.0, 12.0, 13.0, 14.0, 15.0, 16.0, 17.0};
  ASSERT_EQ(plant.setTerminalPressures(valves, 8), TerminalRejection::kNone);
  EXPECT_EQ(plant.truth().pressures, (Eigen::VectorXd(4) << 15.0, 10.0, 17.0, 12.0).finished());
  Plant permuted(parse(config("{input: terminal, tubing: [3, 2, 1, 0]}")));
  ASSERT_EQ(permuted.setTerminalPressures(valves, 4), TerminalRejection::kNone);
  EXPECT_EQ(permuted.truth().pressures, (Eigen::VectorXd(4) << 13.0, 12.0, 11.0, 10.0).finished());
}

TEST(PlantTerminal, MalformedMessagesChangeNothing) {
  Plant plant(parse(config("{input: terminal, tubing: [5, 0, 7, 2]}")));
  const double good[] = {10.0, 11.0, 12.0, 13.0, 14.0, 15.0, 16.0, 17.0};
  ASSERT_EQ(plant.setTerminalPressures(good, 8), TerminalRejection::kNone);
  const Eigen::VectorXd before = plant.truth().pressures;
  // Valve 7 is needed: 7 valves are too few.
  EXPECT_EQ(plant.setTerminalPressures(good, 7), TerminalRejection::kTooFewValves);
  double bad[] = {20.0, 21.0, 22.0, 23.0, 24.0, 25.0, 26.0, 27.0};
  bad[1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(plant.setTerminalPressures(bad, 8), TerminalRejection::kNonFinite);
  bad[1] = 21.0;
  bad[3] = std::numeric_limits<double>::infinity();  // an unused valve: the message is broken all the same
  EXPECT_EQ(plant.setTerminalPressures(bad, 8), TerminalRejection::kNonFinite);
  plant.advanceTo(5000000);
  EXPECT_EQ(plant.truth().pressures, before);
}

TEST(PlantTerminal, CommandInputRefusesTerminalPressures) {
  Plant plant(parse(config("{}")));
  const double valves[] = {1.0, 2.0, 3.0, 4.0};
  EXPECT_THROW(plant.setTerminalPressures(valves, 4), std::logic_error);
}

}  // namespace
