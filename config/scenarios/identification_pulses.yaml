# SPEC 8, experiment 3: excitation for identification. Pulse trains of
# differential chamber pressure, one segment at a time, in the daemon's
# PRESSURE task mode (the pressures pass the controller's limits unchanged and
# go to the valves). The log holds the standard channels — SOFTARM_VALVE_CMD
# (mode PRESSURE), SOFTARM_MOCAP, SOFTARM_PLANT_STATE (the plant's true q to
# compare a fit with) — which is what `softarm identify LOG` reads to fit K, D
# (and α) of the plant's true arm (config/plant.yaml).
#   softarm run identification_pulses
name: identification_pulses
description: >
  Per-segment pulse trains (±40 kPa differential around p_bias, 1 s on, 1 s off, two
  per segment, alternating sign) through the daemon in PRESSURE mode.
experiment: identification
controller: ../controller.yaml
plant: ../plant.yaml
# Free motion (a contact force would bias the fit): the plant needs an
# obstacle, this one is out of the 0.5 m arm's reach.
plant_overrides:
  surfaces: [{name: out_of_reach, type: circle, center: [0.0, -2.0], radius: 0.1}]
clock: sim
duration: 20.4
seed: 1
runs:
  - name: pulses
    tasks:
      - {at: 0.2, mode: pressure_pulses, segments: [1, 2, 3, 4, 5], amplitude: 40.0, width: 1.0,
         gap: 1.0, count: 2, alternate: true}
acceptance:
  pressures_applied: true     # every pulse reached the valves as commanded
  min_peak_response: 0.1      # [rad] each segment moved under its own pulses
  no_fault: true
