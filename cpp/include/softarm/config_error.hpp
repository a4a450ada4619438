// The one error type of every config loader: it names the offending key
// (dotted path, e.g. "robot.lengths[2]") so the daemons can print one line and
// exit 2.
#pragma once

#include <stdexcept>
#include <string>

namespace softarm {

class ConfigError : public std::runtime_error {
 public:
  ConfigError(const std::string& source, const std::string& key, const std::string& problem)
      : std::runtime_error(source + ": " + key + ": " + problem), key_(key), problem_(problem) {}
  const std::string& key() const { return key_; }
  const std::string& problem() const { return problem_; }

 private:
  std::string key_;
  std::string problem_;
};

}  // namespace softarm
