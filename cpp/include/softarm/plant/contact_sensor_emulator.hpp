// The end-effector force sensor (SPEC 4): the true contact force on frame n
// plus N(0, noise^2) per axis, sampled at its own rate with a latency;
// in_contact is |measured force| > threshold (the sensor's own flag).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <random>

#include "softarm/plant/plant_config.hpp"

namespace softarm::plant {

struct ContactSample {
  int64_t sample_ns = 0;   // the message's utime
  int64_t publish_ns = 0;  // sample + latency
  Eigen::Vector2d force = Eigen::Vector2d::Zero();  // on the tip, world plane [N]
  bool in_contact = false;
};

class ContactSensorEmulator {
 public:
  ContactSensorEmulator(const ContactSensorSettings& settings, uint64_t seed);

  int64_t periodNs() const { return period_ns_; }
  int64_t latencyNs() const { return latency_ns_; }

  ContactSample sample(int64_t t_ns, const Eigen::Vector2d& true_force);

 private:
  ContactSensorSettings settings_;
  int64_t period_ns_, latency_ns_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
};

}  // namespace softarm::plant
