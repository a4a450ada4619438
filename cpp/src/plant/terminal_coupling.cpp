#include "softarm/plant/terminal_coupling.hpp"

#include <algorithm>
#include <cmath>

namespace softarm::plant {

const char* toString(TerminalRejection r) {
  switch (r) {
    case TerminalRejection::kNone: return "ok";
    case TerminalRejection::kTooFewValves: return "too_few_valves";
    case TerminalRejection::kNonFinite: return "non_finite";
  }
  return "?";
}

TerminalCoupling::TerminalCoupling(std::vector<int> tubing) : tubing_(std::move(tubing)) {
  for (int v : tubing_) valves_needed_ = std::max(valves_needed_, v + 1);
}

TerminalRejection TerminalCoupling::map(const double* valve_pressures, int num_valves,
                                        Eigen::Ref<Eigen::VectorXd> chambers) const {
  if (num_valves < valves_needed_) return TerminalRejection::kTooFewValves;
  for (int k = 0; k < num_valves; ++k) {
    if (!std::isfinite(valve_pressures[k])) return TerminalRejection::kNonFinite;
  }
  for (size_t j = 0; j < tubing_.size(); ++j) {
    chambers[static_cast<Eigen::Index>(j)] = valve_pressures[tubing_[j]];
  }
  return TerminalRejection::kNone;
}

}  // namespace softarm::plant
