// Text of the daemons' --print-config output: numbers that read back as the
// same double, lists of them, quoted strings.
#pragma once

#include <charconv>
#include <string>

namespace softarm::apps {

// Shortest text that reads back as the same double (std::to_chars): the output
// round-trips exactly and shows 0.1 as 0.1.
inline std::string yamlNumber(double x) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, x);
  return std::string(buf, r.ptr);
}

// "[a, b, ...]" of any vector with size() and operator[] (std::vector, Eigen).
template <class Vector>
std::string yamlList(const Vector& v) {
  std::string s = "[";
  for (decltype(v.size()) i = 0; i < v.size(); ++i) s += (i ? ", " : "") + yamlNumber(v[i]);
  return s + "]";
}

inline std::string yamlQuoted(const std::string& text) {
  std::string s = "\"";
  for (const char ch : text) {
    if (ch == '"' || ch == '\\') s += '\\';
    s += ch;
  }
  return s + "\"";
}

}  // namespace softarm::apps
