# softarm-plant: the simulated arm (SPEC 4). Its `robot` section holds the TRUE
# parameters, deliberately off the controller's nominal config/robot.yaml
# (stiffness +20 %, damping +30 %, actuator gain -10 %, masses +10 %): the
# model mismatch the integral terms of the controllers are there for.
robot:
  segments: 5
  lengths: [0.1, 0.1, 0.1, 0.1, 0.1]                    # L_i [m]
  masses: [0.055, 0.055, 0.055, 0.055, 0.055]           # 0.05 kg + 10 %
  inertias: [0.0, 0.0, 0.0, 0.0, 0.0]                   # [kg m^2]
  stiffness: [0.48, 0.48, 0.48, 0.48, 0.48]             # 0.4 N m/rad + 20 %
  damping: [0.039, 0.039, 0.039, 0.039, 0.039]          # 0.03 N m s/rad + 30 %
  actuator_gain: [0.0036, 0.0036, 0.0036, 0.0036, 0.0036]  # 0.004 N m/kPa - 10 %
  gravity: [0.0, 0.0]                                   # level plane on roller balls
  base: [0.0, 0.0, 0.0]

# The obstacles physically present, which the tip (or every segment tip) can
# touch: the format of the controller's `surfaces`, and its `circle` surface.
# (config/controller.yaml also knows a `wall` at y = 0.12 m; it is left out here
# so the curvature experiment's bending arm moves freely. A scenario that
# follows the wall gives the plant a config with it.)
surfaces:
  - name: circle
    type: circle
    center: [0.35, 0.25]   # [m]
    radius: 0.1            # [m]

plant:
  period: 0.001            # sim period = the controller's period [s]
  seed: 1                  # every noise stream; --seed overrides
  initial:
    q: 0.0                 # [rad]
    dq: 0.0                # [rad/s]
    pressures: 50.0        # p_bias on every chamber [kPa]
  integrator:              # CVODE BDF, direct (LU) linear solver, on [q, dq]
    rtol: 1.0e-6
    atol: 1.0e-5           # q [rad], dq [rad/s]: far below the mocap noise
    max_step: 0.0          # [s], 0 = unlimited
    max_steps: 100000
    linear_solver: schur   # schur (n x n, fast) | dense (SUNDIALS' 2n x 2n LU)
  valves:
    time_constant: 0.02    # first-order lag of each chamber [s]
    p_min: 0.0             # [kPa]
    p_max: 150.0           # [kPa]
  friction:                # of the segments' mass points on the plane
    viscous: 0.02          # [N s/m]
    coulomb: 0.005         # rolling-friction coefficient of the roller balls
    normal_acceleration: 9.81
    regularization_velocity: 1.0e-3   # [m/s]
  contact:
    points: tip            # tip | all_tips
    stiffness: 2000.0      # k_n [N/m]
    damping: 5.0           # d_n [N s/m]
    friction: 0.2          # mu
    regularization_velocity: 1.0e-3   # [m/s]
  mocap:
    rate: 250.0            # [Hz]
    latency: 0.004         # capture -> publish [s]
    position_noise: 2.0e-4 # sigma per axis [m]
    angle_noise: 2.0e-3    # sigma of the in-plane angle [rad]
    dropout: 0.01          # whole frame missing
    occlusion: 0.002       # per body per frame: tracked = false
    body_ids: [-1, 1, 2, 3, 4, 5]   # frames 0..n (-1: the base is not tracked)
    plane: xy
    plane_offset: 0.0      # [m] along the plane normal
  contact_sensor:
    rate: 1000.0           # [Hz]
    latency: 0.0           # [s]
    noise: 0.01            # sigma per axis [N]
    threshold: 0.05        # |force| for the sensor's in_contact flag [N]
  sim:
    reply_timeout: 1.0     # [s] wall time for each valve command in --clock sim
    startup_timeout: 10.0  # [s] for the first one
  lcm:
    url: "udpm://239.255.76.67:7667?ttl=0"
    channel_prefix: SOFTARM_
