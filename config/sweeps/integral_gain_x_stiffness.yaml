# SPEC 14: how much curvature integral I_q (config/controller.yaml:
# controller.curvature.integral_gain, shipped 0.2) the cosine tracking of
# config/scenarios/curvature_tracking.yaml (run with_integral) wants, and how
# robust that is to the plant's stiffness mismatch. The plant's true stiffness
# (config/plant.yaml: 0.48 N m/rad, +20 % on the controller's nominal 0.4) is
# scaled per segment: 0.8333 is no mismatch, 1.25 is +50 %. Two noise seeds per
# point: 6 x 5 x 2 = 60 runs of 12.2 simulated seconds.
#   softarm sweep integral_gain_x_stiffness [--workers N | --scheduler tcp://HOST:PORT]
name: integral_gain_x_stiffness
description: >
  E (RMS curvature error over three periods) against I_q and the plant's stiffness mismatch.
scenario: ../scenarios/curvature_tracking.yaml
run: with_integral
grid:
  controller_overrides.controller.curvature.integral_gain: [0.0, 0.05, 0.1, 0.2, 0.3, 0.4]
  plant_overrides.robot.stiffness: {scale: [0.8333, 0.9, 1.0, 1.1, 1.25]}
seeds: [1, 2]
metrics: [E, rms, max_abs_error, final_integral_q, faults]
acceptance:
  # [rad]: the demo's with_integral run (I_q = 0.2, the shipped mismatch) has E = 0.071,
  # without the integral 0.110: the check tells which gains keep the integral's gain.
  max_E: 0.08
