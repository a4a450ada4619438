// Construction and validation of Model and of the robot YAML section.
#include <gtest/gtest.h>

#include <fstream>

#include "softarm/robot_config.hpp"
#include "test_util.hpp"

namespace {

softarm::ModelParameters valid(int n) {
  softarm::ModelParameters p;
  p.lengths = Eigen::VectorXd::Constant(n, 0.1);
  p.masses = Eigen::VectorXd::Constant(n, 0.05);
  p.stiffness = Eigen::VectorXd::Constant(n, 0.4);
  p.damping = Eigen::VectorXd::Constant(n, 0.03);
  return p;
}

std::string rejectionOf(softarm::ModelParameters p) {
  try {
    softarm::Model m(p);
  } catch (const softarm::InvalidParameter& e) {
    return e.parameter();
  }
  return "(accepted)";
}

TEST(ModelParameters, ValidModelHasDefaults) {
  softarm::Model m(valid(3));
  EXPECT_EQ(m.n(), 3);
  EXPECT_EQ(m.inertias(), Eigen::VectorXd::Zero(3));
  EXPECT_EQ(m.stiffnessMatrix(), Eigen::MatrixXd(Eigen::VectorXd::Constant(3, 0.4).asDiagonal()));
}

TEST(ModelParameters, RejectsEachBadParameterByName) {
  auto p = valid(3);
  p.lengths[1] = 0.0;
  EXPECT_EQ(rejectionOf(p), "lengths[1]");
  p = valid(3);
  p.lengths[0] = -0.1;
  EXPECT_EQ(rejectionOf(p), "lengths[0]");
  p = valid(3);
  p.masses[2] = 0.0;
  EXPECT_EQ(rejectionOf(p), "masses[2]");
  p = valid(3);
  p.stiffness[0] = -1.0;
  EXPECT_EQ(rejectionOf(p), "stiffness[0]");
  p = valid(3);
  p.damping[1] = -1e-9;
  EXPECT_EQ(rejectionOf(p), "damping[1]");
  p = valid(3);
  p.inertias = Eigen::VectorXd::Constant(3, -1.0);
  EXPECT_EQ(rejectionOf(p), "inertias[0]");
  p = valid(3);
  p.masses = Eigen::VectorXd::Constant(2, 0.05);
  EXPECT_EQ(rejectionOf(p), "masses");
  p = valid(3);
  p.damping = Eigen::VectorXd::Constant(4, 0.05);
  EXPECT_EQ(rejectionOf(p), "damping");
  p = valid(3);
  p.gravity[1] = std::nan("");
  EXPECT_EQ(rejectionOf(p), "gravity[1]");
  p = valid(3);
  p.lengths[2] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(rejectionOf(p), "lengths[2]");
  p = valid(0);
  EXPECT_EQ(rejectionOf(p), "lengths");
  // Zero stiffness and damping are physical (a free chain); they are accepted.
  p = valid(2);
  p.stiffness.setZero();
  p.damping.setZero();
  EXPECT_EQ(rejectionOf(p), "(accepted)");
}

std::string writeTemp(const std::string& name, const std::string& text) {
  const std::string path = softarm::testing::uniqueTempPath(name);
  std::ofstream(path) << text;
  return path;
}

std::string configErrorKey(const std::string& yaml) {
  return softarm::testing::configErrorKey(
      [&] { softarm::loadRobotConfig(writeTemp("robot_bad.yaml", yaml)); });
}

TEST(RobotConfig, NominalFileLoads) {
  const auto c = softarm::loadRobotConfig(SOFTARM_SOURCE_DIR "/config/robot.yaml");
  softarm::Model m(c.model);
  EXPECT_EQ(m.n(), 5);
  EXPECT_DOUBLE_EQ(m.lengths()[4], 0.1);
  EXPECT_DOUBLE_EQ(m.masses()[0], 0.05);
  EXPECT_DOUBLE_EQ(m.stiffness()[2], 0.4);
  EXPECT_DOUBLE_EQ(m.damping()[3], 0.03);
  EXPECT_DOUBLE_EQ(c.actuator_gain[1], 0.004);
  EXPECT_EQ(m.gravity(), Eigen::Vector2d::Zero());
}

TEST(RobotConfig, ScalarsBroadcastToEverySegment) {
  const auto c = softarm::loadRobotConfig(writeTemp("robot_scalar.yaml", R"(
robot:
  segments: 3
  lengths: 0.2
  masses: [0.1, 0.2, 0.3]
  stiffness: 1
  damping: 0.1
  actuator_gain: 0.01
  gravity: [0, -9.81]
)"));
  EXPECT_EQ(c.model.lengths, Eigen::VectorXd::Constant(3, 0.2));
  EXPECT_DOUBLE_EQ(c.model.masses[2], 0.3);
  EXPECT_DOUBLE_EQ(c.model.gravity[1], -9.81);
}

// `softarm identify` writes the robot section and, beside it, a top-level
// `identification` section (intervals, convergence; `converged: false` when
// written with --force from an unconverged fit). The loader reads `robot`
// alone; the note never makes the file unloadable, while an unknown key inside
// `robot` still does.
TEST(RobotConfig, AnIdentificationNoteBesideTheRobotIsIgnored) {
  const std::string robot =
      "robot:\n  segments: 2\n  lengths: 0.1\n  masses: 0.05\n  stiffness: [0.41, 0.39]\n"
      "  damping: 0.03\n  actuator_gain: 0.004\n";
  const std::string note =
      "identification:\n  converged: false            # stopped: budget\n"
      "  simulations: 120\n  stiffness_ci95: [[0.3, 0.3], [0.5, 0.5]]\n"
      "  interval_method: \"linearised\"\n";
  const auto c = softarm::loadRobotConfig(writeTemp("robot_identified.yaml",
                                                    "# NOT CONVERGED\n" + robot + "\n" + note));
  EXPECT_DOUBLE_EQ(c.model.stiffness[0], 0.41);
  EXPECT_DOUBLE_EQ(c.model.stiffness[1], 0.39);
  EXPECT_EQ(configErrorKey(robot + "  converged: false\n"), "robot.converged");
}

TEST(RobotConfig, ErrorsNameTheKey) {
  const std::string ok =
      "robot:\n  segments: 2\n  lengths: 0.1\n  masses: 0.05\n  stiffness: 0.4\n"
      "  damping: 0.03\n  actuator_gain: 0.004\n";
  EXPECT_EQ(configErrorKey(ok), "(accepted)");
  EXPECT_EQ(configErrorKey(ok + "  colour: red\n"), "robot.colour");
  EXPECT_EQ(configErrorKey("robot:\n  segments: 2\n  lengths: 0.1\n"), "robot.masses");
  EXPECT_EQ(configErrorKey("other: 1\n"), "robot");
  std::string bad = ok;
  bad.replace(bad.find("lengths: 0.1"), 12, "lengths: [0.1, -0.1]");
  EXPECT_EQ(configErrorKey(bad), "robot.lengths[1]");
  bad = ok;
  bad.replace(bad.find("masses: 0.05"), 12, "masses: [0.05]");
  EXPECT_EQ(configErrorKey(bad), "robot.masses");
  bad = ok;
  bad.replace(bad.find("damping: 0.03"), 13, "damping: fast");
  EXPECT_EQ(configErrorKey(bad), "robot.damping");
  EXPECT_EQ(configErrorKey(ok + "  gravity: [1, 2, 3]\n"), "robot.gravity");
  EXPECT_EQ(configErrorKey("robot: [1, 2\n"), "(file)");
}

}  // namespace
