"""softarm: controller stack for a planar pneumatic PCC soft arm.

The math lives in the C++ core; this package reaches it through the pybind11
module ``softarm._core`` and adds the harness, CLI and tools around it.
"""

from softarm._core import ConfigError, Model, load_robot_config
from softarm._core import MocapEstimator, MocapRejection
from softarm._core import CurvatureController, CurvatureReference, PressureMapping, TorqueFilter
from softarm._core import ContactConfig, ContactSource, ContactState, ContactStateMachine
from softarm._core import ImpedanceController, ImpedanceGains, Surface, SurfacePoint

__all__ = ["ConfigError", "Model", "load_robot_config"]
__all__ += ["MocapEstimator", "MocapRejection"]
__all__ += ["CurvatureController", "CurvatureReference", "PressureMapping", "TorqueFilter"]
__all__ += ["ContactConfig", "ContactSource", "ContactState", "ContactStateMachine"]
__all__ += ["ImpedanceController", "ImpedanceGains", "Surface", "SurfacePoint"]
from softarm._core import Controller, commissioning_problem, config_hash
__all__ += ["Controller", "commissioning_problem", "config_hash"]
from softarm.simulate import Simulation, simulate  # noqa: E402 (needs _core)
from softarm import lcmtypes  # noqa: E402,F401 (binds softarm.<type>_t to the LCM classes)
__all__ += ["Simulation", "simulate"]
from softarm.closed_loop import closed_loop  # noqa: E402 (the function: softarm.closed_loop(scenario, ...))
__all__ += ["closed_loop"]
from importlib.metadata import version as _version  # noqa: E402

# One version: the package metadata's, which pyproject.toml takes from CMakeLists.txt's
# project(softarm VERSION ...), the same the binaries' --version print (softarm_version.hpp).
__version__ = _version("softarm")
