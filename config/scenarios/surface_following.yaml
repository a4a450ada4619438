# SPEC 8, experiment 2 (notes Algorithm 1, Figs. 13, 14): surface following.
# The controller approaches the known first contact point x_0 on an obstacle
# (APPROACHING), detects the contact with its force sensor (→ EXPLORING),
# slides along the surface, pressed onto it by δ, to the target x_t, and holds
# there (→ ARRIVED). Once on the circle of config/controller.yaml (x_0 at −45°,
# x_t at −100°: the contact defaults of that file) and once on its line
# obstacle `wall` (y = 0.12 m). The plant's obstacle is, in each run, the
# controller's own surface (plant_surfaces: one definition of the geometry).
#   softarm run surface_following      (softarm demo runs it too)
name: surface_following
description: >
  Algorithm 1 on the circle and on the wall: contact time, arrival time, contact kept,
  final tangential error, penetration.
experiment: surface
controller: ../controller.yaml
plant: ../plant.yaml
clock: sim
duration: 10.0
seed: 1
# The shipped Cartesian damping D_c = 5 N s/m was tuned against an ideal
# torque source; through the torque filter, the valves and the pressure
# limits the full loop needs D_c = 1 N s/m (see tests/python/test_daemon_closed_loop.py).
controller_overrides:
  controller.impedance.damping: [1.0, 1.0]
runs:
  - name: circle
    plant_surfaces: [circle]
    tasks:
      - {at: 0.2, mode: impedance, surface: circle}   # x_0, x_t: the config's contact defaults
  - name: wall
    plant_surfaces: [wall]
    tasks:
      - {at: 0.2, mode: impedance, surface: wall, x_approach: [0.42, 0.12], x_target: [0.32, 0.12]}
acceptance:
  arrive_within: 8.0          # [s] after the task
  min_contact_fraction: 0.9   # of the EXPLORING time, in true contact
  keep_contact: true          # from ARRIVED to the end of the run
  # max_tangential_error: the controller's contact.epsilon (5 mm) by default
  max_penetration: 0.005      # [m]
