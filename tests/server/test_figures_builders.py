"""Figure builders on small results: units on every axis, the thesis figure in every
title, hover values, and traces that carry the input data (not a picture of it)."""

from __future__ import annotations

import numpy as np
import plotly.graph_objects as go
import pytest
from numpy.testing import assert_allclose
from test_figures_kit import check_figure_set, figure_of, table_of, trace

from ripplelab.figures import values
from ripplelab.figures.calibration import calibration_figures
from ripplelab.figures.campaign import campaign_figures
from ripplelab.figures.compare import compare_figures
from ripplelab.figures.explorer import waveform_figures
from ripplelab.figures.motor import motor_figures
from ripplelab.figures.resolution import View
from ripplelab.figures.run import run_figures
from ripplelab.figures.sensitivity import sensitivity_figures
from ripplelab.figures.studies import study_figures
from ripplelab.figures.tolerance import tolerance_figures
from ripplelab.sim.evaluate import spectrum, waveform
from ripplelab.sim.motor import cdu_motor, cogging_from_harmonics, sinusoidal, trapezoidal

F32 = {"rtol": 2e-6, "atol": 1e-6}
"""float32 payloads: seven significant digits."""


def _w(motor, method, tau=3.0, **kw):
    w = waveform(motor, method, tau, **kw)
    return {
        "method": w.method,
        "star": w.star,
        "I_ref": w.I_ref,
        "tau": w.tau,
        "metrics": w.metrics(),
    }


# ----------------------------------------------------------------------------------------
# Motor


def test_motor_traces_are_the_tables_and_their_spectra():
    """Back EMF per phase and cogging against both angles are the motor's own tables;
    the spectra are sim.evaluate.spectrum's peak amplitudes."""
    cog = cogging_from_harmonics(P=4, harmonics=[(6, 0.2, 0.0)], n_enc=256)
    m = trapezoidal(P=4, n_enc=256, tau_cog=cog)
    d = check_figure_set(motor_figures(m.P, m.K, m.tau_cog, name="trap"))
    n_e = 256 // 4
    for p, ph in enumerate("abc"):
        assert_allclose(values(trace(d, "emf_mechanical", f"k_{ph}")["y"]), m.K[:, p], **F32)
        assert_allclose(values(trace(d, "emf_electrical", f"k_{ph}")["y"]), m.K[:n_e, p], **F32)
    x = values(trace(d, "emf_electrical", "k_a")["x"])
    assert x[0] == 0 and x[-1] == pytest.approx(360 * (n_e - 1) / n_e)
    parts = [
        values(trace(d, "cogging_electrical", f"electrical revolution {r}")["y"])
        for r in range(1, 5)
    ]
    assert_allclose(np.concatenate(parts), m.tau_cog, **F32)
    order, amp = spectrum(m.tau_cog, 4)
    bars = trace(d, "cogging_spectrum", "tau_cog")
    assert_allclose(values(bars["y"]), amp[1 : values(bars["x"]).size + 1], **F32)
    # a single 6th electrical cogging harmonic of 0.2 Nm: one bar, at order 6
    y = values(bars["y"])
    assert values(bars["x"])[np.argmax(y)] == 6 and y.max() == pytest.approx(0.2, rel=1e-5)
    assert figure_of(d, "cogging_mechanical")["thesis"] == "fig. 7.12"
    assert "fig. 7.10" in figure_of(d, "emf_spectrum")["title"]


def test_sinusoidal_back_emf_has_only_the_fundamental():
    """§4.3.1: a sinusoidal back EMF has one harmonic, the first electrical."""
    m = sinusoidal(P=2, k_peak=0.5, n_enc=128)
    d = check_figure_set(motor_figures(m.P, m.K, m.tau_cog))
    y = values(trace(d, "emf_spectrum", "k_b")["y"])
    assert y[0] == pytest.approx(0.5, rel=1e-5) and np.all(y[1:] < 1e-6)


def test_motor_with_bad_tables_is_refused():
    with pytest.raises(ValueError, match="pole pairs"):
        motor_figures(3, np.ones((64, 3)), np.zeros(64))
    with pytest.raises(ValueError, match="n_enc, 3"):
        motor_figures(2, np.ones((64, 2)), np.zeros(64))


# ----------------------------------------------------------------------------------------
# Explorer


def test_tdm_torque_is_flat_on_the_cdu_motor_and_sin_is_not():
    """The cdu motor at 4096 states: TDM cancels the pulsating torque (eq. 2.3 equals
    the reference at every state), SIN leaves the back EMF's and cogging's ripple."""
    m = cdu_motor()
    d = check_figure_set(waveform_figures([_w(m, "tdm"), _w(m, "sin")], pole_pairs=m.P))
    tdm = values(trace(d, "waveform", "TDM torque")["y"])
    sin = values(trace(d, "waveform", "SIN torque")["y"])
    assert tdm.size == sin.size == 4096
    assert np.ptp(tdm) < 1e-5 * 3.0 and tdm.mean() == pytest.approx(3.0, rel=1e-6)
    assert np.ptp(sin) > 0.05 * 3.0
    # the current traces are the tables, per phase
    w = waveform(m, "tdm", 3.0)
    for p, ph in enumerate("abc"):
        assert_allclose(values(trace(d, "waveform", f"TDM i_{ph}")["y"]), w.I_ref[:, p], **F32)
    tr = trace(d, "waveform", "TDM i_a")  # an evenly spaced x: plotly's x0, dx
    assert "x" not in tr and tr["x0"] == 0.0 and tr["dx"] == pytest.approx(360 / 4096)
    # figs 4.1, 4.2: the currents above, the torque below, one angle axis for both
    layout = figure_of(d, "waveform")["figure"]["layout"]
    assert trace(d, "waveform", "TDM torque")["yaxis"] == "y2" and "yaxis" not in tr
    assert layout["yaxis2"]["domain"][1] < layout["yaxis"]["domain"][0]
    assert layout["yaxis2"]["anchor"] == "x" and layout["xaxis"]["anchor"] == "y2"
    assert "Nm" in layout["yaxis2"]["title"]["text"] and "(A)" in layout["yaxis"]["title"]["text"]
    t = table_of(d, "metrics")
    assert [r[0] for r in t["rows"]] == ["TDM", "SIN"]
    col = t["columns"].index("pulsating torque (% of full scale)")
    assert t["rows"][0][col] == pytest.approx(w.pulsating_pct)
    assert t["rows"][1][col] > 1.0


def test_changing_the_method_changes_the_current():
    m = cdu_motor(n_enc=512)
    a = check_figure_set(waveform_figures([_w(m, "tdm")], pole_pairs=m.P))
    b = check_figure_set(waveform_figures([_w(m, "fdm", L=9)], pole_pairs=m.P))
    ia = values(trace(a, "waveform", "TDM i_a")["y"])
    ib = values(trace(b, "waveform", "FDM i_a")["y"])
    assert np.max(np.abs(ia - ib)) > 0.01 * np.max(np.abs(ia))


def test_unvalidated_explorer_figures_are_the_same_document():
    """The API's hot path skips plotly's validation; the JSON is identical."""
    m = cdu_motor(n_enc=512)
    ws = [_w(m, "tdm"), _w(m, "plm")]
    fast = waveform_figures(ws, pole_pairs=m.P, validate=False).to_dict()
    slow = waveform_figures(ws, pole_pairs=m.P, validate=True).to_dict()
    for doc in (fast, slow):  # validation fills the empty template with its defaults
        for f in doc["figures"]:
            f["figure"]["layout"].pop("template")
    assert fast == slow


def test_star_label_only_where_the_star_constraint_is_a_choice():
    m = cdu_motor(n_enc=512)
    d = check_figure_set(waveform_figures([_w(m, "tdm", star=True), _w(m, "sin")], pole_pairs=m.P))
    assert [r[0] for r in table_of(d, "metrics")["rows"]] == ["TDM*", "SIN"]


# ----------------------------------------------------------------------------------------
# Studies


@pytest.fixture(scope="module")
def study_docs():
    from ripplelab.sim.studies import run_study

    return {n: run_study(n).to_dict() for n in ("table-4.2", "table-4.3", "fig-4.3", "fig-4.7")}


def test_table_4_2_with_the_thesis_numbers_beside(study_docs):
    """Table 4.2: each computed row followed by the thesis's (SIN 4.3 %, MCM 11.5 %)."""
    d = check_figure_set(study_figures(study_docs["table-4.2"]))
    t = table_of(d, "table-4.2")
    assert t["columns"][:3] == ["source", "quantity", "FDM"]
    rows = {(r[0], r[1]): r[2:] for r in t["rows"]}
    assert rows[("thesis", "% pulsating torque")] == [0.0, 0.0, 0.0, 4.3, 11.5]
    ours = rows[("ripplelab", "% pulsating torque")]
    assert ours[:3] == pytest.approx([0, 0, 0], abs=1e-9) and ours[3] > 1
    s = study_docs["table-4.2"]["series"]
    assert_allclose(values(trace(d, "table-4.2-current", "TDM")["y"]), s["i_a_tdm"], **F32)
    assert "fig. 4.2" in figure_of(d, "table-4.2-torque")["title"]


def test_fig_4_6_star_and_free_currents(study_docs):
    d = check_figure_set(study_figures(study_docs["table-4.3"]))
    s = study_docs["table-4.3"]["series"]
    assert_allclose(
        values(trace(d, "table-4.3-current", "FDM* i_a")["y"]), s["i_fdm_star_a"], **F32
    )
    assert_allclose(values(trace(d, "table-4.3-current", "FDM i_a")["y"]), s["i_fdm_free_a"], **F32)
    # the star constraint (eq. 2.28): the phase currents sum to zero
    assert np.max(np.abs(values(trace(d, "table-4.3-sum", "TDM* i_a + i_b + i_c")["y"]))) < 1e-5


def test_fig_4_3_sweep_curves_are_the_table_columns(study_docs):
    doc = study_docs["fig-4.3"]
    d = check_figure_set(study_figures(doc))
    col = doc["columns"].index("FDM pulsating %")
    assert_allclose(
        values(trace(d, "fig-4.3-pulsating", "FDM")["y"]), [r[col] for r in doc["rows"]], **F32
    )
    assert_allclose(values(trace(d, "fig-4.3-pulsating", "FDM")["x"]), [r[0] for r in doc["rows"]])


def test_fig_4_7_harmonics(study_docs):
    doc = study_docs["fig-4.7"]
    d = check_figure_set(study_figures(doc))
    tdm = trace(d, "fig-4.7", "TDM")
    k = list(values(tdm["x"])).index(19)
    assert values(tdm["y"])[k] == pytest.approx(doc["rows"][k][2], rel=1e-5)


def test_unknown_study_is_refused():
    with pytest.raises(ValueError, match="unknown study"):
        study_figures({"name": "table-9.9", "columns": [], "rows": []})


# ----------------------------------------------------------------------------------------
# Rig run


def _rig_arrays(revs=2, n=64, P=4):
    theta_e = P * 2 * np.pi * np.arange(n) / n
    tau_true = np.tile(3.0 + 0.1 * np.sin(6 * theta_e), (revs, 1))
    i_ref = np.stack([np.sin(theta_e - k * 2 * np.pi / 3) for k in range(3)], axis=-1)
    i_ref = np.tile(i_ref, (revs, 1, 1))
    i_fb = i_ref + 0.02 * np.cos(theta_e)[None, :, None]
    return {
        "tau_meas": 0.8 * tau_true,
        "tau_true": tau_true,
        "i_ref": i_ref,
        "i_fb": i_fb,
        "i_true": i_fb,
        "omega": np.full((revs, n), 2 * np.pi),
    }


def test_rig_run_traces_against_encoder_position():
    a = _rig_arrays()
    d = check_figure_set(run_figures(a, {"pulsating_pct": 1.4}, pole_pairs=4, title="TDM"))
    tm = trace(d, "torque", "measured torque (piezo sensor: pulsating part only, datasheet gain)")
    assert_allclose(values(tm["y"]), a["tau_meas"].reshape(-1), **F32)
    assert_allclose(values(tm["x"]), np.arange(128) / 64, **F32)  # revolutions
    assert_allclose(
        values(trace(d, "currents", "i_b feedback")["y"]), a["i_fb"][..., 1].reshape(-1), **F32
    )
    # fig. 7.9: (feedback - reference) in % of the reference's peak
    err = values(trace(d, "tracking", "i_a feedback − reference")["y"])
    assert_allclose(err, 100 * 0.02 * np.cos(4 * 2 * np.pi * np.arange(128) / 64) / 1.0, atol=1e-4)
    # a 6th electrical harmonic of 0.1 Nm in the true torque, 0.08 Nm measured
    sp = trace(d, "spectrum_electrical", "true torque")
    k = list(values(sp["x"])).index(6)
    assert values(sp["y"])[k] == pytest.approx(0.1, rel=1e-4)
    sm = trace(d, "spectrum_mechanical", "measured torque")
    assert values(sm["x"])[np.argmax(values(sm["y"]))] == 24  # 6th electrical, P = 4
    assert figure_of(d, "currents")["thesis"] == "fig. 7.8"
    assert figure_of(d, "tracking")["thesis"] == "fig. 7.9"
    assert table_of(d, "metrics")["rows"][0][1] == 1.4


def test_rig_run_without_its_logs_is_refused():
    a = _rig_arrays()
    del a["i_fb"]
    with pytest.raises(ValueError, match="i_fb"):
        run_figures(a, {}, pole_pairs=4)


# ----------------------------------------------------------------------------------------
# Campaign and tolerance study


def _campaign(cfgs=("SIN", "TDM"), speeds=(0.5, 1.0), torques=(1.0, 3.0, 5.0), n_enc=64):
    rng = np.random.default_rng(1)
    nc, nf, nt = len(cfgs), len(speeds), len(torques)
    ripple = rng.uniform(0.5, 9.0, (2, nc, nf, nt))
    rms = rng.uniform(1, 3, (2, nc, nf, nt))
    stats = {
        stage: {
            c: {
                "mean": float(ripple[s, k].mean()),
                "std": float(ripple[s, k].std()),
                "min": float(ripple[s, k].min()),
                "max": float(ripple[s, k].max()),
            }
            for k, c in enumerate(cfgs)
        }
        for s, stage in enumerate(("uncalibrated", "calibrated"))
    }
    inc = {
        stage: {
            c: {"mean": 2.0 + k, "by_torque": [3.0 + k, 2.0 + k, 1.0 + k][:nt]}
            for k, c in enumerate(cfgs)
        }
        for stage in ("uncalibrated", "calibrated")
    }
    summary = {
        "configurations": list(cfgs),
        "stats": stats,
        "table": [
            {"configuration": c, "uncalibrated_mean_pct": stats["uncalibrated"][c]["mean"]}
            for c in cfgs
        ],
        "bands": {"sin_pct": {"value": 8.2, "thesis": [8.0, 9.0], "side": "inside"}},
        "current_increase_pct": inc,
        "thesis": {
            "sin_pct": [8.0, 9.0],
            "uncalibrated_prcw_pct": [3.0, 4.0],
            "calibrated_prcw_pct": [0.7, 1.3],
            "current_increase_pct": {"TDM": 2.8},
            "table_7_1": {"induced_alpha": [0.8, 1.118, 1.118]},
        },
        "induced": {"induced_alpha": [0.8, 1.118, 1.118], "calculated_alpha": [0.79, 1.1, 1.1]},
    }
    arrays = {
        "speeds_hz": np.array(speeds),
        "torques": np.array(torques),
        "ripple_pct": ripple,
        "rms_current": rms,
        "orders": np.arange(21),
        "harmonics": rng.uniform(0, 0.1, (2, nc, 21)),
        "cogging_runs": rng.normal(0, 0.3, (nf * nt, n_enc)),
        "cogging_calibrated": rng.normal(0, 0.3, n_enc),
    }
    return summary, arrays


def test_campaign_summary_surfaces_and_bands():
    """Fig. 7.23's points are the set-point means with their spread; the thesis's bands
    are drawn (SIN 8–9 %, PRCW 3–4 % and about 1 %); each mesh is its grid."""
    summary, arrays = _campaign()
    d = check_figure_set(campaign_figures(summary, arrays))
    unc = trace(d, "summary", "uncalibrated (mean ± std over the set-points)")
    assert_allclose(
        values(unc["y"]),
        [summary["stats"]["uncalibrated"][c]["mean"] for c in ("SIN", "TDM")],
        **F32,
    )
    assert_allclose(
        values(unc["error_y"]["array"]),
        [summary["stats"]["uncalibrated"][c]["std"] for c in ("SIN", "TDM")],
        **F32,
    )
    shapes = figure_of(d, "summary")["figure"]["layout"]["shapes"]
    assert sorted((s["y0"], s["y1"]) for s in shapes) == [(0.7, 1.3), (3.0, 4.0), (8.0, 9.0)]
    # each mesh is a map (2D heatmap) drawn at once, with the 3D surface of the same grid
    # as its alternative view
    surf = figure_of(d, "surface_calibrated_TDM")
    assert surf["thesis"] == "fig. 7.25" and "fig. 7.25" in surf["title"]
    assert surf["figure"]["data"][0]["type"] == "heatmap"
    assert surf["alt"] == {"key": "surface3d_calibrated_TDM", "label": "3D view"}
    surf3d = figure_of(d, "surface3d_calibrated_TDM")
    assert surf3d["thesis"] == "fig. 7.25" and surf3d["figure"]["data"][0]["type"] == "surface"
    for f in (surf, surf3d):
        cells = f["figure"]["data"][0]
        assert_allclose(values(cells["z"]), arrays["ripple_pct"][1, 1], **F32)
        assert_allclose(values(cells["x"]), arrays["torques"], **F32)
        assert_allclose(values(cells["y"]), arrays["speeds_hz"], **F32)
    assert figure_of(d, "surface_uncalibrated_SIN")["thesis"] == "fig. 7.24"
    assert figure_of(d, "harmonics_TDM")["thesis"] == "fig. C.11"
    assert_allclose(
        values(trace(d, "harmonics_TDM", "calibrated")["y"]), arrays["harmonics"][1, 1, 1:], **F32
    )
    assert_allclose(values(trace(d, "current_increase", "TDM calibrated")["y"]), [4, 3, 2])
    t72 = table_of(d, "table_7_2")
    assert t72["rows"] == [["TDM", 3.0, 3.0, 2.8]]
    assert table_of(d, "table_7_1")["rows"][1][:2] == ["thesis", "induced alpha"]
    # the maps and their 3D surfaces are drawn across the page (a half-width card clipped
    # the 3D axes)
    surfaces = [f for f in d["figures"] if f["key"].startswith("surface")]
    assert len(surfaces) == 8 and all(f.get("wide") for f in surfaces)
    assert not any(f.get("wide") for f in d["figures"] if not f["key"].startswith("surface"))
    # the comparison with the thesis in words, its band as a range
    assert table_of(d, "bands")["rows"] == [
        ["uncalibrated SIN, mean pulsating torque (%)", 8.2, "8–9", "inside"]
    ]


def test_campaign_cogging_per_set_point_and_its_error():
    """Fig. 7.22: each set-point's cogging minus their mean, in % of the mean's peak."""
    summary, arrays = _campaign()
    d = check_figure_set(campaign_figures(summary, arrays))
    runs = arrays["cogging_runs"]
    mean = runs.mean(axis=0)
    y = values(trace(d, "cogging_error", "3 Nm, 1 Hz")["y"])
    assert_allclose(y, 100 * (runs[4] - mean) / np.max(np.abs(mean)), rtol=1e-5, atol=1e-4)
    assert_allclose(values(trace(d, "cogging_runs", "1 Nm, 0.5 Hz")["y"]), runs[0], **F32)


def test_campaign_with_mismatched_grids_is_refused():
    summary, arrays = _campaign()
    arrays["ripple_pct"] = arrays["ripple_pct"][:, :1]
    with pytest.raises(ValueError, match="ripple_pct has shape"):
        campaign_figures(summary, arrays)


def test_tolerance_distributions():
    rng = np.random.default_rng(2)
    unc, cal = rng.uniform(2, 9, (30, 3)), rng.uniform(0.2, 1.5, (30, 3))
    summary = {
        "configurations": ["SIN", "TDM", "TDM*"],
        "summary": {
            "uncalibrated_pct": {"TDM": {"p10": 1.0, "p50": 2.0, "p90": 3.0}},
            "share_in_thesis_band": {"sin_in_band": 0.5},
        },
    }
    arrays = {
        "uncalibrated_pct": unc,
        "calibrated_pct": cal,
        "epsilon": rng.normal(0.8, 0.01, 30),
        "beta_common_A": rng.normal(0, 0.05, 30),
        "beta_differential_A": rng.uniform(0, 0.1, 30),
    }
    d = check_figure_set(tolerance_figures(summary, arrays))
    boxes = figure_of(d, "tolerance_ripple")["figure"]["data"]
    tdm_cal = [b for b in boxes if b["x"][0] == "TDM" and b["name"] == "calibrated"][0]
    assert_allclose(values(tdm_cal["y"]), cal[:, 1], **F32)
    assert_allclose(
        values(trace(d, "tolerance_epsilon", "system gain epsilon")["x"]), arrays["epsilon"], **F32
    )
    assert table_of(d, "tolerance_shares")["rows"] == [["uncalibrated SIN inside 8–9 %", 50.0]]
    # the percentiles of the common offset are of its magnitude, and say so
    assert "|common current offset| (A)" not in [
        r[0] for r in table_of(d, "tolerance_percentiles")["rows"]
    ]
    summary["summary"]["beta_common_A"] = {"p10": 0.1, "p50": 0.2, "p90": 0.3}
    summary["summary"]["share_in_thesis_band"]["calibrated_prcw_in_band"] = 0.0
    d = check_figure_set(tolerance_figures(summary, arrays))
    assert ["|common current offset| (A)", 0.1, 0.2, 0.3] in table_of(d, "tolerance_percentiles")[
        "rows"
    ]
    shares = dict(table_of(d, "tolerance_shares")["rows"])
    below = np.mean(cal[:, 1:].mean(axis=1) < 0.7)  # rigs better than the calibrated band
    assert shares["calibrated PRCW mean below 0.7 % (better than the band)"] == pytest.approx(
        100 * below
    )
    with pytest.raises(ValueError, match="draws"):
        tolerance_figures(summary, {"uncalibrated_pct": unc, "calibrated_pct": cal[:, :2]})


# ----------------------------------------------------------------------------------------
# Sensitivity


def test_sensitivity_curves_and_contours_rebuild_the_axes():
    """Figs 7.28–7.31 are the swept curves; fig. C.1's grids get back their axes from
    the parameter ranges and the stored array's shape."""
    from ripplelab.sim.ptd import sensitivity

    s = sensitivity(
        cdu_motor(n_enc=512), method="tdm", tau_ref=[1.0, 3.0], n_points=11, grid_points=5
    )
    arrays = {}
    for name, c in s.curves.items():
        arrays[f"{name}_values"], arrays[f"{name}_ripple_pct"] = c.values, c.ripple_pct
    for k, g in enumerate(s.grids):
        arrays[f"grid_{k}_ripple_pct"] = g.ripple_pct
    summary = {k: v for k, v in s.summary().items() if k not in ("curves", "grids")}
    summary["grids"] = [{"x": g.x, "y": g.y, "fixed": g.fixed} for g in s.grids]
    d = check_figure_set(sensitivity_figures(summary, arrays))
    c = s.curves["beta_a"]
    tr = trace(d, "curve_beta_a", "TDM ripple")
    assert_allclose(values(tr["x"]), c.values, **F32)
    assert_allclose(values(tr["y"]), c.ripple_pct, **F32)
    assert figure_of(d, "curve_epsilon")["thesis"] == "fig. 7.31"
    for k, g in enumerate(s.grids):
        f = figure_of(d, f"grid_{k}")["figure"]["data"][0]
        assert_allclose(values(f["x"]), g.x_values, **F32)
        assert_allclose(values(f["y"]), g.y_values, **F32)
        assert_allclose(values(f["z"]), g.ripple_pct, **F32)
    bands = table_of(d, "bands")
    assert bands["rows"][0][0] == "alpha_a" and bands["rows"][0][-1] == "within 5 %"


# ----------------------------------------------------------------------------------------
# Calibration


def test_calibration_tables_and_cogging():
    tau = np.sin(np.arange(64) * 2 * np.pi * 12 / 64) * 0.4
    cal = {
        "alpha": [0.8, 0.81, 0.79],
        "beta": [0.1, -0.2, 0.05],
        "epsilon": 0.8,
        "metrics": {"sensor": "dynamic", "cogging_rms": 0.28},
    }
    d = check_figure_set(calibration_figures(cal, {"tau_cog": tau}, name="cal"))
    # referred to the dynamic sensor (eqs 5.1-5.2), then as the file hands them on (/ eps)
    ab = table_of(d, "alpha_beta")
    assert [r[:3] for r in ab["rows"]] == [
        ["a", 0.8, 0.1],
        ["b", 0.81, -0.2],
        ["c", 0.79, 0.05],
    ]
    assert_allclose([r[3:] for r in ab["rows"]], [[1.0, 0.125], [1.0125, -0.25], [0.9875, 0.0625]])
    assert "file" in ab["columns"][3] and "epsilon" in ab["columns"][4]
    assert "0.8000" in ab["title"]
    assert_allclose(values(trace(d, "cogging", "cogging estimate tau_cog*")["y"]), tau, **F32)
    # without a cogging per set-point, the estimate alone is the calibration's fig. 7.21
    alone = figure_of(d, "cogging")
    assert alone["thesis"] == "fig. 7.21" and alone["title"].endswith("(eq. 5.3, fig. 7.21)")
    with pytest.raises(ValueError, match="tau_cog"):
        calibration_figures(cal, {})


def test_calibration_h1_and_decoupled_torque_when_carried():
    """Figs 7.17/7.18: |H1|, phase and coherence per order; fig. 7.19: the measured
    torque splits into X y (eq. 5.11: tau_meas - z - offset) and the residual z."""
    n = 64
    rng = np.random.default_rng(3)
    order = np.arange(1, 20)
    H = 0.8 * np.exp(1j * rng.normal(0, 0.02, order.size))
    tau_meas, z = rng.normal(0, 0.3, (2, n)), rng.normal(0, 0.1, (2, n))
    rest = 0.1 * z
    arrays = {
        "tau_cog": z.mean(axis=0),
        "gain_order": order,
        "gain_H_real": H.real,
        "gain_H_imag": H.imag,
        "gain_coherence": np.full(order.size, 0.99),
        "gain_kept": order % 8 != 0,
        "tau_meas": tau_meas,
        "z": z,
        "rest": rest,
        "offset": np.array([0.5, -0.5]),
        "cogging_runs": z,
    }
    d = check_figure_set(
        calibration_figures(
            {"alpha": [1, 1, 1], "beta": [0, 0, 0]},
            arrays,
            pole_pairs=4,
            run_labels=["1 Nm", "3 Nm"],
        )
    )
    mag = trace(d, "h1_all_magnitude", "|H1|")
    assert_allclose(values(mag["y"]), np.abs(H), **F32)
    kept = values(trace(d, "h1_kept_phase", "phase of H1")["x"])
    assert 8 not in kept and 16 not in kept and kept.size == 17
    em = values(trace(d, "decoupled", "electromagnetic X y")["y"])
    assert_allclose(em, tau_meas[0] - 0.5 - z[0], **F32)
    assert "1 Nm" in figure_of(d, "decoupled")["title"]
    assert figure_of(d, "decoupled_spectrum")["thesis"] == "fig. 7.20"
    assert_allclose(values(trace(d, "cogging_runs", "3 Nm")["y"]), z[1], **F32)


def test_a_calibrations_charts_are_built_only_when_asked_for():
    """A page asks for a calibration's first chart, then for the others as they come into
    view: the first is built alone, and every stub gives the title and height its built
    figure has."""
    rng = np.random.default_rng(5)
    n, order = 64, np.arange(1, 20)
    z = rng.normal(0, 0.1, (3, n))
    arrays = {
        "tau_cog": z.mean(axis=0),
        "gain_order": order,
        "gain_H_real": np.full(order.size, 0.8),
        "gain_H_imag": np.zeros(order.size),
        "gain_coherence": np.full(order.size, 0.99),
        "tau_meas": rng.normal(0, 0.3, (3, n)),
        "z": z,
        "rest": 0.1 * z,
        "cogging_runs": z,
    }
    fs = calibration_figures(
        {"alpha": [1, 1, 1], "beta": [0, 0, 0]}, arrays, pole_pairs=4, run_labels=["1", "2", "3"]
    )
    stubs = fs.to_dict(View(width=448, first=1))["figures"]
    assert [isinstance(c._figure, go.Figure) for c in fs.figures] == [True] + [False] * (
        len(fs.figures) - 1
    )
    assert len(stubs) == 11 and all(f["stub"] for f in stubs[1:])
    # the result first: the estimate alone (eq. 5.3), then the estimate per set-point
    assert [f["key"] for f in stubs[:3]] == ["cogging", "cogging_runs", "cogging_error"]
    assert_allclose(values(stubs[0]["figure"]["data"][0]["y"]), arrays["tau_cog"], **F32)
    assert stubs[0]["thesis"] == "eq. 5.3" and stubs[1]["thesis"] == "fig. 7.21"
    assert stubs[0]["title"].endswith("(eq. 5.3)")
    keys = tuple(f["key"] for f in stubs[1:])
    built = {f["key"]: f for f in fs.to_dict(View(width=448, keys=keys))["figures"]}
    for stub in stubs[1:]:
        fig = built[stub["key"]]["figure"]["layout"]
        assert stub["title"] == built[stub["key"]]["title"] == fig["title"]["text"], stub["key"]
        assert stub["height"] == fig["height"], stub["key"]


# ----------------------------------------------------------------------------------------
# Compare


def test_compare_overlays_and_metrics_side_by_side():
    a, b = _rig_arrays(), _rig_arrays()
    b["tau_meas"] = b["tau_meas"] * 1.1
    items = [
        {"label": "job 1", "kind": "rig", "metrics": {"pulsating_pct": 1.0}, "runs": a},
        {"label": "job 2", "kind": "rig", "metrics": {"pulsating_pct": 2.0, "x": 3.0}, "runs": b},
        {
            "label": "cal 3",
            "kind": "calibration",
            "metrics": {},
            "cogging": np.ones(8),
            "alpha": [1, 1, 1],
            "beta": [0, 0, 0],
            "epsilon": 0.8,
        },
    ]
    d = check_figure_set(compare_figures(items))
    assert_allclose(
        values(trace(d, "torque", "job 2 measured")["y"]), b["tau_meas"].mean(axis=0), **F32
    )
    t = table_of(d, "metrics")
    assert t["columns"] == ["metric", "job 1", "job 2", "cal 3"]
    assert t["rows"] == [["pulsating_pct", 1.0, 2.0, None], ["x", None, 3.0, None]]
    assert table_of(d, "alpha_beta")["rows"][0][-1] == 0.8
    with pytest.raises(ValueError, match="at least two"):
        compare_figures(items[:1])


def test_the_chart_checks_reject_a_chart_without_units_or_thesis_figure():
    """The checks above can fail: an axis without its unit, a title without its figure."""
    from ripplelab.figures import FigureSet
    from ripplelab.figures._common import figure, line

    for title, x in (("Torque (fig. 4.1)", "angle"), ("Torque", "angle (deg)")):
        fs = FigureSet()
        fs.add(
            "t",
            "fig. 4.1",
            figure(
                [line([0, 1], [1, 2], "tau", x_label="a", x_unit="deg", y_label="t", y_unit="Nm")],
                title=title,
                x=x,
                y="torque (Nm)",
            ),
        )
        with pytest.raises(AssertionError):
            check_figure_set(fs)


# ----------------------------------------------------------------------------------------
# Counts


def test_histograms_of_a_few_motors_count_in_whole_numbers():
    """A count axis (motors, rigs) ticks at whole numbers from 0, however few the counts,
    and its step grows with the largest count; the bins' largest count is numpy's."""
    from ripplelab.figures._common import count_axis, histogram_bins
    from ripplelab.figures.production import production_figures

    before, after = np.array([1.9, 2.5, 4.2]), np.array([0.11, 0.13, 0.15])
    d = check_figure_set(
        production_figures(
            {"summary": {}},
            {"before_pct": before, "after_pct": after, "epsilon": np.array([0.8, 0.82, 0.9])},
        )
    )
    for key in ("production_before", "production_after", "production_epsilon"):
        y = figure_of(d, key)["figure"]["layout"]["yaxis"]
        assert (y["tick0"], y["dtick"]) == (0, 1), key
    assert count_axis("n", 40)["dtick"] == 10 and count_axis("n", 6)["dtick"] == 1
    v = np.random.default_rng(0).normal(size=500)
    bins, largest = histogram_bins(v, 20)
    edges = bins["start"] + bins["size"] * np.arange(22)
    assert largest == np.histogram(v, edges)[0].max()
    assert histogram_bins(np.ones(5), 10) == (None, 5)


def test_a_campaigns_chooser_charts_are_built_only_when_asked_for():
    """The maps, 3D surfaces and harmonic charts (one shown at a time) are built when a
    view asks for them; their stubs give the title and height the built figure has."""
    summary, arrays = _campaign()
    fs = campaign_figures(summary, arrays)
    stubs = {f["key"]: f for f in fs.to_dict(View(width=448, first=1))["figures"][1:]}
    lazy = [k for k in stubs if k.startswith(("surface", "harmonics"))]
    assert len(lazy) == 10
    built = {f["key"]: f for f in fs.to_dict(View(width=448, keys=tuple(lazy)))["figures"]}
    for k in lazy:
        fig = built[k]["figure"]["layout"]
        assert stubs[k]["title"] == built[k]["title"] == fig["title"]["text"]
        assert stubs[k]["height"] == fig["height"]
        assert stubs[k].get("wide") == built[k].get("wide")
