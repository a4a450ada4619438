// The commissioning record check the daemon runs before it allows a closed loop.
#include "softarm/commissioning.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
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
