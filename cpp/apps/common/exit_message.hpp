// How the daemons end with an error: exactly one line on stderr,
// "<program>: <message>", whatever the message holds, and the exit code.
#pragma once

#include <cstdio>
#include <string>

namespace softarm::apps {

inline int failWithLine(const char* program, int code, std::string message) {
  for (char& ch : message) {
    if (ch == '\n' || ch == '\r') ch = ' ';
  }
  std::fprintf(stderr, "%s: %s\n", program, message.c_str());
  return code;
}

}  // namespace softarm::apps
