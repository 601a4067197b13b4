"""The campaign over rigs whose current chains are drawn within the datasheet limits."""

import json

import numpy as np

from ripplelab.cli import main


def test_tolerance_study_runs_and_reports_percentiles():
    from ripplelab.sim.campaign.tolerance import study_settings, tolerance_study

    s = study_settings(speeds_hz=(0.5, 1.0), torques=(1.0, 5.0), configurations=("SIN", "TDM"))
    seen = []
    st = tolerance_study(2, seed=3, settings=s, progress=lambda f, m: seen.append(f))
    assert st.uncalibrated_pct.shape == (2, 2) and st.calibrated_pct.shape == (2, 2)
    assert seen[-1] == 1.0
    # calibration takes out what the parts put in: every rig ends far below uncalibrated
    k = st.configurations.index("TDM")
    assert np.all(st.calibrated_pct[:, k] < st.uncalibrated_pct[:, k] / 3)
    summ = st.summary()
    assert summ["median_draw"] in (0, 1)
    assert all(0.0 <= v <= 1.0 for v in summ["share_in_thesis_band"].values())
    d = json.loads(json.dumps(st.to_dict()))
    assert len(d["sensors"]) == 2 and "summary" in d


def test_tolerance_cli(capsys):
    rc = main(["campaign", "--tolerance", "2", "--speeds", "0.5", "1.0", "--torques", "1", "5"])
    assert rc == 0
    out = capsys.readouterr().out
    assert "2 rigs" in out and "p50" in out and "median rig" in out
    assert main(["campaign", "--tolerance", "0"]) == 2
    assert "at least one rig" in capsys.readouterr().err


def test_median_draw_is_the_lower_median_and_each_rig_identifies_46_3():
    from ripplelab.sim.campaign.tolerance import ToleranceStudy
    from ripplelab.sim.rig import cdu_rig
    from ripplelab.sim.rig.tolerance import PartTolerances, with_chain

    y = np.array([[6.0, 3.0], [6.0, 1.0], [6.0, 2.0], [6.0, 4.0]])
    st = ToleranceStudy(
        seed=0,
        configurations=("SIN", "TDM"),
        sensors=[None] * 4,
        epsilon=np.full(4, 0.8),
        uncalibrated_pct=y,
        calibrated_pct=y / 10,
        beta_common_A=np.zeros(4),
        beta_differential_A=np.zeros(4),
    )
    assert st.median_draw == 2  # sorted 1, 2, 3, 4: the lower middle is 2.0, draw 2
    from ripplelab.sim.rig import plant_identification

    cs = PartTolerances().draw_many(1, seed=5)[0]
    r = with_chain(cdu_rig(), cs)
    assert r.current_sensor == cs and abs(r.alpha[0] - 1.0) > 0.005
    # §7.2.1 on that rig, through its own chain, finds eq. 7.1's 46.3 A (the fit's bias
    # is -0.2 %), whatever the chain's alpha_a
    assert abs(plant_identification(r).Ko / 46.3 - 1.0) < 0.005


def test_the_default_chain_is_still_the_median_of_the_recorded_study():
    """The default current chain is the lower median (by uncalibrated TDM) of the 200-draw
    study recorded in data/tolerance_study_200.json. Re-run with today's code, the median
    draw and the nearest draws on either side whose recorded ripple differs from the
    median's by more than twice the tolerance still lie below and above it, and every
    re-run reproduces its record within 1e-3 % of T_max (5e-5 Nm RMS: far above the
    rounding that differs between platforms, far below any change of the rig or motor
    physics). When this fails, the study must be re-run and the default re-chosen."""
    import pathlib

    from ripplelab.sim.campaign.tolerance import MEDIAN_DRAW, STUDY_DRAWS, STUDY_SEED, run_draw
    from ripplelab.sim.rig.tolerance import PartTolerances

    tol = 1e-3  # % of T_max
    rec = json.loads((pathlib.Path(__file__).parent / "data/tolerance_study_200.json").read_text())
    assert (rec["seed"], rec["draws"]) == (STUDY_SEED, STUDY_DRAWS)
    k = rec["configurations"].index("TDM")
    y = np.array([row[k] for row in rec["uncalibrated_pct"]])
    order = np.argsort(y, kind="stable")
    mid = (len(y) - 1) // 2
    assert order[mid] == MEDIAN_DRAW
    below = next(i for i in order[mid - 1 :: -1] if y[MEDIAN_DRAW] - y[i] > 2 * tol)
    above = next(i for i in order[mid + 1 :] if y[i] - y[MEDIAN_DRAW] > 2 * tol)
    draws = PartTolerances().draw_many(STUDY_DRAWS, seed=STUDY_SEED)
    now = {}
    for i in (below, MEDIAN_DRAW, above):
        one = run_draw(draws[i])
        assert one["configurations"] == tuple(rec["configurations"])
        for stage in ("uncalibrated_pct", "calibrated_pct"):
            np.testing.assert_allclose(
                one[stage], rec[stage][i], atol=tol, err_msg=f"draw {i}, {stage}"
            )
        now[i] = one["uncalibrated_pct"][k]
    assert now[below] < now[MEDIAN_DRAW] < now[above]
