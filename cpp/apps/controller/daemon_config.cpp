#include "daemon_config.hpp"

#include "yaml_reader.hpp"

namespace softarm::daemon {

DaemonConfig loadDaemonConfig(const std::string& path) {
  DaemonConfig c;
  c.controller = loadControllerConfig(path);  // checks every other key, names them
  c.lcm = apps::readLcmSection(detail::YamlSection(detail::loadYamlFile(path), "", path));
  return c;
}

}  // namespace softarm::daemon
