// The commissioning record check the daemon runs before it allows a closed loop.
#include "softarm/commissioning.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "softarm/config_error.hpp"

namespace softarm {
namespace {

namespace fs = std::filesystem;

class Commissioning : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("softarm_commissioning_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
    write("robot.yaml", "robot:\n  segments: 2\n");
    write("controller.yaml", "robot_file: robot.yaml\ncontroller:\n  rate: 1000.0\n");
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
    return (dir_ / name).string();
  }
  std::string config() const { return (dir_ / "controller.yaml").string(); }
  std::string record(bool passed, const std::string& hash, const std::string& chambers = "") {
    return write("record.yaml", "config_hash: \"" + hash + "\"\ndate: 2026-12-16T18:00:00+00:00\npassed: " +
                                    (passed ? "true" : "false") + "\n" + chambers);
  }

  fs::path dir_;
};

// FNV-1a 64 of the bytes, as defined (independent reference: computed here).
std::uint64_t fnv(const std::string& bytes, std::uint64_t h = 14695981039346656037ULL) {
  for (unsigned char c : bytes) h = (h ^ c) * 1099511628211ULL;
  return h;
}

TEST_F(Commissioning, HashIsFnv1aOfTheConfigThenItsRobotFile) {
  char expected[32];
  std::snprintf(expected, sizeof expected, "fnv1a64:%016llx",
                static_cast<unsigned long long>(
                    fnv("robot:\n  segments: 2\n", fnv("robot_file: robot.yaml\ncontroller:\n  rate: 1000.0\n"))));
  EXPECT_EQ(configHash(config()), expected);
}

TEST_F(Commissioning, AnyEditOfConfigOrRobotFileChangesTheHash) {
  const std::string before = configHash(config());
  EXPECT_EQ(configHash(config()), before);  // deterministic
  write("robot.yaml", "robot:\n  segments: 3\n");
  const std::string robot_edited = configHash(config());
  EXPECT_NE(robot_edited, before);
  write("controller.yaml", "robot_file: robot.yaml\ncontroller:\n  rate: 500.0\n");
  EXPECT_NE(configHash(config()), robot_edited);
}

TEST_F(Commissioning, UnreadableConfigIsAConfigErrorNamingTheFile) {
  fs::remove(dir_ / "robot.yaml");
  try {
    configHash(config());
    FAIL() << "expected a ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "robot_file");
    EXPECT_NE(std::string(e.what()).find("robot.yaml: cannot read the file"), std::string::npos) << e.what();
  }
}

TEST_F(Commissioning, APassingRecordOfThisConfigPermits) {
  EXPECT_EQ(commissioningProblem(record(true, configHash(config())), config()), "");
}

TEST_F(Commissioning, MissingFailedForeignOrMalformedRecordsAreRefusedWithTheReason) {
  const std::string missing = commissioningProblem((dir_ / "none.yaml").string(), config());
  EXPECT_NE(missing.find("no commissioning record at"), std::string::npos) << missing;

  const std::string failed = commissioningProblem(
      record(false, configHash(config()),
             "chambers:\n  - {segment: 1, chamber: a, passed: true, reason: ''}\n"
             "  - {segment: 1, chamber: b, passed: false, reason: 'chamber 1b: bent the wrong way'}\n"),
      config());
  EXPECT_NE(failed.find("failed: chamber 1b: bent the wrong way"), std::string::npos) << failed;

  const std::string passed_then_edited = record(true, configHash(config()));
  write("robot.yaml", "robot:\n  segments: 2\n  lengths: [0.1, 0.1]\n");
  const std::string foreign = commissioningProblem(passed_then_edited, config());
  EXPECT_NE(foreign.find("is for another config"), std::string::npos) << foreign;

  const std::string malformed = commissioningProblem(write("bad.yaml", "just: [text\n"), config());
  EXPECT_NE(malformed.find("is not a commissioning record"), std::string::npos) << malformed;
  const std::string wrong_type = commissioningProblem(write("bad2.yaml", "config_hash: x\npassed: maybe\n"), config());
  EXPECT_NE(wrong_type.find("passed must be true/false"), std::string::npos) << wrong_type;
}

}  // namespace
}  // namespace softarm

// ---- the Controller's gate: closed loop only with a matching passing record ----
#include "softarm/controller.hpp"
#include "softarm/controller_config.hpp"
#include "softarm/curvature_reference.hpp"

namespace softarm {
namespace {

class CommissioningGate : public Commissioning {
 protected:
  // The shipped controller config with commissioning required, in the test's directory.
  std::string realArmConfig() {
    std::ifstream in(std::string(SOFTARM_SOURCE_DIR) + "/config/controller.yaml");
    std::ostringstream text;
    text << in.rdbuf();
    std::string s = text.str();
    const auto at = s.find("    required: false");
    EXPECT_NE(at, std::string::npos);
    s.replace(at, std::string("    required: false").size(), "    required: true");
    const auto robot = s.find("robot_file: robot.yaml");
    s.replace(robot, std::string("robot_file: robot.yaml").size(),
              std::string("robot_file: ") + SOFTARM_SOURCE_DIR + "/config/robot.yaml");
    return write("arm.yaml", s);
  }
  static Task curvature(int n) {
    Task t;
    t.mode = TaskMode::kCurvature;
    t.reference = std::make_shared<CurvatureReference>(CurvatureReference::constant(Eigen::VectorXd::Zero(n)));
    return t;
  }
};

TEST_F(CommissioningGate, ClosedLoopTasksWaitForAMatchingPassingRecord) {
  const std::string path = realArmConfig();
  const ControllerConfig config = loadControllerConfig(path);
  ASSERT_TRUE(config.commissioning.required);
  EXPECT_EQ(config.commissioning.record, (dir_ / "commissioning.yaml").string());
  Controller controller(config);
  const int n = controller.model().n();

  const char* refused = controller.submitTask(curvature(n), 0);
  ASSERT_NE(refused, nullptr);
  EXPECT_NE(std::string(refused).find("not commissioned: no commissioning record"), std::string::npos) << refused;
  Task impedance;
  impedance.mode = TaskMode::kImpedance;
  EXPECT_NE(controller.submitTask(impedance, 0), nullptr);
  // Open-loop tasks are what commissioning itself sends.
  Task pressure;
  pressure.mode = TaskMode::kPressure;
  pressure.pressures = Eigen::VectorXd::Constant(2 * n, config.actuation.p_bias);
  EXPECT_EQ(controller.submitTask(pressure, 0), nullptr);

  write("commissioning.yaml", "config_hash: \"" + configHash(path) + "\"\npassed: false\n");
  refused = controller.submitTask(curvature(n), 0);
  ASSERT_NE(refused, nullptr);
  EXPECT_NE(std::string(refused).find("failed"), std::string::npos) << refused;

  // A passing record written while the daemon runs counts at the next task.
  write("commissioning.yaml", "config_hash: \"" + configHash(path) + "\"\npassed: true\n");
  EXPECT_EQ(controller.submitTask(curvature(n), 0), nullptr);
}

TEST_F(CommissioningGate, NotRequiredMeansNoRecordIsRead) {
  Controller controller(loadControllerConfig(std::string(SOFTARM_SOURCE_DIR) + "/config/controller.yaml"));
  EXPECT_EQ(controller.submitTask(curvature(controller.model().n()), 0), nullptr);
}

TEST_F(CommissioningGate, ConfigKeysAreChecked) {
  std::string s = "robot_file: " + std::string(SOFTARM_SOURCE_DIR) + "/config/robot.yaml\n";
  std::ifstream in(std::string(SOFTARM_SOURCE_DIR) + "/config/controller.yaml");
  std::ostringstream text;
  text << in.rdbuf();
  std::string doc = text.str();
  doc.replace(doc.find("    required: false"), std::string("    required: false").size(), "    required: maybe");
  doc.replace(doc.find("robot_file: robot.yaml"), std::string("robot_file: robot.yaml").size(),
              s.substr(0, s.size() - 1));
  try {
    loadControllerConfig(write("bad.yaml", doc));
    FAIL() << "expected a ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "controller.commissioning.required");
  }
}

}  // namespace
}  // namespace softarm
