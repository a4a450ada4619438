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
# Gains of this experiment (the shipped controller.yaml: K_c = 20 N/m, D_c = 1 N s/m).
# The plant's elastic mismatch (stiffness +20 %, actuator gain -10 %) needs ~0.9 N
# along the surface at x_t, which only the tangential integral supplies; it winds
# up over the slide and ARRIVED freezes it (SPEC 3: it integrates only while
# EXPLORING). Whatever part of it the tip was still sliding against at arrival
# (the contact's friction, 0.2 x ~0.8 N, regularised: any force creeps) then
# pushes the tip on along the surface until the spring takes it up, F / K_c:
# with K_c = 20 N/m the circle crept ~1 mm/s past x_t for the rest of the run
# (4.7 mm at 10 s, 7 mm at 14 s). A stiffer tangential spring, K_x = 40 N/m (the
# tangent at both targets is close to x), halves that and damps the slow
# creep-friction mode of the integral loop; with it the tip arrives from the
# near side and creeps toward x_t. K_y stays 20 N/m: both approaches run mainly
# along +y into the obstacle and a stiffer y spring hits it harder (5-7 mm
# penetration at K_y = 30-40). D_c = 1.5 N s/m takes the impact down further and
# is still far from the valve limit cycle that D_c = 5 N s/m drives (D_c = 5 was
# tuned against an ideal torque source; see tests/python/test_daemon_closed_loop.py).
controller_overrides:
  controller.impedance.stiffness: [40.0, 20.0]
  controller.impedance.damping: [1.5, 1.5]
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
