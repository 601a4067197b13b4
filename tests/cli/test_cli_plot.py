"""``--plot FILE.html``: the dashboard's figures as one self-contained offline HTML file
(plotly's bundle inlined, no script fetched from the network)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from ripplelab.cli import main
from ripplelab.sim.methods import reference_current
from ripplelab.sim.motor import cdu_motor
from ripplelab.sim.ptd import CurrentScaling, injection_tables, measured_torque
from ripplelab.sim.ptd.logs import write_emf, write_log

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "trapezoid.json"
REMOTE_SCRIPT = re.compile(r"<script[^>]+src\s*=\s*[\"']?\s*(https?:)?//", re.I)


def offline_page(path: Path) -> str:
    """The file exists, inlines plotly.js once and loads no script from the network."""
    assert path.is_file()
    text = path.read_text(encoding="utf-8")
    assert text.count("plotly.js v") >= 1  # the bundle's own banner
    assert len(text) > 1_000_000  # the minified bundle is several MB
    assert not REMOTE_SCRIPT.search(text)
    assert "cdn.plot.ly" not in text.split("plotly.js v", 1)[0]
    return text


def charts(text: str) -> int:
    return text.count("Plotly.newPlot(")


def test_waveform_plot_is_an_offline_page_with_the_explorer_figures(tmp_path, capsys):
    out = tmp_path / "w.html"
    rc = main(
        [
            "waveform",
            "--motor",
            str(EXAMPLE),
            "--method",
            "tdm",
            "--torque",
            "3",
            "--json",
            "--plot",
            str(out),
        ]
    )
    assert rc == 0
    json.loads(capsys.readouterr().out)  # stdout stays one JSON object
    text = offline_page(out)
    assert "Current and torque output" in text and "figs 4.1, 4.2, 4.6" in text
    assert "Back-EMF harmonics" in text
    assert charts(text) == 1 + 8  # current and torque in one chart + the motor's eight


def test_plot_path_is_checked_before_computing(tmp_path, capsys):
    rc = main(
        [
            "waveform",
            "--motor",
            str(EXAMPLE),
            "--method",
            "tdm",
            "--torque",
            "3",
            "--plot",
            str(tmp_path / "no" / "w.html"),
        ]
    )
    assert rc == 2 and "does not exist" in capsys.readouterr().err
    rc = main(
        [
            "waveform",
            "--motor",
            str(EXAMPLE),
            "--method",
            "tdm",
            "--torque",
            "3",
            "--plot",
            str(tmp_path / "w.png"),
        ]
    )
    assert rc == 2 and "must end in .html" in capsys.readouterr().err


def test_rig_run_plot(tmp_path, capsys):
    out = tmp_path / "rig.html"
    rc = main(
        [
            "rig",
            "run",
            "--method",
            "tdm",
            "--speed-hz",
            "1",
            "--torque",
            "2",
            "--revs",
            "1",
            "--plot",
            str(out),
        ]
    )
    assert rc == 0
    text = offline_page(out)
    assert "(fig. 7.8)" in text and "(fig. 7.9)" in text and "TDM at 2 Nm, 1 Hz" in text
    assert "figures written to" in capsys.readouterr().err


def test_campaign_plot(tmp_path):
    out = tmp_path / "campaign.html"
    rc = main(
        [
            "campaign",
            "--speeds",
            "0.5",
            "1.0",
            "--torques",
            "1",
            "5",
            "--revs",
            "1",
            "--plot",
            str(out),
        ]
    )
    assert rc == 0
    text = offline_page(out)
    for ref in (
        "(fig. 7.23)",
        "(fig. 7.24)",
        "(fig. 7.25)",
        "(fig. C.10)",
        "(fig. 7.27)",
        "(fig. 7.21)",
        "Table 7.2",
    ):
        assert ref in text, ref


def test_tolerance_plot(tmp_path):
    out = tmp_path / "tol.html"
    rc = main(["campaign", "--tolerance", "2", "--revs", "1", "--plot", str(out)])
    assert rc == 0
    text = offline_page(out)
    assert "rigs drawn within the part tolerances" in text


@pytest.fixture(scope="module")
def dynamic_log(tmp_path_factory):
    """A dynamic-sensor log of TDM tables at 1-5 Nm and four injection runs (§5.4)."""
    d = tmp_path_factory.mktemp("cal")
    motor = cdu_motor(n_enc=512)
    est = motor.with_cogging(None)
    I = np.stack([reference_current(est, "tdm", t) for t in (1.0, 3.0, 5.0)])
    inj, _ = injection_tables(est, n_tables=4)
    I = np.concatenate([I, inj])
    truth = CurrentScaling(alpha=[0.8, 1.118, 1.118], beta=[1.0, -0.5, -0.5])  # Table 7.1
    T = measured_torque(motor, truth, I, sensor="dynamic", n_rev=2, revolutions=True)
    labels = ["1Nm", "3Nm", "5Nm"] + [f"inject{i}" for i in range(4)]
    runs = []
    for name, Ik, Tk in zip(labels, I, T, strict=True):
        enc = np.tile(np.arange(512), Tk.shape[0])
        runs.append((name, enc, np.tile(Ik, (Tk.shape[0], 1)), Tk.reshape(-1)))
    write_log(d / "log.csv", runs)
    write_emf(d / "emf.csv", motor.K)
    return d / "log.csv", d / "emf.csv"


def test_calibrate_plot_carries_h1_cogging_per_set_point_and_decoupling(tmp_path, dynamic_log):
    log, emf = dynamic_log
    out = tmp_path / "cal.html"
    rc = main(["calibrate", "--log", str(log), "--emf", str(emf), "--plot", str(out)])
    assert rc == 0
    text = offline_page(out)
    for ref in (
        "fig. 7.17",
        "fig. 7.18",
        "fig. 7.19",
        "fig. 7.20",
        "(fig. 7.21)",
        "(fig. 7.22)",
        "eq. 5.24",
    ):
        assert ref in text, ref
