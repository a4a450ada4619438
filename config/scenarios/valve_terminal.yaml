# SPEC 11 / issue 12: the paper's curvature tracking (q̄_i(t) = π/20 − π/24
# cos(2π t / 3), integral on) through the whole hardware chain on the wall
# clock: softarm-controller → SOFTARM_VALVE_CMD → softarm-valves → Modbus TCP →
# the valve-terminal emulator (softarm.emulators.valve_terminal) behaving as a
# Festo CPX with VPPM regulators, then as a VTEM motion terminal →
# SOFTARM_TERMINAL_PRESSURES → softarm-plant, which takes the terminal's
# pressures with no valve lag of its own (the emulator's first-order response
# has the plant's time constant, so the valve dynamics are the direct path's,
# modelled once). The daemon watches the bridge (stale bridge or pressures off
# their setpoints → FAULT). The `direct` run is the same tracking with the
# plant taking SOFTARM_VALVE_CMD itself: E through the chain is compared with it.
#   softarm run valve_terminal
name: valve_terminal
description: >
  Cosine curvature tracking through softarm-valves and the emulated Festo terminals (CPX, VTEM)
  against the direct path; E = sqrt(sum RMS_i^2) of the plant's true curvatures.
experiment: curvature
controller: ../controller.yaml
plant: ../plant.yaml
valve_bridge: ../valves.yaml
plant_overrides:
  surfaces: [{name: out_of_reach, type: circle, center: [0.0, -2.0], radius: 0.1}]
# Real time on a shared machine (every run of this scenario, direct and through
# the chain alike): a 200 Hz loop — the bridge's own rate — whose 5 ms period
# rides through the few-ms stalls such a machine has, and a mocap timeout that
# a whole-machine stall does not turn into a FAULT (the fault timing itself is
# tested in the lockstep).
controller_overrides:
  controller.rate: 200.0
  controller.safety.mocap_timeout: 0.5
clock: wall
duration: 21.2
seed: 1
metrics:
  window: [3.0, 21.0]   # six periods after the first (the transient from rest)
runs:
  - name: direct
    tasks:
      - &cosine {at: 0.2, mode: curvature, reference: cosine, offset: pi/20, amplitude: pi/24,
                 period: 3.0, use_integral: true}
  - name: festo_cpx
    valves: festo_cpx
    tasks: [*cosine]
  - name: festo_vtem
    valves: festo_vtem
    tasks: [*cosine]
acceptance:
  E_within: {reference: direct, runs: [festo_cpx, festo_vtem], fraction: 0.25}
