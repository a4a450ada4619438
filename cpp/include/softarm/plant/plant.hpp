// The simulated arm (SPEC 4): PlantDynamics integrated by CVODE, the valve
// command held between updates, the mocap and contact-sensor emulation, and
// the ground truth. The clock modes of softarm-plant, the offline runner and
// the Python `softarm.simulate` all drive this one class.
//
// Time is kept in integer nanoseconds at every stop (command updates, sensor
// samples, the caller's periods), so sample times are exact multiples and two
// runs stop at bit-identical times; contact events fall between stops at the
// times CVODE's root finder locates, and the method restarts there. It restarts
// as well after a change of the held valve command when the step across that
// kink fails repeatedly (see Plant::setCommand).
//
// Use: setCommand() (held from now), advanceTo(t), then drain the outputs whose
// publish time has come (popMocap/popContact/popEvent) and read truth(). The
// first mocap frame and contact sample are taken at t = 0 on construction.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>

#include "softarm/plant/contact_sensor_emulator.hpp"
#include "softarm/plant/mocap_emulator.hpp"
#include "softarm/plant/plant_config.hpp"
#include "softarm/plant/plant_dynamics.hpp"
#include "softarm/plant/terminal_coupling.hpp"

namespace softarm::plant {

struct PlantTruth {
  int64_t t_ns = 0;
  Eigen::VectorXd q, dq;                           // (n) [rad], [rad/s]
  Eigen::Vector3d tip = Eigen::Vector3d::Zero();   // x, y, theta of the end effector
  Eigen::Vector2d contact_force = Eigen::Vector2d::Zero();      // on the whole arm [N]
  Eigen::Vector2d tip_contact_force = Eigen::Vector2d::Zero();  // on the end effector [N]
  bool in_contact = false;
  double penetration = 0.0;                        // deepest, [m]
  Eigen::VectorXd pressures;                       // (2n) actual chamber pressures [kPa]
  Eigen::VectorXd commands;                        // (2n) held valve command (clamped) [kPa]
};

struct PlantStats {
  long steps = 0;
  long rhs_evaluations = 0;
  long jacobian_evaluations = 0;
  long root_evaluations = 0;
  long error_test_failures = 0;
  long newton_iterations = 0;
  long linear_setups = 0;
  long restarts = 0;          // of the integration method: at contact events and command changes
  long command_restarts = 0;  // of those, after a command change the method could not step across
  uint64_t contact_events = 0;
  uint64_t mocap_captured = 0, mocap_dropped = 0, mocap_occluded = 0;
};

class Plant {
 public:
  explicit Plant(const PlantConfig& config);  // noise seed from config.seed
  Plant(const PlantConfig& config, uint64_t seed);
  ~Plant();
  Plant(const Plant&) = delete;
  Plant& operator=(const Plant&) = delete;

  const PlantConfig& config() const;
  int n() const;
  int64_t periodNs() const;  // config.period in ns
  int64_t nowNs() const;

  // The valve command from now on (2n finite pressures, clamped into the
  // valve range); std::invalid_argument for a wrong size or a non-finite entry.
  // A command that changes the held one puts a kink in p(t); when the first
  // advance after it fails CVODE's error test repeatedly (tight tolerances),
  // the method is restarted there and the advance retried (plant.cpp).
  void setCommand(const Eigen::Ref<const Eigen::VectorXd>& pressures);

  // plant.valves.input: terminal: the terminal's outlet pressures (valve k at
  // valve_pressures[k]) become the chamber pressures from now on, through
  // plant.valves.tubing, as given (no lag, no clamp). A message that lacks a
  // valve the tubing needs or is not finite is not applied (the returned
  // reason; the pressures stay). std::logic_error with input: command.
  TerminalRejection setTerminalPressures(const double* valve_pressures, int num_valves);

  // Integrates to t_ns (>= nowNs(); std::invalid_argument otherwise), taking
  // the sensor samples due on the way. std::runtime_error if CVODE fails.
  void advanceTo(int64_t t_ns);

  // Ground truth at nowNs().
  const PlantTruth& truth();

  // Outputs, oldest first: pop the next one whose publish time is <= up_to_ns.
  // The next*PublishNs() are INT64_MAX when nothing is waiting.
  void prepare(MocapSample& sample) const;  // size its bodies once
  int64_t nextMocapPublishNs() const;
  bool popMocap(int64_t up_to_ns, MocapSample& out);
  int64_t nextContactPublishNs() const;
  bool popContact(int64_t up_to_ns, ContactSample& out);
  bool popEvent(ContactEvent& out);  // contact mode switches, in time order

  PlantStats stats() const;
  const PlantDynamics& dynamics() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace softarm::plant
