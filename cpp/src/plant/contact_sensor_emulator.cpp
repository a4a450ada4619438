#include "softarm/plant/contact_sensor_emulator.hpp"

#include <cmath>

#include "seeding.hpp"

namespace softarm::plant {

ContactSensorEmulator::ContactSensorEmulator(const ContactSensorSettings& settings, uint64_t seed)
    : settings_(settings),
      period_ns_(std::llround(1e9 / settings.rate)),
      latency_ns_(std::llround(settings.latency * 1e9)) {
  seedEngine(rng_, seed, kContactSensorStream);
}

ContactSample ContactSensorEmulator::sample(int64_t t_ns, const Eigen::Vector2d& true_force) {
  ContactSample s;
  s.sample_ns = t_ns;
  s.publish_ns = t_ns + latency_ns_;
  const double nx = normal_(rng_), ny = normal_(rng_);
  s.force = true_force + settings_.noise * Eigen::Vector2d(nx, ny);
  s.in_contact = s.force.norm() > settings_.threshold;
  return s;
}

}  // namespace softarm::plant
