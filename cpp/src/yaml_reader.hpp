// Strict reading of YAML config sections: every read names its dotted key,
// unknown keys are errors, and sizes and ranges are checked where they are
// read. Shared by every config loader of the library.
#pragma once

#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <initializer_list>
#include <limits>
#include <string>

#include "softarm/config_error.hpp"

namespace softarm::detail {

YAML::Node loadYamlFile(const std::string& path);

class YamlSection {
 public:
  YamlSection(YAML::Node node, std::string key, std::string source);

  const std::string& key() const { return key_; }
  const std::string& source() const { return source_; }
  bool has(const char* name) const;
  YamlSection section(const char* name) const;  // required map
  [[noreturn]] void fail(const std::string& name, const std::string& problem) const;

  // Any key not in `known` is an error naming it.
  void rejectUnknownKeys(std::initializer_list<const char*> known) const;

  double number(const char* name, double min = -std::numeric_limits<double>::infinity(),
                double max = std::numeric_limits<double>::infinity()) const;
  double numberOr(const char* name, double fallback, double min, double max) const;
  int integer(const char* name, int min, int max) const;
  bool boolean(const char* name) const;
  bool booleanOr(const char* name, bool fallback) const;
  std::string string(const char* name) const;
  std::string stringOr(const char* name, const std::string& fallback) const;
  std::string choice(const char* name, std::initializer_list<const char*> allowed) const;

  // A list of exactly `size` numbers, or (allow_scalar) one number for all.
  Eigen::VectorXd vector(const char* name, int size, double min, double max,
                         bool allow_scalar) const;

  YAML::Node raw(const char* name) const;
  std::string childKey(const std::string& name) const;

 private:
  YAML::Node node_;
  std::string key_;
  std::string source_;
};

}  // namespace softarm::detail
