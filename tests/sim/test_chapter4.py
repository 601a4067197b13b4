"""Chapter 4's published numbers, within 15 % relative or 0.3 percentage points."""

import pytest

from ripplelab.sim.studies import run_study


def close(measured, thesis):
    return abs(measured - thesis) <= max(0.15 * abs(thesis), 0.3)


@pytest.fixture(scope="module")
def t42():
    return run_study("table-4.2")


@pytest.mark.parametrize(
    ("method", "thesis"), [("FDM", 3.6), ("TDM", 2.7), ("PLM", 2.7), ("SIN", 2.5)]
)
def test_table_4_2_current_increase_over_mcm(t42, method, thesis):
    assert close(t42.cell("% current increase", method), thesis)


@pytest.mark.parametrize(("method", "thesis"), [("SIN", 4.3), ("MCM", 11.5)])
def test_table_4_2_pulsating_torque_of_the_baselines(t42, method, thesis):
    assert close(t42.cell("% pulsating torque", method), thesis)


@pytest.mark.parametrize("method", ["FDM", "TDM", "PLM"])
def test_table_4_2_prcw_methods_remove_all_ripple(t42, method):
    assert t42.cell("% pulsating torque", method) < 1e-9


def test_table_4_1_sinusoidal_emf_all_zero():
    r = run_study("table-4.1")
    for row in r.rows:
        assert all(abs(v) < 1e-9 for v in row[1:]), row


def test_table_4_3_without_star_constraint():
    r = run_study("table-4.3")
    label = "% current increase (without star constraint)"
    for method, thesis in (("FDM", 0.7), ("TDM", 0.7), ("PLM", 2.7)):
        assert close(r.cell(label, method), thesis), method
    star = "% current increase (with star constraint)"
    for method in ("FDM", "TDM"):  # removing the constraint lowers the current
        assert r.cell(label, method) < r.cell(star, method)
    assert r.cell(label, "PLM") == pytest.approx(r.cell(star, "PLM"))


def test_fig_4_3_phase_b_scaling_only_affects_the_fdm():
    r = run_study("fig-4.3")
    fdm = dict(zip(r.column("phase B scaling %"), r.column("FDM pulsating %"), strict=True))
    assert close(fdm[103.0], 0.5) and close(fdm[97.0], 0.5)
    assert max(r.column("TDM pulsating %")) < 1e-9
    assert max(r.column("PLM pulsating %")) < 1e-9


def test_fig_4_4_fdm_ripples_about_6_percent_at_3_degrees_tdm_plm_none():
    r = run_study("fig-4.4")
    fdm = dict(
        zip(r.column("phase B offset (mechanical deg)"), r.column("FDM pulsating %"), strict=True)
    )
    assert close(fdm[3.0], 6.0) and close(fdm[-3.0], 6.0)
    assert max(r.column("TDM pulsating %")) < 1e-9
    assert max(r.column("PLM pulsating %")) < 1e-9


def test_fig_4_5_fdm_cancels_only_multiples_of_3_tdm_plm_cancel_all():
    r = run_study("fig-4.5")
    for row in r.rows:
        h = row[0]
        fdm, tdm, plm = (r.cell(h, f"{m} pulsating %") for m in ("FDM", "TDM", "PLM"))
        assert tdm < 1e-9 and plm < 1e-9, h
        if h % 3 == 0 and h <= 33:
            assert fdm < 1e-6, h
        else:  # 1 Nm peak left uncancelled is 0.707 Nm RMS, 14.1 % of 5 Nm
            assert fdm == pytest.approx(100 * 0.5**0.5 / 5, rel=1e-3), h
    # the FDM's current explodes at high harmonics (fig. 4.5: ~1e5 % at the top)
    assert r.cell(30, "FDM current increase %") > 1e3
    assert r.cell(30, "TDM current increase %") < 10


def test_fig_4_7_tdm_harmonics_above_the_17th_are_small():
    r = run_study("fig-4.7")
    assert max(r.column("FDM")) < 1e-9
    assert max(r.column("TDM")) < 0.5  # thesis: the 19th at ~0.1 % of the fundamental
