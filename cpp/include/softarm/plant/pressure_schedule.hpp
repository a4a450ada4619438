// A scripted valve-command sequence for offline runs: rows of (time, 2n
// chamber pressures), zero-order held from each row's time to the next.
//
// CSV form: one row per line, `time, p_1a, p_1b, ..., p_na, p_nb` (seconds,
// kPa); blank lines and lines starting with '#' are skipped, and a first line
// that is not numeric is a header. Times are >= 0 and strictly increasing.
// Errors are ConfigErrors naming the file and "line N" / "row N".
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <istream>
#include <string>
#include <vector>

#include "softarm/config_error.hpp"

namespace softarm::plant {

struct PressureSchedule {
  std::vector<int64_t> times_ns;  // row times, rounded to whole ns
  Eigen::MatrixXd pressures;      // (rows, 2n) [kPa]
  int rows() const { return static_cast<int>(times_ns.size()); }
  // Time of the last row [s] (0 when empty).
  double lastTime() const { return times_ns.empty() ? 0.0 : static_cast<double>(times_ns.back()) * 1e-9; }
};

PressureSchedule loadPressureCsv(const std::string& path, int n);
PressureSchedule parsePressureCsv(std::istream& in, int n, const std::string& source);

// From a (rows, 1 + 2n) table: column 0 the times [s].
PressureSchedule pressureScheduleFromTable(const Eigen::Ref<const Eigen::MatrixXd>& table, int n,
                                           const std::string& source);

}  // namespace softarm::plant
