"""docs/walkthrough.md runs as printed: own motor file -> waveform -> rig log -> calibrate
-> export.

The shell commands are taken from the document's ``sh`` code blocks and run in order,
unchanged, in a copy of the repository's ``examples/`` (so the outputs land in a
temporary folder); the figures the text quotes are checked against what they print.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "walkthrough.md"


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", DOC.read_text(encoding="utf-8"), flags=re.S)


def _commands() -> list[str]:
    return [ln for b in _blocks("sh") for ln in b.splitlines() if ln.strip()]


def _csv(path: Path) -> np.ndarray:
    return np.loadtxt(path, delimiter=",", skiprows=1)


def test_the_motor_file_shown_is_the_example():
    (shown,) = _blocks("json")
    assert json.loads(shown) == json.loads((ROOT / "examples" / "eight-pole.json").read_text())


@pytest.fixture(scope="module")
def walked(tmp_path_factory) -> dict[str, str]:
    """Every command of the walkthrough, run in order; their outputs by command."""
    work = tmp_path_factory.mktemp("walkthrough")
    shutil.copytree(ROOT / "examples", work / "examples")
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    out = {}
    for cmd in _commands():
        assert cmd.startswith("ripplelab "), cmd
        r = subprocess.run(
            cmd, shell=True, cwd=work, env=env, capture_output=True, text=True, timeout=900
        )
        assert r.returncode == 0, f"{cmd}\n{r.stderr[-2000:]}"
        out[cmd] = r.stdout
    out["_dir"] = str(work)
    return out


def _output(walked, start: str) -> str:
    (text,) = [v for k, v in walked.items() if k.startswith(start)]
    return text


def test_every_step_runs_and_writes_its_files(walked):
    work = Path(walked["_dir"])
    for name in (
        "log.csv",
        "emf.csv",
        "cog.csv",
        "cal.json",
        "currents.csv",
        "odrive.json",
        "ten-log.csv",
        "ten-emf.csv",
        "ten-cal.json",
    ):
        assert (work / name).stat().st_size > 0, name
    assert len(_commands()) == 11


def test_the_examples_are_what_the_commands_write(walked):
    """examples/eight-pole-log.csv and the tables are reproduced by the walkthrough's
    own commands (same seeds, same rig)."""
    work = Path(walked["_dir"])
    for mine, example in (
        ("log.csv", "eight-pole-log.csv"),
        ("emf.csv", "eight-pole-emf.csv"),
        ("cog.csv", "eight-pole-cog.csv"),
    ):
        a = np.genfromtxt(work / mine, delimiter=",", skip_header=1)
        b = np.genfromtxt(ROOT / "examples" / example, delimiter=",", skip_header=1)
        assert_allclose(a, b, atol=1e-9)
    head = (work / "log.csv").read_text().splitlines()[0]
    assert head == "run,encoder,i_a,i_b,i_c,torque"
    log = _csv(work / "log.csv")
    assert sorted(set(log[:, 0])) == [1.0, 2.0] and log.shape == (2 * 4096, 6)


def test_the_figures_the_text_quotes(walked):
    text = DOC.read_text(encoding="utf-8")
    wf = _output(walked, "ripplelab waveform")
    assert re.search(r"three-phase RMS current\s+12\.2\d* A", wf) and "12.21 A" in text
    assert re.search(r"peak phase current\s+9\.59\d* A", wf)
    rig = _output(walked, "ripplelab rig run --motor examples/eight")
    assert len(re.findall(r"measured\s+3\.3\d+ % of T_max", rig)) == 2
    prop = _output(walked, "ripplelab rig proportionality")
    slope = float(re.search(r"slope\s+([0-9.]+)", prop).group(1))
    assert round(slope, 3) == 0.818 and "--epsilon 0.818" in text
    cal = _output(walked, "ripplelab calibrate --log log.csv")
    assert "referred to the torque sensor's datasheet scaling (eqs 5.1-5.2)" in cal
    assert "true units: divided by the system gain epsilon" in cal
    true_block = cal.split("true units: divided by the system gain epsilon")[1]
    alpha = [float(x) for x in re.search(r"alpha\s+(\S+)\s+(\S+)\s+(\S+)", true_block).groups()]
    beta = [float(x) for x in re.search(r"beta \(A\)\s+(\S+)\s+(\S+)\s+(\S+)", true_block).groups()]
    assert_allclose(alpha, [0.999, 1.005, 0.996], atol=6e-4)
    assert_allclose(beta, [0.003, 1.475, 0.041], atol=6e-4)
    # what the rig really has (the text quotes it): the calibration recovers it
    from ripplelab.sim.rig import cdu_rig

    rig_true = cdu_rig()
    assert_allclose(np.round(rig_true.beta, 3), [-0.007, 1.512, 0.057])
    assert_allclose(beta, rig_true.beta, atol=0.05)


def test_the_ten_pole_motor_on_its_4000_state_encoder(walked):
    """Step 7: the rig's encoder follows the motor's 4000 states; the log has 4000 rows a
    run; the calibration finds the same current chain and the motor's cogging."""
    text = DOC.read_text(encoding="utf-8")
    work = Path(walked["_dir"])
    rig = _output(walked, "ripplelab rig run --motor examples/ten-pole")
    assert rig.count("absolute encoder of 4000 states (binary output)") == 2
    assert len(re.findall(r"measured\s+3\.[34]\d+ % of T_max", rig)) == 2
    log = _csv(work / "ten-log.csv")
    assert log.shape == (2 * 4000, 6) and log[:, 1].max() == 3999
    cal = _output(walked, "ripplelab calibrate --log ten-log.csv")
    true_block = cal.split("true units: divided by the system gain epsilon")[1]
    alpha = [float(x) for x in re.search(r"alpha\s+(\S+)\s+(\S+)\s+(\S+)", true_block).groups()]
    beta = [float(x) for x in re.search(r"beta \(A\)\s+(\S+)\s+(\S+)\s+(\S+)", true_block).groups()]
    assert_allclose(alpha, [0.999, 1.005, 0.996], atol=6e-4)
    assert_allclose(beta, [-0.001, 1.477, 0.049], atol=6e-4)
    assert "alpha 0.999, 1.005, 0.996" in text and "1.477, 0.049 A" in text
    rms = float(re.search(r"([0-9.]+) Nm RMS, peak [0-9.]+ Nm in true units", cal).group(1))
    assert round(rms, 3) == 0.106 and "0.106 Nm RMS" in text
    from ripplelab.sim.spec import load_motor

    m = load_motor(ROOT / "examples" / "ten-pole.json")
    assert round(float(np.sqrt(np.mean(m.tau_cog**2))), 3) == 0.110


def test_the_refusal_the_text_shows(walked):
    """The refused command of step 7 exits 2 with the message printed in the text."""
    (block,) = [b for b in _blocks("text") if "--speed-hz 6" in b]
    cmd_line, message = block.strip().splitlines()
    cmd = cmd_line.removeprefix("$ ")
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    r = subprocess.run(
        cmd, shell=True, cwd=walked["_dir"], env=env, capture_output=True, text=True, timeout=300
    )
    assert r.returncode == 2 and r.stderr.strip() == message
