"""A command that fails says so in one line naming what to change, with exit status 2 (the
request cannot be done as given) or 1 (the system refused, or ripplelab failed), and no
traceback; ``ripplelab --debug`` shows the traceback."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from ripplelab.cli import main

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
TRAPEZOID = str(EXAMPLES / "trapezoid.json")
LOG, EMF = str(EXAMPLES / "eight-pole-log.csv"), str(EXAMPLES / "eight-pole-emf.csv")
LINUX_PROC = Path("/proc/self").is_dir()  # a directory no one can create files in


def one_line_error(capsys, command: str) -> str:
    """The message of the one line the failed ``command`` wrote on stderr."""
    err = capsys.readouterr().err
    assert "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    prefix = f"ripplelab {command}: error: "
    assert lines[0].startswith(prefix), lines[0]
    return lines[0].removeprefix(prefix)


def test_a_rig_run_the_rotor_cannot_complete_names_the_options_to_raise(capsys):
    """At 0.3 Hz and 0.05 Nm (just above the bearing friction) the rotor of the cdu rig
    stalls before it has logged a revolution: the request is refused, not a traceback."""
    argv = ["rig", "run", "--method", "sin", "--speed-hz", "0.3", "--torque", "0.05"]
    assert main([*argv, "--revs", "1"]) == 2
    msg = one_line_error(capsys, "rig")
    assert msg.startswith("--speed-hz 0.3 Hz, --torque 0.05 Nm: rig run did not complete"), msg
    assert msg.endswith("stalled; give a higher --speed-hz or --torque"), msg


def test_debug_shows_the_traceback():
    def run(*argv):
        return subprocess.run(
            [sys.executable, "-m", "ripplelab.cli", *argv],
            capture_output=True,
            text=True,
            cwd=ROOT,
        )

    argv = ("waveform", "--motor", "examples/nowhere.json", "--method", "tdm", "--torque", "1")
    plain = run(*argv)
    assert plain.returncode == 2 and "Traceback" not in plain.stderr
    assert plain.stderr.strip().count("\n") == 0
    debug = run("--debug", *argv)
    assert debug.returncode == 1  # the exception propagates: Python's own exit status
    assert "Traceback (most recent call last)" in debug.stderr
    assert debug.stderr.strip().endswith("ValueError: motor file not found: examples/nowhere.json")


@pytest.fixture
def files(tmp_path):
    """Bad inputs: a directory where a file is expected, a file that is not UTF-8, a file
    where a directory is expected."""
    d = tmp_path / "a-directory.json"
    d.mkdir()
    binary = tmp_path / "latin1.json"
    binary.write_bytes(b'{"name": "caf\xe9"}')
    plain_file = tmp_path / "a-file"
    plain_file.write_text("x")
    return {"dir": str(d), "latin1": str(binary), "file": str(plain_file)}


CASES = [
    # (argv with {placeholders}, exit status, text the message contains)
    (
        ["waveform", "--motor", "{dir}", "--method", "tdm", "--torque", "1"],
        2,
        "--motor {dir}: cannot read it: Is a directory",
    ),
    (
        ["waveform", "--motor", "{latin1}", "--method", "tdm", "--torque", "1"],
        2,
        "--motor {latin1}: not UTF-8 text",
    ),
    (["sensitivity", "--motor", "{dir}"], 2, "--motor {dir}: cannot read it"),
    (["motor", "show", "--motor", "{latin1}"], 2, "--motor {latin1}: not UTF-8 text"),
    (
        ["export", "--calibration", "{latin1}", "--format", "odrive", "--out", "{file}.json"],
        2,
        "--calibration {latin1}: not UTF-8 text",
    ),
    (["calibrate", "--log", LOG, "--emf", EMF, "--pole-pairs", "0"], 2, "--pole-pairs must be"),
    (["rig", "plant", "--seed", "-1"], 2, "--seed must be a non-negative integer, got -1"),
    (
        ["campaign", "--speeds", "0.3", "0.5", "--torques", "0.05", "1", "--revs", "1"],
        2,
        "stalled; give higher --speeds or --torques (the lowest are 0.3 Hz and 0.05 Nm)",
    ),
    (["campaign", "--speeds", "0.5"], 2, "--speeds: the open-circuit test needs two speeds"),
    (["production", "--motors", "1", "--seed", "-1"], 2, "--seed must be >= 0, got -1"),
    (["production", "--motors", "1", "--workers", "0"], 2, "--workers must be at least 1"),
    (["serve", "--port", "99999"], 2, "--port: Input should be less than or equal to 65535"),
    (["serve", "--data", "{file}"], 2, "--data {file}: not a directory"),
    (["db", "--database-url", "nosuchdb://", "current"], 2, "--database-url nosuchdb://: "),
]
PROC_CASES = [
    (
        ["waveform", "--motor", TRAPEZOID, "--method", "tdm", "--torque", "1"]
        + ["--plot", "/proc/self/x.html"],
        2,
        "--plot /proc/self/x.html: directory /proc/self is not writable",
    ),
    (
        ["calibrate", "--log", LOG, "--emf", EMF, "--epsilon", "0.8", "--out", "/proc/self/c"],
        2,
        "--out: cannot write /proc/self/c",
    ),
    (["db", "--data", "/proc/self/none", "current"], 2, "--data: cannot create"),
    (["serve", "--data", "/proc/self/none"], 2, "--data /proc/self/none: cannot create"),
]


@pytest.mark.parametrize(
    ("argv", "status", "text"),
    CASES + (PROC_CASES if LINUX_PROC else []),
    ids=lambda v: " ".join(v) if isinstance(v, list) else None,
)
def test_each_failure_is_one_line_naming_what_to_change(capsys, files, argv, status, text):
    argv = [a.format(**files) for a in argv]
    assert main(argv) == status
    assert text.format(**files) in one_line_error(capsys, argv[0])


def test_a_usage_error_is_one_line_pointing_at_the_help(capsys):
    with pytest.raises(SystemExit) as e:
        main(["rig", "run", "--method", "sin", "--speed-hz", "0.5", "--bogus"])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("ripplelab rig run: error: ")
    assert err.rstrip().endswith("(see 'ripplelab rig run --help')")


def test_a_system_error_exits_1_and_a_fault_of_ripplelab_says_how_to_see_it(monkeypatch, capsys):
    import ripplelab.commands.study as study

    def refused(args):
        raise PermissionError(13, "Permission denied", "/srv/x.csv")

    monkeypatch.setattr(study, "run", refused)
    assert main(["study", "table-4.1"]) == 1
    assert one_line_error(capsys, "study") == "/srv/x.csv: Permission denied"

    def broken(args):
        return {}["a key ripplelab forgot"]

    monkeypatch.setattr(study, "run", broken)
    assert main(["study", "table-4.1"]) == 1
    msg = one_line_error(capsys, "study")
    assert msg.startswith("KeyError: 'a key ripplelab forgot' (a fault of ripplelab")
    assert "'ripplelab --debug study ...' shows the traceback" in msg
    with pytest.raises(KeyError):
        main(["--debug", "study", "table-4.1"])
