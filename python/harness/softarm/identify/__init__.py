"""Parameter identification from pulse-train responses (SPEC 8.3).

    train = softarm.identify.pulse_train(5, duration=12.0, seed=1)
    train.write_csv("pulses.csv")          # softarm-plant --clock offline --pressures
    ...                                    # or PRESSURE tasks: train.task_commands(t0)
    result = softarm.identify.identify("run.lcmlog", "config/robot.yaml")
    softarm.identify.write_robot_config(result, "robot_identified.yaml")

With lengths and masses known, k_i, d_i and α_i of every segment come from
the full coupled dynamics: an equation-error regression on the smoothed
mocap trajectory as the start, then an output-error fit through the plant
simulator (see output_error.py for why that is well posed and how the
intervals are computed). The CLI is `softarm identify`.
"""

from softarm.identify.arm import Arm
from softarm.identify.errors import IdentificationError
from softarm.identify.excitation import PulseTrain, pulse_train
from softarm.identify.identification import identify
from softarm.identify.record import Record, read_log, record_from_simulation, write_simulation_log
from softarm.identify.report import format_report, robot_yaml, write_robot_config
from softarm.identify.result import Estimate, IdentificationResult

__all__ = ["Arm", "Estimate", "IdentificationError", "IdentificationResult", "PulseTrain", "Record",
           "format_report", "identify", "pulse_train", "read_log", "record_from_simulation",
           "robot_yaml", "write_robot_config", "write_simulation_log"]
