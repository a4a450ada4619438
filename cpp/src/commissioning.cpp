#include "softarm/commissioning.hpp"

#include <yaml-cpp/yaml.h>

#include <cinttypes>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "softarm/config_error.hpp"

namespace softarm {
namespace {

// The file's bytes; a ConfigError naming `key` of `source` when it cannot be read.
std::string readBytes(const std::string& path, const std::string& source, const std::string& key) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(source, key, path + ": cannot read the file");
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

std::uint64_t fnv1a(const std::string& bytes, std::uint64_t h) {
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 1099511628211ULL;
  }
  return h;
}

std::string directoryOf(const std::string& path) {
  const auto slash = path.find_last_of('/');
  return slash == std::string::npos ? std::string(".") : path.substr(0, slash);
}

}  // namespace

std::string configHash(const std::string& controller_config_path) {
  const std::string config = readBytes(controller_config_path, controller_config_path, "(document)");
  std::uint64_t h = fnv1a(config, 14695981039346656037ULL);
  YAML::Node doc;
  try {
    doc = YAML::Load(config);
  } catch (const YAML::Exception& e) {
    throw ConfigError(controller_config_path, "(document)", std::string("not valid YAML: ") + e.what());
  }
  if (doc.IsMap() && doc["robot_file"] && doc["robot_file"].IsScalar()) {
    std::string robot = doc["robot_file"].as<std::string>();
    if (robot.empty() || robot[0] != '/') robot = directoryOf(controller_config_path) + "/" + robot;
    h = fnv1a(readBytes(robot, controller_config_path, "robot_file"), h);
  }
  char text[32];
  std::snprintf(text, sizeof text, "fnv1a64:%016" PRIx64, h);
  return text;
}

std::string commissioningProblem(const std::string& record_path, const std::string& controller_config_path) {
  const std::string again = ": run `softarm commission` for this config";
  {
    std::ifstream probe(record_path);
    if (!probe) return "not commissioned: no commissioning record at " + record_path + again;
  }
  YAML::Node record;
  try {
    record = YAML::LoadFile(record_path);
  } catch (const YAML::Exception& e) {
    return "not commissioned: " + record_path + " is not a commissioning record (" + e.what() + ")" + again;
  }
  if (!record.IsMap() || !record["config_hash"] || !record["passed"]) {
    return "not commissioned: " + record_path + " is not a commissioning record (no config_hash / passed)" +
           again;
  }
  bool passed = false;
  std::string hash;
  try {
    passed = record["passed"].as<bool>();
    hash = record["config_hash"].as<std::string>();
  } catch (const YAML::Exception&) {
    return "not commissioned: " + record_path + ": passed must be true/false and config_hash a string" + again;
  }
  const std::string date = record["date"] && record["date"].IsScalar() ? record["date"].as<std::string>() : "?";
  if (!passed) {
    std::string why;
    if (record["chambers"] && record["chambers"].IsSequence()) {
      for (const auto& c : record["chambers"]) {
        if (c["passed"] && c["passed"].IsScalar() && !c["passed"].as<bool>() && c["reason"]) {
          why = c["reason"].as<std::string>();
          break;
        }
      }
    }
    return "not commissioned: the commissioning of " + date + " (" + record_path + ") failed" +
           (why.empty() ? std::string() : ": " + why) + "; fix the wiring and run `softarm commission` again";
  }
  std::string current;
  try {
    current = configHash(controller_config_path);
  } catch (const ConfigError& e) {
    return std::string("not commissioned: ") + e.what();
  }
  if (hash != current) {
    return "not commissioned: the record " + record_path + " (" + date + ") is for another config (" + hash +
           ", this config is " + current + ")" + again;
  }
  return "";
}

}  // namespace softarm
