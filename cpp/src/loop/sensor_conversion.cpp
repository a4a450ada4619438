#include "sensor_conversion.hpp"

namespace softarm::daemon {

void toMocapFrame(const softarm::mocap_frame_t& m, MocapFrame& out) {
  out.utime = m.utime;
  out.bodies.resize(static_cast<size_t>(m.num_bodies));  // within the reserved capacity
  for (int b = 0; b < m.num_bodies; ++b) {
    const softarm::mocap_body_t& in = m.bodies[static_cast<size_t>(b)];
    MocapBody& body = out.bodies[static_cast<size_t>(b)];
    body.id = in.id;
    body.position = {in.position[0], in.position[1], in.position[2]};
    body.orientation = {in.orientation[0], in.orientation[1], in.orientation[2], in.orientation[3]};
    body.tracked = in.tracked;
  }
}

void toContactReading(const softarm::contact_sensor_t& m, ContactReading& out) {
  out.utime = m.utime;
  out.force = {m.force[0], m.force[1]};
  out.in_contact = m.in_contact;
}

}  // namespace softarm::daemon
