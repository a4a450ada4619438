# SPEC 8, experiment 1 (notes Figs. 11, 12): curvature tracking of the paper's
# reference q̄_i(t) = π/20 − π/24 cos(2π t / 3) on every segment, once without
# and once with the curvature integral I_q (config/controller.yaml:
# controller.curvature.integral_gain), on the plant of config/plant.yaml whose
# true parameters differ from the controller's nominal ones (stiffness +20 %,
# damping +30 %, actuator gain −10 %, masses +10 %).
#   softarm run curvature_tracking      (softarm demo runs it too)
name: curvature_tracking
description: >
  Curvature tracking of the paper's cosine reference without and with the integral term;
  per-segment RMS and E = sqrt(sum RMS_i^2) of the plant's true curvatures.
experiment: curvature
controller: ../controller.yaml
plant: ../plant.yaml
# Free motion, as in the paper's curvature experiment. The plant needs at least
# one obstacle, and the bending arm would cross the circle of config/plant.yaml
# (at q̄ = π/20 + π/24 on every segment): the obstacle is put out of reach
# (the arm is 0.5 m long).
plant_overrides:
  surfaces: [{name: out_of_reach, type: circle, center: [0.0, -2.0], radius: 0.1}]
clock: sim
duration: 12.2
seed: 1
metrics:
  # E over three periods after the first one (the transient from rest).
  window: [3.0, 12.0]
runs:
  - name: without_integral
    tasks:
      - &cosine {at: 0.2, mode: curvature, reference: cosine, offset: pi/20, amplitude: pi/24,
                 period: 3.0, use_integral: false}
  - name: with_integral
    tasks:
      - {<<: *cosine, use_integral: true}
acceptance:
  E_reduction: {baseline: without_integral, improved: with_integral, at_least: 0.1}
