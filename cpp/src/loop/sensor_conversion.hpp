// Decoded sensor messages → the Controller's inputs: what softarm-controller
// does to a SOFTARM_MOCAP / SOFTARM_CONTACT payload before the Controller
// judges it, shared by the daemon's input channels and the in-process closed
// loop (closed_loop.hpp), so both hand the Controller the same values.
#pragma once

#include "softarm/contact_sensor_t.hpp"
#include "softarm/controller.hpp"
#include "softarm/mocap_frame_t.hpp"

namespace softarm::daemon {

// out.bodies must have capacity for m.num_bodies (the daemon reserves
// kMaxMocapBodies): then nothing allocates.
void toMocapFrame(const softarm::mocap_frame_t& m, MocapFrame& out);
void toContactReading(const softarm::contact_sensor_t& m, ContactReading& out);

}  // namespace softarm::daemon
