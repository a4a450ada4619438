#include "lcm_config.hpp"

#include <cctype>

namespace softarm::apps {
namespace {

// lcm_subscribe() takes the channel as a regular expression, so the prefix
// is kept to characters that match only themselves (and every tool shows).
void validateChannelPrefix(const detail::YamlSection& s, const std::string& prefix) {
  for (const char ch : prefix) {
    if (!(std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-')) {
      s.fail("channel_prefix", "may contain only letters, digits, '_' and '-', got '" + prefix + "'");
    }
  }
  // The longest channel (<prefix>VALVE_CMD, SIM_CLOCK, ...) must fit LCM's limit of 63.
  if (prefix.size() + 11 > 63) s.fail("channel_prefix", "is too long (at most 52 characters)");
}

}  // namespace

void validateLcmUrl(const std::string& source, const std::string& key, const std::string& url) {
  const size_t sep = url.find("://");
  if (url.empty() || sep == std::string::npos || sep == 0) {
    throw ConfigError(source, key, "must be an LCM URL such as " + std::string(kDefaultLcmUrl) +
                                       ", got '" + url + "'");
  }
  for (const char ch : url) {
    if (std::isspace(static_cast<unsigned char>(ch)) || std::iscntrl(static_cast<unsigned char>(ch))) {
      throw ConfigError(source, key, "must not contain white space");
    }
  }
}

LcmConfig readLcmSection(const detail::YamlSection& root) {
  LcmConfig c;
  if (!root.has("lcm")) return c;
  const detail::YamlSection lcm = root.section("lcm");
  lcm.rejectUnknownKeys({"url", "channel_prefix"});
  c.url = lcm.stringOr("url", c.url);
  validateLcmUrl(root.source(), lcm.childKey("url"), c.url);
  c.channel_prefix = lcm.stringOr("channel_prefix", c.channel_prefix);
  validateChannelPrefix(lcm, c.channel_prefix);
  return c;
}

}  // namespace softarm::apps
