"""cablekit: modelling, analysis and control of cable-driven robots on Pinocchio."""

import importlib as _importlib
import warnings as _warnings
from pathlib import Path as _Path
from typing import TYPE_CHECKING

# Pinocchio 3.8 imports its collision library under its old name and warns
# about it; the warning is not actionable by cablekit users. Pinocchio is
# imported later, by the first cablekit module that needs it (every one of
# them imports this package first), so the filter is for the whole process.
_warnings.filterwarnings(
    "ignore", "Please update your 'hppfcl'", DeprecationWarning, module="hppfcl"
)

# The subpackages live beside this folder in a source checkout (robots/,
# kinematics/, ... mapped by [tool.setuptools.package-dir]). When Python finds
# this folder first (a command run from the checkout's root), search the
# checkout root for them too, so `python -m cablekit...` works there as well.
_root = _Path(__file__).absolute().parent.parent
if (_root / "pyproject.toml").is_file() and (_root / "robots" / "__init__.py").is_file():
    __path__.append(str(_root))

from cablekit.errors import (  # noqa: E402  (after the __path__ set-up)
    AdmittanceError,
    CablekitError,
    CablekitWarning,
    CableModelError,
    CatenaryError,
    CommandRangeError,
    ConfigurationError,
    FrameDecodeError,
    FrameNotFoundError,
    GimbalLockError,
    HardwareError,
    HardwareTimeout,
    IKError,
    SensorError,
    SolverError,
    SpecError,
    StiffnessError,
    TensionBoundsError,
    TrajectoryError,
    UnknownRobotError,
    URDFError,
    ViewerError,
)

if TYPE_CHECKING:
    from cablekit import robots as robots
    from cablekit.robots import BUNDLED_ROBOTS, Cable, CableRobot, load_robot

__version__ = "0.1.0"

__all__ = [
    "BUNDLED_ROBOTS",
    "Cable",
    "CableRobot",
    "CablekitError",
    "CablekitWarning",
    "CableModelError",
    "CatenaryError",
    "CommandRangeError",
    "ConfigurationError",
    "FrameDecodeError",
    "FrameNotFoundError",
    "GimbalLockError",
    "HardwareError",
    "HardwareTimeout",
    "AdmittanceError",
    "SensorError",
    "SolverError",
    "IKError",
    "SpecError",
    "StiffnessError",
    "TensionBoundsError",
    "TrajectoryError",
    "URDFError",
    "UnknownRobotError",
    "ViewerError",
    "__version__",
    "load_robot",
]

#: Names of cablekit.robots imported on first use: it imports Pinocchio, which
#: neither the errors nor the command line's --help need.
_LAZY = ("BUNDLED_ROBOTS", "Cable", "CableRobot", "load_robot", "robots")


def __getattr__(name: str) -> object:
    """Import :mod:`cablekit.robots` for the lazy names of :data:`__all__`."""
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module = _importlib.import_module("cablekit.robots")
    value = module if name == "robots" else getattr(module, name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """The module's names, the lazy ones included."""
    return sorted({*globals(), *_LAZY})
