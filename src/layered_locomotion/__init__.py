"""layered_locomotion: modular three-layer locomotion control.

Layers (planner -> centroidal MPC -> whole-body controller -> simulation) are
plugins found through entry points and wired by a multi-rate scheduler.
"""

from layered_locomotion.exceptions import (
    ConfigError,
    LayeredLocomotionError,
    ModelError,
    PluginError,
    SolverError,
)

__version__ = "0.1.0"

__all__ = [
    "ConfigError",
    "LayeredLocomotionError",
    "ModelError",
    "PluginError",
    "SolverError",
    "__version__",
]
