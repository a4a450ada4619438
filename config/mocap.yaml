# softarm-mocap configuration (docs/MOCAP.md, SPEC 11). Every key is checked at
# start: an unknown key, a missing key, a wrong type or an out-of-range value
# stops the bridge with one line naming the key (exit 2).

# vicon | optitrack | qualisys | vrpn (libmotioncapture) | mock | replay
backend: optitrack

# The mocap server's address: REQUIRED for vicon, optitrack, qualisys and vrpn,
# there is no default. Write your lab's server here; 127.0.0.1 is a server on
# this host (e.g. Motive streaming to loopback).
hostname: 127.0.0.1

# Passed to libmotioncapture's connect() as they are (as strings), e.g.
#   optitrack: interface_ip (the local interface to receive on), port_command (1510)
#   qualisys:  port (22222)
#   vicon:     enable_objects
#   mock:      rigid_bodies "name(x,y,z,qw,qx,qy,qz);...", frequency [Hz]
options: {}

# backend: replay only: re-publish a recorded lcmlog's frames, re-stamped on
# this host's clock at their recorded spacing (bench tests without the arm).
# replay: {log: run.lcmlog, channel: SOFTARM_MOCAP, loop: false}

# Rig rigid-body name -> SOFTARM_MOCAP body id: the ids of the daemon's
# controller.estimator.body_ids (frames 0..n). The base may be left out (the
# daemon then takes its pose from controller.estimator.base_pose).
# marker_to_segment (optional): the segment frame in the marker body's frame,
# after the axis change: translation [m] and rotation (unit quaternion w,x,y,z).
bodies:
  segment1: {id: 1}
  segment2: {id: 2}
  segment3: {id: 3}
  segment4: {id: 4}
  segment5: {id: 5}

# Rig axes -> the arm's: identity | y_up_to_z_up (OptiTrack's Y-up to Z-up) | a 3x3
# rotation matrix (rows: our x, y, z in rig coordinates).
rotation: y_up_to_z_up
scale: 1.0                 # rig length unit -> m (0.001 for a rig in mm)
plane: xy                  # the daemon's controller.estimator.plane
reference_angle: 0.0       # a straight arm's in-plane angle: the daemon's base_pose[2] [rad]

latency: 0.0               # subtracted from the receipt stamp [s] (the rig's known latency)
startup_timeout: 5.0       # every configured body seen within this, else exit 1 [s]
frame_timeout: 1.0         # no frame for this long: the connection is lost [s]
connect_timeout: 5.0       # a connection not made within this is lost [s]
reconnect:
  initial_delay: 0.1       # back-off doubles from here ... [s]
  max_delay: 5.0           # ... to here [s]
report:
  period: 1.0              # console line and SOFTARM_MOCAP_STATUS [s]
  gap: 0.05                # an interval between frames longer than this is a gap [s]
lcm:
  url: "udpm://239.255.76.67:7667?ttl=0"
  channel_prefix: SOFTARM_

# Per body [rad]: rotation about the plane's normal that makes the straight arm
# read reference_angle. `softarm mocap-zero` rewrites this block.
zero_offsets: {}
