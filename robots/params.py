"""Parameter sets of the bundled robots.

These numbers are the single source of the URDF files in ``urdf/`` and the
robot specs in ``robots/specs/``: change a value here and run
``make urdf`` (``python -m cablekit.robots.generate``) to regenerate both.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from cablekit.robots.platform import Orientation, PlatformBody

Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]

__all__ = ["ARM8", "CDPR6", "COGIRO8", "ArmParams", "PlatformParams"]


@dataclass(frozen=True)
class PlatformParams:
    """A 6-DOF platform hung from cables (x, y, z, yaw, pitch, roll chain).

    Attributes:
        name: Robot name.
        anchors: World positions of the cable anchors (winch ends) [m].
        attachments: Platform-frame positions of the cable attachments [m].
        mass: Platform mass [kg].
        com: Centre of mass in the platform frame [m].
        inertia: Rotational inertia about the centre of mass [kg m^2].
        gravity: Magnitude of gravity, along world -z [m/s^2].
        unit_weight: Cable weight per unit length [N/m].
        ea: Cable axial stiffness E*A [N]; ``math.inf`` for inextensible.
        tension_min: Lower tension bound [N].
        tension_max: Upper tension bound [N].
        neutral: Rest configuration [x, y, z, yaw, pitch, roll] [m, rad].
        translation_limit: Bounds on x, y and z [m].
        notes: Where the numbers come from.
        orientation: The rotation joints after x, y, z (``Orientation.ZYX``:
            yaw, pitch, roll).
    """

    name: str
    anchors: tuple[Vec3, ...]
    attachments: tuple[Vec3, ...]
    mass: float
    com: Vec3
    inertia: Mat3
    gravity: float
    unit_weight: float
    ea: float
    tension_min: float
    tension_max: float
    neutral: tuple[float, ...]
    translation_limit: tuple[Vec3, Vec3]
    notes: str = ""
    orientation: Orientation = Orientation.ZYX

    @property
    def body(self) -> PlatformBody:
        """The part of these parameters the URDF is written from."""
        return PlatformBody(
            name=self.name,
            anchors=self.anchors,
            attachments=self.attachments,
            mass=self.mass,
            com=self.com,
            inertia=self.inertia,
            translation_limit=self.translation_limit,
            orientation=self.orientation,
        )


CDPR6 = PlatformParams(
    name="cdpr6",
    anchors=(
        (-250.0, 0.0, 210.0),
        (-125.0, -215.0, 210.0),
        (125.0, -215.0, 210.0),
        (250.0, 0.0, 210.0),
        (125.0, 215.0, 210.0),
        (-125.0, 215.0, 210.0),
    ),
    attachments=(
        (0.0, 5.0, -2.0),
        (-4.3, 2.5, 2.0),
        (-4.3, -2.5, -2.0),
        (0.0, -5.0, 2.0),
        (4.3, -2.5, -2.0),
        (4.3, 2.5, 2.0),
    ),
    mass=1200.0,
    com=(0.0, 0.0, 0.0),
    inertia=((340.0, 0.0, 0.0), (0.0, 340.0, 0.0), (0.0, 0.0, 340.0)),
    gravity=9.8,
    unit_weight=3.7,
    ea=math.inf,
    tension_min=0.0,
    tension_max=1.0e5,
    # Near the seed circle's start, roll = -pi as in the paper: wrench-feasible
    # (at the centre x = y = 0 the length Jacobian's condition number is 1.3e4
    # and the straight-line tensions would be +-250 kN, some negative).
    neutral=(20.0, 23.0, 150.0, 0.0, 0.0, -math.pi),
    translation_limit=((-300.0, -300.0, -50.0), (300.0, 300.0, 300.0)),
    notes="Yan & Shang, J. USTC 45(7), 2015.",
)

COGIRO8 = PlatformParams(
    name="cogiro8",
    anchors=(
        (-7.1775, -5.4361, 5.3911),
        (-7.4594, -5.1504, 5.3999),
        (-7.3911, 5.1940, 5.3976),
        (-7.1026, 5.4753, 5.4094),
        (7.2398, 5.3759, 5.4093),
        (7.5208, 5.0851, 5.4200),
        (7.4461, -5.2539, 5.3874),
        (7.1608, -5.5342, 5.3973),
    ),
    attachments=(
        (0.5032, -0.4928, 0.0),
        (-0.5097, 0.3508, 0.9976),
        (-0.5032, -0.2700, 0.0),
        (0.4960, 0.3561, 0.9996),
        (-0.5032, 0.4928, 0.0),
        (0.4998, -0.3404, 0.9991),
        (0.5021, 0.2750, -0.0007),
        (-0.5045, -0.3463, 0.9976),
    ),
    mass=91.058,
    com=(-0.034, -0.013, 0.264),
    inertia=(
        (36.598, -0.453, 3.012),
        (-0.453, 35.982, -1.539),
        (3.012, -1.539, 25.439),
    ),
    gravity=9.81,
    # CoGiRo's cables are ~4 mm Dyneema: about 0.1 N/m, EA about 1e5 N; the
    # redundant-robot study of the CDPR issue documents its own choice.
    unit_weight=0.1,
    ea=1.0e5,
    tension_min=100.0,
    tension_max=5000.0,
    neutral=(0.0, 0.0, 2.0, 0.0, 0.0, 0.0),
    translation_limit=((-7.0, -5.0, 0.0), (7.0, 5.0, 5.4)),
    notes="LIRMM CoGiRo as published in CASPR's SCDM model data.",
)


@dataclass(frozen=True)
class ArmParams:
    """The 8-DOF variable-stiffness arm of seed 002 (4 universal-joint modules).

    Attributes:
        name: Robot name.
        modules: Number of universal-joint modules.
        link_length: Distance between consecutive joint centres, L [m].
        link_mass: Mass of each link [kg] (centre of mass at L/2).
        link_radius: Radius of the solid cylinder used for the link's
            rotational inertia [m] (an assumption: the seed gives none).
        disc_offset: Distance h of a disc from its joint centre [m].
        hole_radius: Radius r of the cable holes on a disc [m].
        cables_per_module: Cables anchored in each module.
        joint_limit: Symmetric joint limit [rad].
        joint_order: Per module, the axes of its two revolutes, in q order.
        gravity: Magnitude of gravity, along base -z [m/s^2].
        ea: Cable axial stiffness E*A [N].
        l_drive: Cable run from the lead screw to the base disc [m].
        tension_min: Lower tension bound [N].
        tension_max: Upper tension bound [N].
        unit_weight: Cable weight per unit length [N/m] (negligible here).
        buses: The CAN buses of the drives (C610 ESCs), in order.
        bitrate: Every CAN bus' bitrate [bit/s].
        drives_per_bus: Drives per bus, ESC 1..n; cables fill the buses in order.
        sensor_lines: RS485 lines of the tension sensors (one per CAN bus: 6 sensors
            a line, 72.7 Hz each at 115 200 baud; one line would give 36 Hz).
        sensor_baud: Every RS485 line's baud rate [bit/s].
        lead_mm: Cable travel per output-shaft turn of each lead screw [mm].
        gear: Rotor turns per output-shaft turn (M2006 P36) [-].
    """

    name: str = "arm8"
    modules: int = 4
    link_length: float = 0.104
    link_mass: float = 0.118
    link_radius: float = 0.025
    disc_offset: float = 0.020
    hole_radius: float = 0.018
    cables_per_module: int = 3
    joint_limit: float = 0.6109
    joint_order: tuple[tuple[str, str], ...] = field(
        default=(("yaw", "pitch"), ("pitch", "yaw"), ("yaw", "pitch"), ("pitch", "yaw"))
    )
    gravity: float = 9.81
    ea: float = 2.8e4
    l_drive: float = 0.5
    tension_min: float = 1.0
    tension_max: float = 800.0
    unit_weight: float = 0.0
    buses: tuple[str, ...] = ("can0", "can1")
    bitrate: int = 1_000_000
    drives_per_bus: int = 6
    sensor_lines: int = 2
    sensor_baud: int = 115_200
    lead_mm: float = 1.0
    gear: float = 36.0

    def hole_angle(self, module: int, j: int) -> float:
        """Angle beta [rad] of cable ``m{module}_c{j}`` (module 1-based)."""
        return math.radians(30.0 * (module - 1) + 120.0 * j)

    def hole_index(self, module: int, j: int) -> int:
        """Index of that cable's hole on a disc: beta = 30 deg * index."""
        return (module - 1) + 4 * j


ARM8 = ArmParams()
