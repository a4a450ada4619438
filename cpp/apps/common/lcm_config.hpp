// The top-level `lcm` section every daemon's config shares:
//
//   lcm:                                    # optional; these are the defaults
//     url: "udpm://239.255.76.67:7667?ttl=0"
//     channel_prefix: SOFTARM_              # letters, digits, _ and -; channels are <prefix>MOCAP, ...
//
// Errors are ConfigError naming the dotted key ("lcm.url").
#pragma once

#include <string>

#include "yaml_reader.hpp"

namespace softarm::apps {

inline constexpr const char* kDefaultLcmUrl = "udpm://239.255.76.67:7667?ttl=0";
inline constexpr const char* kDefaultChannelPrefix = "SOFTARM_";

struct LcmConfig {
  std::string url = kDefaultLcmUrl;
  std::string channel_prefix = kDefaultChannelPrefix;
};

// The `lcm` section of `root` if present (else the defaults), every key checked.
LcmConfig readLcmSection(const detail::YamlSection& root);

// The checks of the `lcm.url` key, also applied to --lcm-url; `key` names the
// value in the error ("lcm.url" or "--lcm-url").
void validateLcmUrl(const std::string& source, const std::string& key, const std::string& url);

}  // namespace softarm::apps
