// config/plant.yaml: the true parameters' offsets from config/robot.yaml, the
// defaults, and errors that name their key; the pressure CSV reader.
#include <gtest/gtest.h>

#include <sstream>
#include <string>

#include "softarm/plant/plant_config.hpp"
#include "softarm/plant/pressure_schedule.hpp"
#include "softarm/robot_config.hpp"

namespace {

using softarm::plant::parsePlantConfigText;

const std::string kSource = SOFTARM_SOURCE_DIR;

// A minimal valid file: robot, plant.period.
std::string minimal(const std::string& plant_extra = "", const std::string& top_extra = "") {
  return "robot: {segments: 2, lengths: 0.1, masses: 0.05, stiffness: 0.4, damping: 0.03, "
         "actuator_gain: 0.004}\n" +
         top_extra + "plant:\n  period: 0.001\n" + plant_extra;
}

std::string errorOf(const std::string& text) {
  try {
    parsePlantConfigText(text, "test.yaml");
  } catch (const softarm::ConfigError& e) {
    return e.key() + " | " + e.what();
  }
  return "(no error)";
}

TEST(PlantConfig, ShippedTrueParametersDifferFromTheNominalArm) {
  const auto plant = softarm::plant::loadPlantConfig(kSource + "/config/plant.yaml");
  const auto nominal = softarm::loadRobotConfig(kSource + "/config/robot.yaml");
  ASSERT_EQ(plant.n(), static_cast<int>(nominal.model.lengths.size()));
  for (int i = 0; i < plant.n(); ++i) {
    EXPECT_NEAR(plant.robot.model.stiffness[i], 1.2 * nominal.model.stiffness[i], 1e-12);
    EXPECT_NEAR(plant.robot.model.damping[i], 1.3 * nominal.model.damping[i], 1e-12);
    EXPECT_NEAR(plant.robot.actuator_gain[i], 0.9 * nominal.actuator_gain[i], 1e-12);
    EXPECT_NEAR(plant.robot.model.masses[i], 1.1 * nominal.model.masses[i], 1e-12);
    EXPECT_DOUBLE_EQ(plant.robot.model.lengths[i], nominal.model.lengths[i]);
  }
  EXPECT_EQ(plant.surfaces.size(), 1u);
  EXPECT_EQ(plant.mocap.body_ids.size(), static_cast<size_t>(plant.n() + 1));
}

TEST(PlantConfig, DefaultsOfAMinimalFile) {
  const auto c = parsePlantConfigText(minimal(), "test.yaml");
  EXPECT_EQ(c.n(), 2);
  EXPECT_DOUBLE_EQ(c.mocap.rate, 250.0);
  EXPECT_EQ(c.mocap.body_ids, (std::vector<int32_t>{-1, 1, 2}));
  EXPECT_EQ(c.initial_pressures.size(), 4);
  EXPECT_DOUBLE_EQ(c.initial_pressures[0], 50.0);
  EXPECT_EQ(c.valves.time_constant.size(), 4);
  EXPECT_TRUE(c.surfaces.empty());
  EXPECT_EQ(c.contact.points, softarm::plant::ContactPoints::kTip);
  EXPECT_EQ(c.integrator.linear_solver, softarm::plant::LinearSolverKind::kSchur);
  EXPECT_EQ(c.seed, 1u);
  EXPECT_EQ(c.lcm.channel_prefix, "SOFTARM_");
}

TEST(PlantConfig, ErrorsNameTheirKey) {
  EXPECT_NE(errorOf(minimal("  valves: {tau: 0.1}\n")).find("plant.valves.tau | "), std::string::npos);
  EXPECT_NE(errorOf(minimal("  mocap: {dropout: 1.5}\n")).find("plant.mocap.dropout | "),
            std::string::npos);
  EXPECT_NE(errorOf(minimal("  mocap: {body_ids: [0, 1]}\n")).find("plant.mocap.body_ids | "),
            std::string::npos);
  EXPECT_NE(errorOf(minimal("  mocap: {body_ids: [0, 1, 1]}\n")).find("plant.mocap.body_ids[2] | "),
            std::string::npos);
  EXPECT_NE(errorOf(minimal("  initial: {pressures: [1, 2, 3]}\n")).find("plant.initial.pressures | "),
            std::string::npos);
  EXPECT_NE(errorOf(minimal("  initial: {pressures: 200}\n")).find("plant.initial.pressures | "),
            std::string::npos);
  EXPECT_NE(errorOf(minimal("  contact: {points: every}\n")).find("plant.contact.points | "),
            std::string::npos);
  EXPECT_NE(errorOf(minimal("  integrator: {linear_solver: klu}\n"))
                .find("plant.integrator.linear_solver | "),
            std::string::npos);
  EXPECT_NE(errorOf(minimal("  valves: {p_min: 10, p_max: 5}\n")).find("plant.valves.p_max | "),
            std::string::npos);
  EXPECT_NE(errorOf(minimal("  seed: -3\n")).find("plant.seed | "), std::string::npos);
  EXPECT_NE(errorOf(minimal("", "surfaces: [{type: circle, center: [0, 0], radius: -1}]\n"))
                .find("surfaces[0].radius | "),
            std::string::npos);
  EXPECT_NE(errorOf("robot: {segments: 2, lengths: 0.1, masses: 0.05, stiffness: 0.4, damping: "
                    "0.03, actuator_gain: 0.004}\nplant: {seed: 2}\n")
                .find("plant.period | "),
            std::string::npos);
  EXPECT_NE(errorOf("plant: {period: 0.001}\n").find("robot | "), std::string::npos);
}

TEST(PressureSchedule, ReadsHeaderCommentsAndRows) {
  std::istringstream in("# scripted\ntime,p1a,p1b\n0, 50, 50\n0.5,60,40\n\n1.0 ,70, 30\n");
  const auto s = softarm::plant::parsePressureCsv(in, 1, "p.csv");
  ASSERT_EQ(s.rows(), 3);
  EXPECT_EQ(s.times_ns[1], 500000000);
  EXPECT_DOUBLE_EQ(s.pressures(2, 1), 30.0);
  EXPECT_DOUBLE_EQ(s.lastTime(), 1.0);
}

TEST(PressureSchedule, ErrorsNameTheLine) {
  auto err = [](const std::string& text) {
    std::istringstream in(text);
    try {
      softarm::plant::parsePressureCsv(in, 1, "p.csv");
    } catch (const softarm::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  EXPECT_NE(err("0,50,50\n0.1,50\n").find("line 2: has 2 columns, expected 3"), std::string::npos);
  EXPECT_NE(err("0,50,50\n0,60,60\n").find("line 2: time"), std::string::npos);
  EXPECT_NE(err("0,50,50\n0.1,x,50\n").find("line 2: is not a row of numbers"), std::string::npos);
  EXPECT_NE(err("0,50,nan\n").find("line 1: pressure column 3 is not finite"), std::string::npos);
  EXPECT_NE(err("# nothing\n").find("has no pressure rows"), std::string::npos);
}

}  // namespace
