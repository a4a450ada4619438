// What a daemon's start-up message says about the process: where its config
// is and which host it runs on (softarm-controller and softarm-valves both
// publish one, lcmtypes/*_startup_t.lcm).
#pragma once

#include <unistd.h>

#include <climits>
#include <filesystem>
#include <string>

namespace softarm::apps {

// `path` as an absolute, normalised path (as given when that fails).
inline std::string absoluteConfigPath(const std::string& path) {
  std::error_code ec;
  const std::filesystem::path absolute = std::filesystem::absolute(path, ec);
  return ec ? path : absolute.lexically_normal().string();
}

// gethostname(), or "" when it fails.
inline std::string hostName() {
  char host[HOST_NAME_MAX + 1] = {};
  return ::gethostname(host, sizeof host) == 0 ? std::string(host) : std::string();
}

}  // namespace softarm::apps
