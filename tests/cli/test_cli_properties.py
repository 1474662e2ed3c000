"""Property: generated argument lists of the light subcommands exit 0 iff valid, else 2, never raise.

Each generated command line carries the verdict of a small oracle written
here, independently of the code under test: ``OK`` (must exit 0), ``BAD``
(must exit 2 with one ``cablekit: error:`` line or argparse's usage error)
or ``EDGE`` (finite but extreme: 0 or 2, either is fine). Whatever the
verdict, ``cablekit.cli.main`` must not raise (but ``SystemExit`` from
argparse), print a traceback or report an internal error.

``HYPOTHESIS_PROFILE=fuzz`` runs 20 times the examples of the default ``ci``.
"""

import contextlib
import io
import os
import shutil
from collections.abc import Iterator
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cablekit.cli import main

CI_EXAMPLES = 100
settings.register_profile(
    "ci",
    max_examples=CI_EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
settings.register_profile(
    "fuzz",
    max_examples=20 * CI_EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

OK, EDGE, BAD = 0, 1, 2  #: verdicts, ordered: the worst token decides

#: Number tokens by verdict for a strictly positive, moderate quantity.
POSITIVE = {
    OK: ["1", "0.5", "2", "3e0"],
    EDGE: ["1e300", "1e-300"],
    BAD: ["nan", "inf", "-inf", "-1", "0", "abc", "", "1,2", "0x10"],
}
#: Number tokens for a signed distance.
DISTANCE = {
    OK: ["1", "-2", "0.25", "0"],
    EDGE: ["1e300", "1e-300", "-1e-300"],
    BAD: ["nan", "inf", "-inf", "abc", "", "--"],
}

#: Scratch folder of the runs (a module-level tmp path: hypothesis re-uses the fixture).
SCRATCH = Path(os.environ.get("TMPDIR", "/tmp")) / f"cablekit-cli-properties-{os.getpid()}"


def _files() -> dict[str, Path]:
    SCRATCH.mkdir(parents=True, exist_ok=True)
    blocker = SCRATCH / "file.txt"
    blocker.write_text("")
    fixed = SCRATCH / "fixed.urdf"
    fixed.write_text(
        '<robot name="fixed"><link name="base"/><link name="tip"/>'
        '<joint name="j" type="fixed"><parent link="base"/><child link="tip"/></joint></robot>'
    )
    latin = SCRATCH / "latin.toml"
    latin.write_bytes('# café\nname = "x"\n'.encode("latin-1"))
    return {"blocker": blocker, "fixed": fixed, "latin": latin}


def number(kind: dict[int, list[str]]) -> st.SearchStrategy[tuple[int, str]]:
    return st.sampled_from([(verdict, tok) for verdict, toks in kind.items() for tok in toks])


def output_file(suffix: str) -> st.SearchStrategy[tuple[int, str]]:
    good = [(OK, str(SCRATCH / f"out{suffix}")), (OK, str(SCRATCH / "new" / f"out{suffix}"))]
    bad = [
        (BAD, ""),
        (BAD, str(SCRATCH)),  # a folder
        (BAD, str(SCRATCH / "file.txt" / f"out{suffix}")),  # under a regular file
        (BAD, f"/proc/out{suffix}"),
    ]
    return st.sampled_from(good + bad)


@st.composite
def options(draw, spec: dict[str, st.SearchStrategy[tuple[int, str]]], required: set[str]):
    """Draw ``--name value`` pairs (optional ones maybe left out, required ones maybe dropped)."""
    verdict, argv = OK, []
    for name, values in spec.items():
        present = draw(st.booleans()) if name not in required else draw(st.integers(0, 9)) > 0
        if not present:
            verdict = max(verdict, BAD if name in required else OK)
            continue
        v, token = draw(values)
        verdict = max(verdict, v)
        argv.append(f"--{name}={token}")  # "=": a token such as "-1" is a value, not an option
    return verdict, argv


@st.composite
def scurve(draw):
    spec = {
        "distance": number(DISTANCE),
        "vmax": number(POSITIVE),
        "amax": number(POSITIVE),
        "jmax": number(POSITIVE),
        "dt": st.sampled_from([(OK, "1e-3"), (OK, "0.01"), (BAD, "0"), (BAD, "nan"), (BAD, "-1")]),
        "csv": output_file(".csv"),
        "plot": st.sampled_from([(BAD, str(SCRATCH / "p.xyz")), (BAD, str(SCRATCH / "noext"))]),
        "method": st.sampled_from([(OK, "convolution"), (OK, "polynomial"), (BAD, "magic")]),
    }
    spec = {k: v for k, v in spec.items() if k != "plot" or draw(st.integers(0, 4)) == 0}
    verdict, argv = draw(options(spec, {"distance", "vmax", "amax", "jmax", "csv"}))
    return verdict, ["plan", "scurve", *argv]


@st.composite
def selftest(draw):
    spec = {
        "duration": st.sampled_from(
            [(OK, "0.001"), (OK, "0.003"), (EDGE, "3600.5")]
            + [(BAD, t) for t in ("nan", "inf", "-inf", "-1", "0", "1e9", "x")]
        ),
        "current": st.sampled_from(
            [(OK, "0.5"), (OK, "2")] + [(BAD, t) for t in ("nan", "inf", "0", "-1", "11", "?")]
        ),
    }
    verdict, argv = draw(options(spec, set()))
    if verdict == EDGE:  # above the 3600 s cap: refused
        verdict = BAD
    esc = draw(
        st.lists(st.sampled_from([(OK, "1"), (OK, "3"), (BAD, "0"), (BAD, "9")]), max_size=3)
    )
    if esc:
        argv += ["--esc", *[tok for _, tok in esc]]
        verdict = max([verdict] + [v for v, _ in esc])
        if len({tok for _, tok in esc}) < len(esc):
            verdict = max(verdict, EDGE)  # a repeated ESC id: refused or tolerated
    return verdict, ["hw", "selftest", *argv]


@st.composite
def info(draw):
    names = st.sampled_from(
        [(OK, "arm8"), (OK, "cdpr6"), (OK, "cogiro8")]
        + [(BAD, n) for n in ("nope", "", str(SCRATCH), str(SCRATCH / "missing.urdf"))]
        + [(BAD, str(SCRATCH / n)) for n in ("fixed.urdf", "latin.toml", "file.txt")]
    )
    robots = draw(st.lists(names, max_size=3))
    return max([OK] + [v for v, _ in robots]), ["info", *[n for _, n in robots]]


#: nq of each ``view`` robot and a joint value outside every joint limit.
VIEW_NQ = {"cdpr": 6, "cogiro": 6, "arm": 8}


@st.composite
def view(draw):
    verdict, robot = draw(st.sampled_from([(OK, r) for r in VIEW_NQ] + [(BAD, "nope")]))
    argv = ["view", robot]
    if draw(st.booleans()):
        nq = VIEW_NQ.get(robot, 6)
        count = draw(st.sampled_from([nq, nq, nq - 1, nq + 1]))
        bad = draw(st.sampled_from([None, None, "nan", "1e9", "x"]))
        values = ["0"] * count
        if robot == "cdpr":  # its neutral z is 150
            values[2:3] = ["150"][: max(0, count - 2)]
        if robot == "cogiro":
            values[2:3] = ["2"][: max(0, count - 2)]
        if bad is not None and values:
            values[-1] = bad
        argv += ["--q", *values] if values else []
        if count != nq or bad is not None:
            verdict = BAD
    html = draw(
        st.sampled_from(
            [(OK, str(SCRATCH / "v.html")), (BAD, ""), (BAD, str(SCRATCH / "no" / "v.html"))]
            + [(BAD, str(SCRATCH)), (BAD, None)]
        )
    )
    if html[1] is not None:
        argv += ["--html", html[1]]
    return max(verdict, html[0]), argv


@st.composite
def helps(draw):
    path = draw(
        st.sampled_from(
            [
                [],
                ["info"],
                ["plan"],
                ["plan", "scurve"],
                ["hw", "selftest"],
                ["view"],
                ["reproduce"],
            ]
        )
    )
    return OK, [*path, draw(st.sampled_from(["--help", "-h"]))]


@st.composite
def junk(draw):
    """A valid command line with one token added, dropped or a stray one in front."""
    verdict, argv = draw(st.one_of(info(), scurve()))
    how = draw(st.sampled_from(["extra", "front", "drop-command"]))
    if how == "extra":
        return BAD, [*argv, "--bogus"]
    if how == "front":
        return BAD, ["frobnicate", *argv]
    return BAD, argv[1:] or ["--nope"]


def run(argv: list[str]) -> tuple[int, str, str, bool]:
    """``main(argv)``: exit code, stdout, stderr and whether argparse exited."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code, parser_exit = main(argv), False
        except SystemExit as exc:
            code, parser_exit = int(exc.code or 0), True
    return code, out.getvalue(), err.getvalue(), parser_exit


@pytest.fixture(scope="module", autouse=True)
def scratch() -> Iterator[None]:
    _files()
    yield
    shutil.rmtree(SCRATCH, ignore_errors=True)


@given(st.one_of(scurve(), selftest(), info(), view(), helps(), junk()))
def test_exit_code_follows_the_oracle(case: tuple[int, list[str]]) -> None:
    verdict, argv = case
    code, out, err, parser_exit = run(argv)
    assert "Traceback" not in err and "Traceback" not in out, argv
    assert "internal error" not in err, (argv, err)
    if verdict == OK:
        assert code == 0, (argv, err)
    elif verdict == BAD:
        assert code == 2, (argv, code, out, err)
    else:
        assert code in (0, 2), (argv, code, err)
    if code == 2:
        errors = [ln for ln in err.splitlines() if ln.startswith("cablekit: error: ")]
        if parser_exit:
            assert "usage: cablekit" in err and ": error: " in err, (argv, err)
        else:
            assert len(errors) == 1, (argv, err)
