#include "softarm/plant/valve_lag.hpp"

#include <cmath>

namespace softarm::plant {

ValveLag::ValveLag(const PressureLimits& limits, const Eigen::VectorXd& time_constant,
                   const Eigen::VectorXd& initial)
    : limits_(limits),
      inverse_time_constant_(time_constant.cwiseInverse()),
      u_(initial),
      p_start_(initial),
      scratch_(initial.size()),
      uniform_(time_constant.size() > 0 &&
               (time_constant.array() == time_constant[0]).all()) {
  clampChamberPressures(limits_, u_);
  p_start_ = u_;
}

ValveLag ValveLag::direct(const PressureLimits& limits, const Eigen::VectorXd& initial) {
  ValveLag lag(limits, Eigen::VectorXd::Ones(initial.size()), initial);
  lag.direct_ = true;
  return lag;
}

bool ValveLag::command(double t, const Eigen::Ref<const Eigen::VectorXd>& u) {
  if (direct_) {
    t_start_ = t;
    const bool changed = u != u_;
    u_ = u;  // same size: no allocation
    p_start_ = u_;
    return changed;
  }
  pressuresAt(t, scratch_);
  p_start_ = scratch_;
  t_start_ = t;
  scratch_ = u;  // same size: no allocation
  clampChamberPressures(limits_, scratch_);
  const bool changed = scratch_ != u_;
  u_.swap(scratch_);  // swaps the buffers; scratch_ is only scratch
  return changed;
}

void ValveLag::pressuresAt(double t, Eigen::Ref<Eigen::VectorXd> out) const {
  if (direct_) {
    out = u_;
    return;
  }
  const double dt = t - t_start_;
  if (uniform_) {  // one exponential for all chambers (every right-hand side pays it)
    const double decay = std::exp(-dt * inverse_time_constant_[0]);
    for (Eigen::Index j = 0; j < u_.size(); ++j) out[j] = u_[j] + (p_start_[j] - u_[j]) * decay;
    return;
  }
  for (Eigen::Index j = 0; j < u_.size(); ++j) {
    out[j] = u_[j] + (p_start_[j] - u_[j]) * std::exp(-dt * inverse_time_constant_[j]);
  }
}

}  // namespace softarm::plant
