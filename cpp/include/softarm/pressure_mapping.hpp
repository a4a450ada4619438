// Torque → chamber pressures of the bidirectional segments (SPEC 3):
//
//   τ_i = α_i (p_i,a − p_i,b),   p_i,a/b = p_bias ± τ_i / (2 α_i)
//
// then, per segment: if a chamber leaves [p_min, p_max] both are shifted by
// the same amount, which keeps the differential and so the torque; if the
// differential itself exceeds p_max − p_min it is clamped to it (the torque
// saturates at ±α_i (p_max − p_min)); finally the optional slew limit moves
// each chamber at most slew_rate·dt from its last command. The last two are
// reported as saturation. Layout: pressures(2i) = chamber a of segment i,
// pressures(2i+1) = chamber b. Units: kPa, N m.
#pragma once

#include <Eigen/Core>

namespace softarm {

struct PressureLimits {
  Eigen::VectorXd alpha;  // α_i > 0 [N m / kPa]
  double p_bias = 50.0;   // [kPa], in [p_min, p_max]
  double p_min = 0.0;     // [kPa]
  double p_max = 150.0;   // [kPa], > p_min
  double slew_rate = 0.0; // [kPa/s] per chamber, 0 = off
};

// Throws InvalidParameter (a std::invalid_argument) naming the bad limit.
void validatePressureLimits(const PressureLimits& limits);

// Clamps every chamber pressure into [p_min, p_max] in place (PRESSURE
// pass-through of direct chamber commands); true if any entry was changed.
// A NaN entry stays NaN (the caller's finiteness check must see it).
bool clampChamberPressures(const PressureLimits& limits, Eigen::Ref<Eigen::VectorXd> pressures);

class PressureMapping {
 public:
  // dt > 0 is the command period the slew limit refers to. The slew-limiter
  // state starts at p_bias on every chamber.
  PressureMapping(const PressureLimits& limits, double dt);

  // Pressures for the torques τ (n entries; std::invalid_argument otherwise).
  // A non-finite τ_i gives NaN on both chambers of segment i (so the daemon's
  // check faults) and leaves that segment's slew-limiter state untouched.
  // Never allocates.
  const Eigen::VectorXd& map(const Eigen::Ref<const Eigen::VectorXd>& tau);

  // Direct chamber pressures (2n entries) through the same limits: clamped
  // into [p_min, p_max], then slew-limited; a segment is saturated when any of
  // this changed one of its chambers. Non-finite entries: as in map().
  const Eigen::VectorXd& passThrough(const Eigen::Ref<const Eigen::VectorXd>& pressures);

  const Eigen::VectorXd& pressures() const { return pressures_; }
  const Eigen::Array<bool, Eigen::Dynamic, 1>& saturated() const { return saturated_; }
  bool anySaturated() const { return saturated_.any(); }

  // τ_i = α_i (p_2i − p_2i+1), the inverse of map() inside the limits.
  void torqueFromPressures(const Eigen::Ref<const Eigen::VectorXd>& pressures,
                           Eigen::Ref<Eigen::VectorXd> tau) const;

  // Sets the slew-limiter state (and pressures()) to the given 2n pressures,
  // clamped into [p_min, p_max]; clears the saturation flags.
  void reset(const Eigen::Ref<const Eigen::VectorXd>& pressures);

  int n() const { return static_cast<int>(limits_.alpha.size()); }
  const PressureLimits& limits() const { return limits_; }
  double dt() const { return dt_; }
  // Largest torque magnitude segment i can produce: α_i (p_max − p_min).
  double maxTorque(int i) const { return limits_.alpha[i] * (limits_.p_max - limits_.p_min); }

 private:
  // Slew limit of chamber j toward `target`; true if it bound.
  bool slew(Eigen::Index j, double target);

  PressureLimits limits_;
  double dt_;
  double max_step_;  // slew_rate · dt, +inf when off
  Eigen::VectorXd pressures_;  // the last output (may hold NaN for a bad input)
  Eigen::VectorXd last_;       // the last finite command per chamber: slew-limiter state
  Eigen::Array<bool, Eigen::Dynamic, 1> saturated_;
};

}  // namespace softarm
