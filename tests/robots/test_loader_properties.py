"""Property tests: any spec or URDF, valid or corrupted, loads into a sound robot or a named error.

Profiles: ``ci`` (100 examples per test, hypothesis' default, the one used when
no profile is loaded) and ``fuzz`` (20x). ``tests/conftest.py`` selects one
with ``HYPOTHESIS_PROFILE``.
"""

import math
import tempfile
import warnings
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import cablekit
from cablekit import CablekitError, CablekitWarning
from cablekit.robots import Cable, bundled_urdf_path

CI_EXAMPLES = 100
settings.register_profile(
    "ci",
    max_examples=CI_EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile("fuzz", settings.get_profile("ci"), max_examples=20 * CI_EXAMPLES)

RELAXED = settings(deadline=None, suppress_health_check=[HealthCheck.too_slow])

BAD_NUMBERS = [
    "nan", "inf", "-inf", "-5", "0", "-0", "1e400", "-1e400", "1e-300", "1e300", "abc", "",
    "1_0", "0x10", "1 2", "1e", "+", " 3 ", "NaN", "infinity",
]  # fmt: skip
ENCODINGS = ["utf-8", "latin-1", "utf-16", "cp1252", "utf-8-sig", "shift_jis"]


def load(*args: object, **kwargs: object) -> cablekit.CableRobot:
    """``load_robot``, with the warning for a non-physical (but PSD) inertia silenced."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CablekitWarning)
        return cablekit.load_robot(*args, **kwargs)  # type: ignore[arg-type]


def check_loaded(robot: cablekit.CableRobot) -> None:
    """The invariants of a robot that loaded: M(neutral) finite, symmetric PSD; lengths finite."""
    q = robot.neutral()
    m = robot.mass_matrix(q)
    assert np.isfinite(m).all(), m
    np.testing.assert_allclose(m, m.T, rtol=1e-9, atol=1e-12)
    scale = max(1.0, float(np.abs(m).max()))
    assert np.linalg.eigvalsh(m).min() >= -1e-9 * scale, np.linalg.eigvalsh(m)
    assert np.isfinite(robot.cable_lengths(q)).all()


# -- corruption of any text --------------------------------------------------------


@st.composite
def corrupted(draw: st.DrawFn, text: str, numbers: list[str]) -> bytes:
    """``text`` encoded, maybe after one corruption: a value, a line, a byte, an encoding."""
    lines = text.split("\n")
    kind = draw(
        st.sampled_from(["none", "number", "delete", "duplicate", "truncate", "flip", "encode"])
    )
    encoding = "utf-8"
    if kind == "number" and numbers:
        old = draw(st.sampled_from(numbers))
        new = draw(st.sampled_from(BAD_NUMBERS) | st.floats().map(repr))
        text = text.replace(old, new, 1)
    elif kind == "delete":
        del lines[draw(st.integers(0, len(lines) - 1))]
        text = "\n".join(lines)
    elif kind == "duplicate":
        i = draw(st.integers(0, len(lines) - 1))
        lines.insert(i, lines[i])
        text = "\n".join(lines)
    elif kind == "truncate":
        text = text[: draw(st.integers(0, len(text)))]
    elif kind == "encode":
        encoding = draw(st.sampled_from(ENCODINGS))
        i = draw(st.integers(0, len(lines) - 1))
        lines.insert(i, draw(st.sampled_from(["# café", "<!-- café ü -->", "# 日本"])))
        text = "\n".join(lines)
    data = text.encode(encoding, errors="replace")
    if kind == "flip" and data:
        i = draw(st.integers(0, len(data) - 1))
        data = data[:i] + bytes([draw(st.integers(0, 255))]) + data[i + 1 :]
    return data


def assert_loads_or_names(path: Path, data: bytes, *load_args: object) -> None:
    path.write_bytes(data)
    try:
        robot = load(path, *load_args)
    except CablekitError as exc:
        assert str(path) in str(exc), f"{type(exc).__name__} does not name {path}: {exc}"
        return
    check_loaded(robot)


# -- URDFs ---------------------------------------------------------------------------

finite = st.floats(-2.0, 2.0, allow_nan=False).map(lambda v: round(v, 3))


@st.composite
def urdfs(draw: st.DrawFn) -> tuple[str, list[str], str]:
    """A valid random tree of 1-4 joints; its numbers (to corrupt) and the last link's name."""
    n = draw(st.integers(1, 4))
    numbers: list[str] = []
    parts = [
        '<robot name="fuzz">',
        '  <link name="base"/>',
        '  <link name="anchor"/>',
        '  <joint name="anchor_fixed" type="fixed">',
        '    <parent link="base"/><child link="anchor"/><origin xyz="0 0 3"/>',
        "  </joint>",
    ]
    kinds = [
        draw(st.sampled_from(["revolute", "prismatic", "continuous", "fixed"])) for _ in range(n)
    ]
    if all(k == "fixed" for k in kinds):
        kinds[0] = "revolute"
    for i, kind in enumerate(kinds, start=1):
        mass = draw(st.floats(0.1, 10.0)).__round__(3)
        a, b, c = (round(draw(st.floats(0.0, 1.0)), 3) for _ in range(3))
        inertia = (b + c, a + c, a + b)
        if sum(inertia) == 0:
            inertia = (1.0, 1.0, 1.0)
        values = [f"{mass}", *(f"{v:.4g}" for v in inertia)]
        numbers += values
        parts += [
            f'  <link name="l{i}">',
            "    <inertial>",
            f'      <origin xyz="{draw(finite)} 0 0"/>',
            f'      <mass value="{values[0]}"/>',
            f'      <inertia ixx="{values[1]}" ixy="0" ixz="0" iyy="{values[2]}" iyz="0" izz="{values[3]}"/>',
            "    </inertial>",
            "  </link>",
        ]
        parent = "base" if i == 1 else f"l{draw(st.integers(1, i - 1))}"
        axis = [draw(finite) for _ in range(3)]
        if not any(axis):
            axis[2] = 1.0
        xyz = f"{draw(finite)} {draw(finite)} {draw(finite)}"
        axis_text = " ".join(map(str, axis))
        numbers += [axis_text, xyz]
        parts += [
            f'  <joint name="j{i}" type="{kind}">',
            f'    <parent link="{parent}"/>',
            f'    <child link="l{i}"/>',
            f'    <origin xyz="{xyz}"/>',
            f'    <axis xyz="{axis_text}"/>',
            '    <limit lower="-1" upper="1" effort="100" velocity="1"/>',
            "  </joint>",
        ]
    parts.append("</robot>")
    return "\n".join(parts) + "\n", numbers, f"l{n}"


@RELAXED
@given(data=st.data())
def test_any_urdf_loads_soundly_or_names_the_file(data: st.DataObject) -> None:
    text, numbers, tip = data.draw(urdfs())
    raw = data.draw(corrupted(text, numbers))
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "fuzz.urdf"
        assert_loads_or_names(path, raw, [Cable("c", ("anchor", tip))])


@RELAXED
@given(data=st.data())
def test_any_urdf_text_loads_soundly_or_raises_a_cablekit_error(data: st.DataObject) -> None:
    text, numbers, tip = data.draw(urdfs())
    raw = data.draw(corrupted(text, numbers))
    source = raw.decode("utf-8", errors="surrogateescape").lstrip() or "<"
    try:
        robot = load(source, [Cable("c", ("anchor", tip))])
    except CablekitError as exc:
        assert str(exc), type(exc)
        return
    check_loaded(robot)


# -- specs ---------------------------------------------------------------------------


@st.composite
def specs(draw: st.DrawFn) -> tuple[str, list[str]]:
    """A valid cdpr6 spec with random values; its numbers (to corrupt)."""
    gravity = round(draw(st.floats(0.0, 20.0)), 3)
    neutral = [draw(finite), draw(finite), round(draw(st.floats(50.0, 250.0)), 2)]
    neutral += [round(draw(st.floats(-1.0, 1.0)), 3) for _ in range(3)]
    count = draw(st.integers(1, 8))
    declare = draw(st.booleans())
    lo = round(draw(st.floats(0.0, 10.0)), 3)
    hi = round(lo + draw(st.floats(1.0, 1e5)), 1)
    numbers = [str(gravity), *(str(v) for v in neutral), str(lo), str(hi)]
    lines = [
        'name = "fuzz"',
        f'urdf = "{bundled_urdf_path("cdpr6")}"',
        *([f"num_cables = {count}"] if declare else []),
        f"gravity = {gravity}",
        f"neutral = [{', '.join(map(str, neutral))}]",
        'euler_joints = ["yaw", "pitch", "roll"]',
        "",
        "[cable_defaults]",
        f"tension_min = {lo}",
        f"tension_max = {hi}",
    ]
    for i in range(count):
        k = i % 6 + 1
        weight = round(draw(st.floats(0.0, 10.0)), 3)
        numbers.append(str(weight))
        lines += ["", "[[cables]]", f'name = "c{i}"', f'route = ["anchor_{k}", "attach_{k}"]']
        lines.append(f"unit_weight = {weight}")
    return "\n".join(lines) + "\n", numbers


@RELAXED
@given(data=st.data())
def test_any_spec_loads_soundly_or_names_the_file(data: st.DataObject) -> None:
    text, numbers = data.draw(specs())
    raw = data.draw(corrupted(text, numbers))
    with tempfile.TemporaryDirectory() as folder:
        assert_loads_or_names(Path(folder) / "fuzz.toml", raw)


@RELAXED
@given(
    robot=st.none() | st.integers() | st.binary(max_size=8) | st.floats() | st.text(max_size=8),
    cables=st.none() | st.text(max_size=4) | st.lists(st.none() | st.integers(), max_size=2),
    gravity=st.floats() | st.integers() | st.text(max_size=3),
)
def test_hostile_arguments_raise_cablekit_errors(
    robot: object, cables: object, gravity: object
) -> None:
    try:
        load(robot, cables, gravity=gravity)
    except CablekitError as exc:
        assert str(exc)
    else:  # pragma: no cover - only a bundled name with cables=() could load
        assert cables in ((), [], "") and not (isinstance(gravity, float) and math.isnan(gravity))
