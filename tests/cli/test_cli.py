"""The `cablekit` console script and its subcommands."""

import importlib
import subprocess
import sys
from pathlib import Path

import pytest

import cablekit
from cablekit.cli import build_parser, main
from cablekit.commands import COMMANDS, info, plan

SUBCOMMANDS = sorted(build_parser()._subparsers._group_actions[0].choices)  # type: ignore[union-attr]


def console_script() -> str:
    path = Path(sys.executable).with_name("cablekit")
    assert path.is_file(), "the console script is installed next to the interpreter"
    return str(path)


def test_help_lists_every_subcommand() -> None:
    result = subprocess.run(
        [console_script(), "--help"], capture_output=True, text=True, timeout=60
    )
    assert result.returncode == 0
    assert len(SUBCOMMANDS) == len(COMMANDS) >= 2
    for name in SUBCOMMANDS:
        assert f"    {name}" in result.stdout


@pytest.mark.parametrize("name", SUBCOMMANDS)
def test_every_subcommand_has_help(name: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main([name, "--help"])
    assert info.value.code == 0
    assert f"usage: cablekit {name}" in capsys.readouterr().out


def test_commands_registry_modules_register() -> None:
    for module in COMMANDS:
        assert callable(importlib.import_module(module).register)


#: Top-level packages too slow to import for ``cablekit --help``.
HEAVY = ("pinocchio", "matplotlib", "meshcat", "scipy", "can", "placo", "osqp")


def test_parser_imports_no_heavy_package(tmp_path: Path) -> None:
    code = (
        "import cablekit.cli, sys; cablekit.cli.build_parser(); "
        f"print(sorted(m for m in sys.modules if m.split('.')[0] in {set(HEAVY)!r}))"
    )
    result = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True, text=True, timeout=60, check=True,
        cwd=tmp_path,  # not the checkout root (its cablekit/ is the bare source folder)
    )  # fmt: skip
    assert result.stdout.strip() == "[]"


def test_importing_the_bare_source_folder_says_what_to_do() -> None:
    """From the checkout's root Python finds cablekit/ without its subpackages: a clear error."""
    root = Path(__file__).resolve().parents[2]
    result = subprocess.run(
        [sys.executable, "-c", "import cablekit"], capture_output=True, text=True, timeout=60,
        cwd=root,
    )  # fmt: skip
    assert result.returncode != 0
    assert "source folder" in result.stderr and "python -P" in result.stderr


def test_package_names_load_on_first_use() -> None:
    assert {"load_robot", "CableRobot", "Cable", "BUNDLED_ROBOTS", "robots"} <= set(dir(cablekit))
    for name in cablekit.__all__:
        assert getattr(cablekit, name) is not None
    from cablekit import CableRobot, load_robot

    assert isinstance(load_robot("arm8"), CableRobot)
    assert cablekit.robots.BUNDLED_ROBOTS is cablekit.BUNDLED_ROBOTS
    with pytest.raises(AttributeError, match="module 'cablekit' has no attribute 'nope'"):
        cablekit.nope


def test_help_constants_match_their_sources() -> None:
    from cablekit.kinematics import ARM8_ACTUATION

    assert info._BUNDLED_ROBOTS == cablekit.BUNDLED_ROBOTS
    assert plan._ARM8_MAX_OUTPUT_RPM == ARM8_ACTUATION.max_output_rpm


def test_info_prints_summaries(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["info", "arm8", "cdpr6"]) == 0
    out = capsys.readouterr().out
    assert "arm8:" in out and "12 cables" in out and "cdpr6:" in out
    assert "m4_c2=0.352" in out


def test_info_unknown_robot_is_a_clean_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["info", "nope"]) == 2
    assert "cablekit: error: unknown robot 'nope'" in capsys.readouterr().err


def test_reproduce_robots_writes_summary(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["reproduce", "robots", "--out", str(tmp_path / "o")]) == 0
    text = (tmp_path / "o" / "robots.txt").read_text()
    assert text.count("cables") == 3


def test_reproduce_unwritable_output(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["reproduce", "robots", "--out", str(blocker / "sub")]) == 2
    assert "cannot create output folder" in capsys.readouterr().err


def test_version_and_log_levels(capsys) -> None:
    import logging

    import cablekit
    from cablekit.cli import configure_logging

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert (
        exc.value.code == 0
        and capsys.readouterr().out.strip() == f"cablekit {cablekit.__version__}"
    )
    log = logging.getLogger("cablekit.hardware")
    for argv, shown in (([], {"W", "E"}), (["-v"], {"I", "W", "E"}), (["-q"], {"E"})):
        configure_logging(argv.count("-v"), "-q" in argv)
        capsys.readouterr()
        log.info("I")
        log.warning("W")
        log.error("E")
        err = capsys.readouterr().err
        assert {x for x in "IWE" if f"cablekit.hardware: {x}" in err} == shown, (argv, err)
    assert main(["-q", "info", "cdpr6"]) == 0
    with pytest.raises(SystemExit):  # -v and -q together is a usage error
        main(["-v", "-q", "info"])
    logger = logging.getLogger("cablekit")  # leave no handler on a closed capture stream
    for h in [h for h in logger.handlers if type(h).__name__ == "_Stderr"]:
        logger.removeHandler(h)
    logger.setLevel(logging.NOTSET)


def test_exit_codes_tell_a_usage_error_from_a_failed_run() -> None:
    """2: bad options, input or files; 1: the run started and failed (hardware, solver, bug)."""
    from cablekit import errors
    from cablekit.cli import EXIT_ERROR, EXIT_FAILED, exit_code

    usage = [
        errors.ConfigurationError("q has NaN"),
        errors.SpecError("bad spec"),
        errors.CommandRangeError("current", 11.0, "-10..10 A"),
        FileNotFoundError(2, "No such file", "x.csv"),
        errors.CablekitError("--duration 0"),
    ]
    failed = [
        errors.HardwareError("ESC 3 silent"),
        errors.HardwareTimeout("sensor", [2], 0.02),
        errors.SolverError("osqp failed", solver="osqp"),
        RuntimeError("a bug"),
    ]
    assert [exit_code(e) for e in usage] == [EXIT_ERROR] * len(usage) == [2] * len(usage)
    assert [exit_code(e) for e in failed] == [EXIT_FAILED] * len(failed) == [1] * len(failed)


CONSOLE_PROBE = """
import gc, sys
from cablekit import cli
sys.argv = ["cablekit", *sys.argv[2:]]
try:
    code = {entry}()
except SystemExit as stop:
    code = stop.code
print("freeze count", gc.get_freeze_count(), "code", code, file=sys.stderr)
"""


@pytest.mark.parametrize("argv", [["info", "cogiro8"], ["--version"], ["info", "nosuchrobot"]])
def test_the_console_script_freezes_the_collector_and_main_does_not(
    argv: list[str], tmp_path: Path
) -> None:
    results = {}
    for entry in ("cli.console", "cli.main"):
        code = CONSOLE_PROBE.format(entry=entry)
        done = subprocess.run([sys.executable, "-c", code, "-", *argv], capture_output=True,
                              text=True, timeout=60, cwd=tmp_path)  # fmt: skip
        assert done.returncode == 0, done.stderr
        last = done.stderr.strip().splitlines()[-1].split()
        results[entry] = int(last[2]), last[4]
    frozen, code = results["cli.console"]
    assert frozen > 1000  # the imports' objects: the exit will not walk them
    assert results["cli.main"] == (0, code)  # the same exit code, the collector untouched
