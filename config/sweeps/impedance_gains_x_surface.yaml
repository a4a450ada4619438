# SPEC 14: the impedance gains of surface following (Algorithm 1,
# config/scenarios/surface_following.yaml: K_c = diag(40, 20) N/m, D_c = 1.5 N s/m)
# scaled together per axis, on both of its runs (the circle and the wall): does
# the tip still arrive, keep contact, stay within the tangential error and the
# penetration limit? 4 x 3 x 2 surfaces = 24 runs of 10 simulated seconds.
#   softarm sweep impedance_gains_x_surface [--workers N | --scheduler tcp://HOST:PORT]
name: impedance_gains_x_surface
description: >
  Arrival, contact, tangential error and penetration against K_c and D_c, on the circle and the wall.
scenario: ../scenarios/surface_following.yaml
run: [circle, wall]
grid:
  controller_overrides.controller.impedance.stiffness: {scale: [0.5, 1.0, 1.5, 2.0]}
  controller_overrides.controller.impedance.damping: {scale: [0.67, 1.0, 2.0]}
metrics: [arrival_time, contact_time, exploring_contact_fraction, contact_lost_transitions,
          final_tangential_error, final_distance_to_target, max_penetration, final_state]
