# softarm-controller configuration (SPEC 3, 6). Every key is checked at start:
# an unknown key, a missing key, a wrong size or an out-of-range value stops
# the daemon with one line naming the key (exit 2). Lists with one entry per
# segment also accept one number for all segments.

# The controller's nominal model: the robot config, as `softarm identify`
# writes it (relative to this file). An inline `robot:` section works too.
robot_file: robot.yaml

# Obstacle surfaces, by name (tasks name one; contact.surface is the default).
# line: outward normal on the left of a -> b. Shared format with the plant.
surfaces:
  - name: circle
    type: circle
    center: [0.35, 0.25]
    radius: 0.1
  - name: wall
    type: line
    a: [1.0, 0.12]           # outward normal: left of a -> b, i.e. -y (toward the arm)
    b: [0.0, 0.12]

controller:
  rate: 1000.0            # control loop [Hz]
  status_rate: 50.0       # SOFTARM_STATUS [Hz]
  curvature_limit: 3.14   # |q̄_i| a task may ask for [rad]

  estimator:
    body_ids: [-1, 1, 2, 3, 4, 5]   # mocap body of frames 0..5; -1: base not tracked
    base_pose: [0.0, 0.0, 0.0]      # frame 0 when not tracked: x [m], y [m], theta [rad]
    plane: xy
    quaternion_tolerance: 0.001
    measurement_noise: 0.002        # σ of a measured curvature [rad]
    process_noise: 50.0             # white-jerk density [rad/s^3/sqrt(Hz)]

  curvature:                 # τ = K q̄ + D q̄̇ + C q̄̇ + B q̄̈ + G + I_q ∫(q̄ − q)
    integral_gain: 0.2       # I_q [N m/(rad s)]; stable below d ω_1² ≈ 0.5
    integral_limit: 0.5      # anti-windup clamp of ∫(q̄ − q) [rad s]

  impedance:                 # notes Eq. 1
    stiffness: [20.0, 20.0]  # K_c [N/m]
    damping: [1.0, 1.0]      # D_c [N s/m]; much more saturates the valves into a limit cycle
    integral_gain: 10.0      # I_c along n∥ while exploring [N/(m s)]
    integral_limit: 0.1      # [m s]
    null_space:
      enabled: false
      posture: 0.0
      stiffness: 0.0
      damping: 0.0

  contact:                   # Algorithm 1
    surface: circle
    source: force_sensor     # force_sensor | geometry
    x0: [0.42071, 0.17929]   # first contact point x_0: the circle at -45 deg [m]
    x_target: [0.33264, 0.15152]  # target on the surface x_t: the circle at -100 deg [m]
    delta: 0.005             # x_d = x_t − n⊥ δ while exploring [m]
    approach_delta: 0.012    # approach aims this far inside the surface, so the spring reaches it [m]
    epsilon: 0.005           # arrival tolerance along n∥ [m]
    settle_time: 0.5         # ... held in contact this long [s]
    settle_speed: 0.002      # ... with the tip slower than this [m/s]: ARRIVED freezes the
                             # integral, and what a still-sliding tip needed of it carries it on
    contact_lost_time: 0.2   # [s]
    force_on: 0.05           # |f| hysteresis [N]
    force_off: 0.02
    distance_on: 0.0         # geometry source: signed-distance hysteresis [m]
    distance_off: 0.002

  filter:                    # second-order low-pass on τ, exact ZOH at `rate`
    omega_n: 62.83           # [rad/s]
    zeta: 0.7

  actuation:                 # τ_i = α_i (p_a − p_b), α from the robot config
    p_bias: 50.0             # [kPa]
    p_min: 0.0
    p_max: 150.0
    slew_rate: 0.0           # [kPa/s], 0 = off

  safety:
    mocap_timeout: 0.05      # no accepted frame for this long → FAULT [s]
    contact_timeout: 0.1     # no force reading for this long → sensor invalid [s]
    # Time (SPEC 3): every input is judged against the controller's clock
    # (wall: realtime at the tick; sim: the tick's simulated time). A message
    # stamped more than max_clock_skew ahead, or older than its channel's
    # timeout (mocap_timeout, contact_timeout, task_timeout), is rejected and
    # counted; publishers on another host need synchronised clocks (chrony/PTP).
    max_clock_skew: 0.01     # [s], below mocap_timeout / 2
    task_timeout: 1.0        # a task stamped longer ago is refused [s]
    action: vent             # hold (last safe pressures) | vent (p_bias everywhere)
    recovery: automatic      # automatic (fresh mocap) | reset (RESET_FAULT task)
  valves:                    # watching the valve bridge (softarm-valves, docs/VALVES.md)
    # monitor: subscribe SOFTARM_VALVE_STATE; CURVATURE / IMPEDANCE / PRESSURE
    # tasks are refused until a state with pressures read back has arrived,
    # and FAULT when the bridge is stale or a chamber stays away from its
    # setpoint. Wall clock only (a sim-clock daemon with monitor on exits 2).
    monitor: false
    timeout: 0.1             # no state with a read-back for this long → FAULT [s]
    tolerance: 20.0          # |actual − setpoint| beyond this is a deviation [kPa]
    tolerance_time: 0.3      # ... for longer than this → FAULT [s]
