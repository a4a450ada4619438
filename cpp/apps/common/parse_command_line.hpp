// How every softarm binary reads its command line with CLI11: --version prints
// "<program> <project version>", --help the usage, both exit 0; a bad argument
// is one line "<program>: <problem> (see --help)" on stderr and exit 2 (CLI11's
// own exit() prints two lines and uses its own codes).
#pragma once

#include <CLI/CLI.hpp>
#include <optional>
#include <string>

#include "common/exit_message.hpp"
#include "softarm_version.hpp"

namespace softarm::apps {

// nullopt: parsed, go on; otherwise the exit code to return from main.
inline std::optional<int> parseCommandLine(CLI::App& app, const char* program, int argc, char** argv) {
  app.set_version_flag("--version", std::string(program) + " " + SOFTARM_VERSION);
  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {  // --help, --version
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    return failWithLine(program, 2, std::string(e.what()) + " (see --help)");
  }
  return std::nullopt;
}

}  // namespace softarm::apps
