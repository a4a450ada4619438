#include "softarm/plant/pressure_schedule.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace softarm::plant {
namespace {

// Splits on commas (and surrounding blanks); false if any field is not a number.
bool parseRow(const std::string& line, std::vector<double>& values) {
  values.clear();
  std::stringstream s(line);
  std::string field;
  while (std::getline(s, field, ',')) {
    const char* begin = field.c_str();
    char* end = nullptr;
    errno = 0;
    const double x = std::strtod(begin, &end);
    if (end == begin || errno == ERANGE) return false;
    while (*end == ' ' || *end == '\t' || *end == '\r') ++end;
    if (*end != '\0') return false;
    values.push_back(x);
  }
  return !values.empty();
}

void addRow(PressureSchedule& schedule, std::vector<Eigen::VectorXd>& rows, double time,
            const Eigen::VectorXd& pressures, const std::string& source, const std::string& where) {
  if (!std::isfinite(time) || time < 0.0) {
    throw ConfigError(source, where, "time must be finite and >= 0");
  }
  const int64_t t_ns = std::llround(time * 1e9);
  if (!schedule.times_ns.empty() && t_ns <= schedule.times_ns.back()) {
    throw ConfigError(source, where, "time " + std::to_string(time) + " s is not after the previous row");
  }
  for (Eigen::Index j = 0; j < pressures.size(); ++j) {
    if (!std::isfinite(pressures[j])) {
      throw ConfigError(source, where, "pressure column " + std::to_string(j + 2) + " is not finite");
    }
  }
  schedule.times_ns.push_back(t_ns);
  rows.push_back(pressures);
}

PressureSchedule finish(PressureSchedule schedule, const std::vector<Eigen::VectorXd>& rows, int n,
                        const std::string& source) {
  if (rows.empty()) throw ConfigError(source, "(file)", "has no pressure rows");
  schedule.pressures.resize(static_cast<Eigen::Index>(rows.size()), 2 * n);
  for (size_t r = 0; r < rows.size(); ++r) {
    schedule.pressures.row(static_cast<Eigen::Index>(r)) = rows[r].transpose();
  }
  return schedule;
}

}  // namespace

PressureSchedule parsePressureCsv(std::istream& in, int n, const std::string& source) {
  PressureSchedule schedule;
  std::vector<Eigen::VectorXd> rows;
  std::vector<double> values;
  std::string line;
  int line_number = 0;
  bool first_content = true;
  const size_t columns = static_cast<size_t>(1 + 2 * n);
  while (std::getline(in, line)) {
    ++line_number;
    const size_t start = line.find_first_not_of(" \t\r");
    if (start == std::string::npos || line[start] == '#') continue;
    const std::string where = "line " + std::to_string(line_number);
    if (!parseRow(line, values)) {
      if (first_content) {  // a header
        first_content = false;
        continue;
      }
      throw ConfigError(source, where, "is not a row of numbers");
    }
    first_content = false;
    if (values.size() != columns) {
      throw ConfigError(source, where,
                        "has " + std::to_string(values.size()) + " columns, expected " +
                            std::to_string(columns) + " (time and 2 chambers for each of " +
                            std::to_string(n) + " segments)");
    }
    addRow(schedule, rows, values[0],
           Eigen::Map<const Eigen::VectorXd>(values.data() + 1, 2 * n), source, where);
  }
  return finish(std::move(schedule), rows, n, source);
}

PressureSchedule loadPressureCsv(const std::string& path, int n) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path, "(file)", "cannot be read");
  return parsePressureCsv(in, n, path);
}

PressureSchedule pressureScheduleFromTable(const Eigen::Ref<const Eigen::MatrixXd>& table, int n,
                                           const std::string& source) {
  if (table.cols() != 1 + 2 * n) {
    throw ConfigError(source, "(table)",
                      "has " + std::to_string(table.cols()) + " columns, expected " +
                          std::to_string(1 + 2 * n) + " (time and 2n chamber pressures)");
  }
  PressureSchedule schedule;
  std::vector<Eigen::VectorXd> rows;
  for (Eigen::Index r = 0; r < table.rows(); ++r) {
    addRow(schedule, rows, table(r, 0), table.row(r).tail(2 * n).transpose(), source,
           "row " + std::to_string(r));
  }
  return finish(std::move(schedule), rows, n, source);
}

}  // namespace softarm::plant
