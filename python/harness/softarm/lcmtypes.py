"""The LCM message types of SPEC 5 (package ``softarm``), generated from
lcmtypes/*.lcm by lcm-gen at build time and installed as modules of this
package (``softarm.mocap_frame_t`` ...). They encode and decode with the PyPI
``lcm`` runtime::

    import lcm
    from softarm.lcmtypes import mocap_frame_t
    frame = mocap_frame_t.decode(data)

JAR is the Java types jar for lcm-spy (``softarm spy``).
"""

from pathlib import Path

from softarm.contact_sensor_t import contact_sensor_t
from softarm.contact_transition_t import contact_transition_t
from softarm.controller_startup_t import controller_startup_t
from softarm.controller_status_t import controller_status_t
from softarm.estop_t import estop_t
from softarm.input_channel_status_t import input_channel_status_t
from softarm.mocap_body_t import mocap_body_t
from softarm.mocap_bridge_status_t import mocap_bridge_status_t
from softarm.mocap_frame_t import mocap_frame_t
from softarm.plant_state_t import plant_state_t
from softarm.recorder_ack_t import recorder_ack_t
from softarm.sim_clock_t import sim_clock_t
from softarm.task_command_t import task_command_t
from softarm.terminal_pressures_t import terminal_pressures_t
from softarm.valve_command_t import valve_command_t
from softarm.valve_state_t import valve_state_t
from softarm.valves_startup_t import valves_startup_t

import softarm as _package

# lcm-gen's code refers to nested types as `softarm.mocap_body_t.<method>`, i.e.
# it expects the package attribute to be the class (its own __init__.py, not
# installed here, rebinds them so). Bind every type the same way.
for _type in (contact_sensor_t, contact_transition_t, controller_startup_t, controller_status_t,
              estop_t, input_channel_status_t, mocap_body_t, mocap_bridge_status_t, mocap_frame_t,
              plant_state_t, recorder_ack_t, sim_clock_t, task_command_t, terminal_pressures_t,
              valve_command_t, valve_state_t, valves_startup_t):
    setattr(_package, _type.__name__, _type)
del _type

JAR = Path(__file__).resolve().parent / "share" / "softarm_lcmtypes.jar"

__all__ = [
    "JAR",
    "contact_sensor_t",
    "contact_transition_t",
    "controller_startup_t",
    "controller_status_t",
    "estop_t",
    "input_channel_status_t",
    "mocap_body_t",
    "mocap_bridge_status_t",
    "mocap_frame_t",
    "plant_state_t",
    "recorder_ack_t",
    "sim_clock_t",
    "task_command_t",
    "terminal_pressures_t",
    "valve_command_t",
    "valve_state_t",
    "valves_startup_t",
]
