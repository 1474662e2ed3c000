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

# In a source checkout the subpackages live beside this folder (robots/,
# kinematics/, ...), and the install maps them into cablekit
# ([tool.setuptools.package-dir]). Python imports this folder itself only when
# the checkout's root comes first on sys.path (python -m / -c run there): say
# so, instead of failing later on a missing subpackage.
_here = _Path(__file__).absolute().parent
if not (_here / "robots").exists() and (_here.parent / "robots" / "__init__.py").is_file():
    raise ImportError(
        f"cablekit was imported from its source folder {_here}, which does not hold its "
        "subpackages (robots/, kinematics/, ... live beside it; the install maps them in). "
        "Run the installed command (.venv/bin/cablekit, or make), run python from another "
        "folder, or use python -P (Python >= 3.11) so the current folder is not searched first."
    )

from cablekit.errors import (  # noqa: E402  (after the source-folder check)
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
    SimulationError,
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
    "SimulationError",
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
