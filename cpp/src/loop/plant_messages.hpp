// The plant's outputs as LCM messages (lcmtypes/, package softarm). `utime` is
// the message time in the clock of the mode: sim time in sim and offline
// modes, the wall clock (µs since the epoch) in wall mode.
#pragma once

#include <cstdint>

#include "softarm/contact_sensor_t.hpp"
#include "softarm/mocap_frame_t.hpp"
#include "softarm/plant/plant.hpp"
#include "softarm/plant_state_t.hpp"
#include "softarm/sim_clock_t.hpp"
#include "softarm/valve_command_t.hpp"

namespace softarm::plant_app {

// Sizes the messages' arrays once for an arm of n segments and `bodies` mocap bodies.
void prepare(softarm::mocap_frame_t& msg, int bodies);
void prepare(softarm::plant_state_t& msg, int n);
void prepare(softarm::valve_command_t& msg, int n);

void toMessage(const plant::MocapSample& sample, int64_t utime, softarm::mocap_frame_t& msg);
void toMessage(const plant::ContactSample& sample, int64_t utime, softarm::contact_sensor_t& msg);
void toMessage(const plant::PlantTruth& truth, int64_t utime, int64_t seq,
               softarm::plant_state_t& msg);

}  // namespace softarm::plant_app
