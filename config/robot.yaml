# The nominal demo arm of SPEC section 8: five bidirectional segments moving in
# a level plane on roller balls (gravity zero). A stand-in for the paper's arm;
# `softarm identify` writes a file of this form from pulse-train responses.
robot:
  segments: 5
  lengths: [0.1, 0.1, 0.1, 0.1, 0.1]            # L_i [m]
  masses: [0.05, 0.05, 0.05, 0.05, 0.05]        # mu_i [kg], at each chord midpoint
  inertias: [0.0, 0.0, 0.0, 0.0, 0.0]           # I_i [kg m^2] about the mass point
  stiffness: [0.4, 0.4, 0.4, 0.4, 0.4]          # k_i [N m / rad]
  damping: [0.03, 0.03, 0.03, 0.03, 0.03]       # d_i [N m s / rad]
  actuator_gain: [0.004, 0.004, 0.004, 0.004, 0.004]  # alpha_i [N m / kPa]
  gravity: [0.0, 0.0]                           # in the world plane [m/s^2]
  base: [0.0, 0.0, 0.0]                         # x0 [m], y0 [m], theta0 [rad]
