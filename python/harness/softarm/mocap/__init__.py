"""softarm-mocap: the motion-capture bridge (SPEC 11, docs/MOCAP.md).

A lab's mocap system (libmotioncapture: vicon, optitrack, qualisys, vrpn, or its
mock) or a recorded lcmlog in, one SOFTARM_MOCAP frame per frame out, stamped
on receipt; the bridge's own state on SOFTARM_MOCAP_STATUS.

config      the config file, read strictly (errors name the key)
transforms  axes, scale, marker → segment, zero offsets
sources     libmotioncapture and replay sources
bridge      the loop
cli         `softarm-mocap --config FILE [--lcm-url URL]`
zero        `softarm mocap-zero`: the offsets that make a straight arm read q = 0
"""

from softarm.mocap.config import MocapConfig, MocapConfigError, load_config

__all__ = ["MocapConfig", "MocapConfigError", "load_config"]
