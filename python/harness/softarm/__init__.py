"""softarm: controller stack for a planar pneumatic PCC soft arm.

The math lives in the C++ core; this package reaches it through the pybind11
module ``softarm._core`` and adds the harness, CLI and tools around it.
"""

from softarm._core import ConfigError, Model

__all__ = ["ConfigError", "Model"]
__version__ = "0.1.0"
