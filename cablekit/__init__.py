"""cablekit: modelling, analysis and control of cable-driven robots on Pinocchio."""

import warnings as _warnings
from pathlib import Path as _Path

# Pinocchio 3.8 imports its collision library under its old name and warns
# about it; the warning is not actionable by cablekit users.
with _warnings.catch_warnings():
    _warnings.filterwarnings("ignore", "Please update your 'hppfcl'", DeprecationWarning)
    import pinocchio as _pinocchio  # noqa: F401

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
    SpecError,
    StiffnessError,
    TensionBoundsError,
    TrajectoryError,
    UnknownRobotError,
    URDFError,
    ViewerError,
)
from cablekit.robots import BUNDLED_ROBOTS, Cable, CableRobot, load_robot  # noqa: E402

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
