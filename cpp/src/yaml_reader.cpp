#include "yaml_reader.hpp"

#include <cmath>
#include <sstream>

namespace softarm::detail {
namespace {

std::string show(double x) {
  std::ostringstream s;
  s << x;
  return s.str();
}

std::string rangeText(double min, double max) {
  if (std::isinf(min)) return "<= " + show(max);
  if (std::isinf(max)) return ">= " + show(min);
  return "in [" + show(min) + ", " + show(max) + "]";
}

}  // namespace

YAML::Node loadYamlFile(const std::string& path) {
  try {
    return YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw ConfigError(path, "(file)", "cannot be read");
  } catch (const YAML::ParserException& e) {
    throw ConfigError(path, "(file)", std::string("is not valid YAML: ") + e.what());
  }
}

YamlSection::YamlSection(YAML::Node node, std::string key, std::string source)
    : node_(std::move(node)), key_(std::move(key)), source_(std::move(source)) {
  if (!node_.IsMap()) throw ConfigError(source_, key_.empty() ? "(document)" : key_, "must be a map");
}

std::string YamlSection::childKey(const std::string& name) const {
  return key_.empty() ? name : key_ + "." + name;
}

void YamlSection::fail(const std::string& name, const std::string& problem) const {
  throw ConfigError(source_, childKey(name), problem);
}

bool YamlSection::has(const char* name) const { return static_cast<bool>(node_[name]); }

YAML::Node YamlSection::raw(const char* name) const {
  YAML::Node n = node_[name];
  if (!n) fail(name, "is missing");
  return n;
}

YamlSection YamlSection::section(const char* name) const {
  YAML::Node n = raw(name);
  if (!n.IsMap()) fail(name, "must be a map");
  return YamlSection(n, childKey(name), source_);
}

void YamlSection::rejectUnknownKeys(std::initializer_list<const char*> known) const {
  for (const auto& kv : node_) {
    const std::string k = kv.first.as<std::string>();
    bool ok = false;
    for (const char* name : known) ok = ok || k == name;
    if (!ok) fail(k, "unknown key");
  }
}

static double parseNumber(const YamlSection& s, const YAML::Node& n, const std::string& name) {
  if (!n.IsScalar()) s.fail(name, "must be a number");
  try {
    return n.as<double>();
  } catch (const YAML::Exception&) {
    s.fail(name, "must be a number, got '" + n.Scalar() + "'");
  }
}

double YamlSection::number(const char* name, double min, double max) const {
  const double x = parseNumber(*this, raw(name), name);
  if (!std::isfinite(x)) fail(name, "must be finite");
  if (x < min || x > max) fail(name, "must be " + rangeText(min, max) + ", got " + show(x));
  return x;
}

double YamlSection::numberOr(const char* name, double fallback, double min, double max) const {
  return has(name) ? number(name, min, max) : fallback;
}

int YamlSection::integer(const char* name, int min, int max) const {
  const YAML::Node n = raw(name);
  int x = 0;
  try {
    x = n.as<int>();
  } catch (const YAML::Exception&) {
    fail(name, "must be an integer");
  }
  if (x < min || x > max) fail(name, "must be " + rangeText(min, max) + ", got " + std::to_string(x));
  return x;
}

bool YamlSection::boolean(const char* name) const {
  try {
    return raw(name).as<bool>();
  } catch (const YAML::Exception&) {
    fail(name, "must be true or false");
  }
}

bool YamlSection::booleanOr(const char* name, bool fallback) const {
  return has(name) ? boolean(name) : fallback;
}

std::string YamlSection::string(const char* name) const {
  const YAML::Node n = raw(name);
  if (!n.IsScalar()) fail(name, "must be a string");
  return n.Scalar();
}

std::string YamlSection::stringOr(const char* name, const std::string& fallback) const {
  return has(name) ? string(name) : fallback;
}

std::string YamlSection::choice(const char* name, std::initializer_list<const char*> allowed) const {
  const std::string v = string(name);
  std::string list;
  for (const char* a : allowed) {
    if (v == a) return v;
    list += (list.empty() ? "" : ", ") + std::string(a);
  }
  fail(name, "must be one of " + list + ", got '" + v + "'");
}

Eigen::VectorXd YamlSection::vector(const char* name, int size, double min, double max,
                                    bool allow_scalar) const {
  const YAML::Node n = raw(name);
  Eigen::VectorXd v(size);
  if (n.IsScalar() && allow_scalar) {
    v.setConstant(number(name, min, max));
    return v;
  }
  if (!n.IsSequence()) {
    fail(name, allow_scalar ? "must be a number or a list of " + std::to_string(size) + " numbers"
                            : "must be a list of " + std::to_string(size) + " numbers");
  }
  if (static_cast<int>(n.size()) != size) {
    fail(name, "has " + std::to_string(n.size()) + " entries, expected " + std::to_string(size));
  }
  for (int i = 0; i < size; ++i) {
    const std::string item = std::string(name) + "[" + std::to_string(i) + "]";
    const double x = parseNumber(*this, n[i], item);
    if (!std::isfinite(x)) fail(item, "must be finite");
    if (x < min || x > max) fail(item, "must be " + rangeText(min, max) + ", got " + show(x));
    v[i] = x;
  }
  return v;
}

}  // namespace softarm::detail
