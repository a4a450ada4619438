// The chambers' pressure dynamics (SPEC 4): a first-order lag of each chamber
// toward its valve command, the command zero-order held between updates and
// clamped into [p_min, p_max]:
//
//   dp_j/dt = (u_j - p_j) / T_j   =>   p_j(t) = u_j + (p_j(t_c) - u_j) exp(-(t - t_c) / T_j)
//
// from the last update at t_c. The pressures are part of the plant's state;
// because this ODE is linear with a held input, they are carried in this
// closed form rather than through the integrator: exact (no integration error
// in p at all), and CVODE's system is [q, dq] (2n) instead of 4n, so its
// dense Jacobian costs 2n instead of 4n right-hand sides and its LU an eighth
// (measured 1.5x faster at 1 kHz command updates than p integrated by CVODE).
//
// Without a lag (ValveLag::direct, plant.valves.input: terminal): the held
// input *is* the chamber pressure, p(t) = u, a zero-order hold between updates
// and no clamp (the valve terminal's emulator already regulated and clamped
// it: one valve model in the chain, not two).
#pragma once

#include <Eigen/Core>

#include "softarm/pressure_mapping.hpp"

namespace softarm::plant {

class ValveLag {
 public:
  // time_constant (2n) > 0; initial (2n) inside the limits: held from t = 0.
  ValveLag(const PressureLimits& limits, const Eigen::VectorXd& time_constant,
           const Eigen::VectorXd& initial);
  // No lag: p(t) = the last input, as given (initial: inside the limits).
  static ValveLag direct(const PressureLimits& limits, const Eigen::VectorXd& initial);

  // A new command from time t on (clamped into the limits; the pressures stay
  // continuous; direct: taken as given, p jumps to it). The caller checks size and finiteness. Never allocates.
  // Returns whether the held (clamped) command changed: if it did, dp/dt jumps
  // at t (p itself stays continuous).
  bool command(double t, const Eigen::Ref<const Eigen::VectorXd>& u);

  // p(t) for t >= the last update's time, into out (2n). Never allocates.
  void pressuresAt(double t, Eigen::Ref<Eigen::VectorXd> out) const;

  const Eigen::VectorXd& command() const { return u_; }
  int chambers() const { return static_cast<int>(u_.size()); }

 private:
  PressureLimits limits_;
  Eigen::VectorXd inverse_time_constant_;
  Eigen::VectorXd u_;       // held command (clamped)
  Eigen::VectorXd p_start_; // pressures at the last update
  Eigen::VectorXd scratch_;
  bool uniform_;            // every chamber has the same time constant
  bool direct_ = false;     // no lag, no clamp: p(t) = u
  double t_start_ = 0.0;
};

}  // namespace softarm::plant
