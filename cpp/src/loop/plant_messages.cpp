#include "plant_messages.hpp"

namespace softarm::plant_app {

void prepare(softarm::mocap_frame_t& msg, int bodies) {
  msg.num_bodies = bodies;
  msg.bodies.resize(static_cast<size_t>(bodies));
}

void prepare(softarm::plant_state_t& msg, int n) {
  msg.num_segments = n;
  msg.q.resize(static_cast<size_t>(n));
  msg.dq.resize(static_cast<size_t>(n));
  msg.num_chambers = 2 * n;
  msg.pressures.resize(static_cast<size_t>(2 * n));
}

void prepare(softarm::valve_command_t& msg, int n) {
  msg.num_chambers = 2 * n;
  msg.pressures.resize(static_cast<size_t>(2 * n));
}

void toMessage(const plant::MocapSample& sample, int64_t utime, softarm::mocap_frame_t& msg) {
  msg.utime = utime;
  msg.num_bodies = static_cast<int32_t>(sample.bodies.size());
  msg.bodies.resize(sample.bodies.size());
  for (size_t b = 0; b < sample.bodies.size(); ++b) {
    const plant::MocapBodySample& s = sample.bodies[b];
    softarm::mocap_body_t& m = msg.bodies[b];
    m.id = s.id;
    for (int k = 0; k < 3; ++k) m.position[k] = s.position[k];
    for (int k = 0; k < 4; ++k) m.orientation[k] = s.orientation[k];
    m.tracked = s.tracked;
  }
}

void toMessage(const plant::ContactSample& sample, int64_t utime, softarm::contact_sensor_t& msg) {
  msg.utime = utime;
  msg.force[0] = sample.force.x();
  msg.force[1] = sample.force.y();
  msg.in_contact = sample.in_contact;
}

void toMessage(const plant::PlantTruth& truth, int64_t utime, int64_t seq,
               softarm::plant_state_t& msg) {
  const int n = static_cast<int>(truth.q.size());
  prepare(msg, n);
  msg.utime = utime;
  msg.seq = seq;
  for (int i = 0; i < n; ++i) {
    msg.q[static_cast<size_t>(i)] = truth.q[i];
    msg.dq[static_cast<size_t>(i)] = truth.dq[i];
  }
  for (int k = 0; k < 3; ++k) msg.tip[k] = truth.tip[k];
  msg.contact_force[0] = truth.contact_force.x();
  msg.contact_force[1] = truth.contact_force.y();
  msg.in_contact = truth.in_contact;
  msg.penetration = truth.penetration;
  for (int j = 0; j < 2 * n; ++j) msg.pressures[static_cast<size_t>(j)] = truth.pressures[j];
}

}  // namespace softarm::plant_app
