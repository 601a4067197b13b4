"""Chapter 4: theoretical comparison of the PRCW methods (§4.1–§4.5).

As in §4.1 the current controller is assumed to follow the reference exactly and the
torque is eq. 2.3 on the same motor the methods were computed for. Pulsating torque is
the RMS variation in % of full scale, the full scale being the 5 Nm reference torque
("reference", see :mod:`sim.evaluate`); current is the total RMS current's increase over
the MCM (§4.2.1), the MCM being the unconstrained shape of the back EMF.

The motor is the thesis's pole count (P = 8) on a 4096-state encoder; the percentages do
not depend on the back EMF's amplitude, which is 1 V·s/rad here. Except where a study
says otherwise, the star constraint is imposed (§4.4.1: "the comparisons described so far
were done with a star connection constraint").
"""

from __future__ import annotations

import numpy as np

from ..evaluate import harmonics_above, pulsating_pct, torque, waveform
from ..motor import Motor, cogging_from_harmonics, ideal_trapezoid, sinusoidal, trapezoidal
from .result import StudyResult

P = 8
N_ENC = 4096
TAU_REF = 5.0
METHODS = ("fdm", "tdm", "plm", "sin", "mcm")
PRCW = ("fdm", "tdm", "plm")
FDM_LIMITS = {"L": 17, "N": 17}
"""§4.3.2, §4.4: the trapezoid's series ends at the 17th, and so does the FDM's current
(it 'could only compensate up to the 33rd', M = N + L = 34)."""


def _w(motor: Motor, method: str, star: bool):
    """One method on the chapter's motor, the FDM with the chapter's limits (§4.1)."""
    opts = FDM_LIMITS if method == "fdm" else {}
    return waveform(motor, method, TAU_REF, star=star, **opts)


def sinusoidal_motor() -> Motor:
    """Balanced sinusoidal back EMF of §4.3.1."""
    return sinusoidal(P=P, k_peak=1.0, n_enc=N_ENC)


def trapezoidal_motor(**kw) -> Motor:
    """Trapezoid of §4.3.2: linear rise 0–30°, flat top, odd harmonics up to the 17th."""
    return trapezoidal(P=P, k_peak=1.0, rise_deg=30.0, n_max=17, n_enc=N_ENC, **kw)


def _performance(motor: Motor, name: str, title: str, thesis: dict, section: str) -> StudyResult:
    ws = {m: _w(motor, m, m != "mcm") for m in METHODS}
    cols = ["quantity"] + [m.upper() for m in METHODS]
    rows = [
        ["% pulsating torque"] + [ws[m].pulsating_pct for m in METHODS],
        ["% current increase"] + [ws[m].increase_over_mcm_pct for m in METHODS],
    ]
    return StudyResult(
        name=name,
        title=title,
        section=section,
        columns=cols,
        rows=rows,
        thesis={"% pulsating torque": thesis["pulsating"], "% current increase": thesis["current"]},
        full_scale="the 5 Nm reference torque",
        notes=[
            "Star constraint imposed on FDM, TDM and PLM (§4.4.1); SIN is balanced; MCM is "
            "the back EMF's own shape, the baseline of the current increase (§4.2.1).",
        ],
        series={
            "theta_e_deg": np.rad2deg(np.mod(motor.theta_e, 2 * np.pi))[: N_ENC // P].tolist(),
            **{f"i_a_{m}": ws[m].I_ref[: N_ENC // P, 0].tolist() for m in METHODS},
            **{f"tau_{m}": ws[m].tau[: N_ENC // P].tolist() for m in METHODS},
        },
    )


def table_4_1() -> StudyResult:
    """Table 4.1 / fig. 4.1: sinusoidal back EMF — every method gives the same current."""
    return _performance(
        sinusoidal_motor(),
        "table-4.1",
        "Performance of PRCW methods with a sinusoidal back EMF (Table 4.1)",
        {"pulsating": [0.0] * 5, "current": [0.0] * 5},
        "§4.3.1",
    )


def table_4_2() -> StudyResult:
    """Table 4.2 / fig. 4.2: trapezoidal back EMF."""
    m = trapezoidal_motor()
    res = _performance(
        m,
        "table-4.2",
        "Performance of PRCW methods with a trapezoidal back EMF (Table 4.2)",
        {"pulsating": [0.0, 0.0, 0.0, 4.3, 11.5], "current": [3.6, 2.7, 2.7, 2.5, 0.0]},
        "§4.3.2",
    )
    ideal = ideal_trapezoid(m.theta_e)
    err = np.sqrt(np.mean((m.K[:, 0] - ideal) ** 2)) / np.sqrt(np.mean(ideal**2))
    res.notes.append(
        f"Truncation after the 17th harmonic: RMS error {100 * err:.2f} % of the ideal "
        "trapezoid (§4.3.2 asks for less than 1 %)."
    )
    return res


def table_4_3() -> StudyResult:
    """Table 4.3 / fig. 4.6: current increase with and without the star constraint."""
    m = trapezoidal_motor()
    cols = ["quantity"] + [x.upper() for x in PRCW]
    ws = {(x, s): _w(m, x, s) for x in PRCW for s in (True, False)}
    rows = [
        ["% current increase (with star constraint)"]
        + [ws[x, True].increase_over_mcm_pct for x in PRCW],
        ["% current increase (without star constraint)"]
        + [ws[x, False].increase_over_mcm_pct for x in PRCW],
    ]
    rev = slice(0, N_ENC // P)
    series = {
        f"i_{x}_{'star' if s else 'free'}_{p}": ws[x, s].I_ref[rev, i].tolist()
        for (x, s) in ws
        for i, p in enumerate("abc")
    }
    series |= {f"sum_{x}": np.sum(ws[x, True].I_ref[rev], axis=1).tolist() for x in PRCW}
    return StudyResult(
        name="table-4.3",
        title="Current increase with and without the star constraint (Table 4.3)",
        section="§4.4.1",
        columns=cols,
        rows=rows,
        thesis={
            "% current increase (with star constraint)": [3.6, 2.7, 2.7],
            "% current increase (without star constraint)": [0.7, 0.7, 2.7],
        },
        full_scale="the 5 Nm reference torque",
        notes=["The PLM has i_0 = 0 by construction, so the star flag does not change it."],
        series=series,
    )


def _sweep(name, title, section, xs, x_label, make_motor, thesis_note, notes) -> StudyResult:
    cols = [x_label]
    for q in ("avg torque %", "pulsating %", "current increase %"):
        cols += [f"{m.upper()} {q}" for m in PRCW]
    rows = []
    for x in xs:
        motor = make_motor(x)
        ws = [_w(motor, m, True) for m in PRCW]
        rows.append(
            [x]
            + [100.0 * w.tau_mean / TAU_REF for w in ws]
            + [w.pulsating_pct for w in ws]
            + [w.increase_over_mcm_pct for w in ws]
        )
    return StudyResult(
        name=name,
        title=title,
        section=section,
        columns=cols,
        rows=rows,
        thesis=thesis_note,
        full_scale="the 5 Nm reference torque",
        notes=notes,
    )


def fig_4_3() -> StudyResult:
    """Fig. 4.3: phase B's back EMF scaled 97–103 %."""
    return _sweep(
        "fig-4.3",
        "Performance when phase B's magnitude varies (fig. 4.3)",
        "§4.3.3",
        [97.0, 98.0, 99.0, 100.0, 101.0, 102.0, 103.0],
        "phase B scaling %",
        lambda x: trapezoidal_motor(scale=(1.0, x / 100.0, 1.0)),
        {"FDM pulsating % at ±3 %": 0.5, "TDM, PLM pulsating %": 0.0},
        [
            "The FDM computes from phase A's series and assumes balanced phases (§2.5.1); "
            "TDM and PLM use each phase's own table.",
        ],
    )


def fig_4_4() -> StudyResult:
    """Fig. 4.4: phase B shifted −3° to +3° (mechanical degrees, 8x in electrical)."""
    return _sweep(
        "fig-4.4",
        "Performance when phase B's phase varies (fig. 4.4)",
        "§4.3.3",
        [-3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0],
        "phase B offset (mechanical deg)",
        lambda x: trapezoidal_motor(shift_deg=(0.0, P * x, 0.0)),
        {"FDM pulsating % at 3°": 6.0, "TDM, PLM pulsating %": 0.0},
        [
            "The offset is read in mechanical degrees (P = 8, so 3° is 24 electrical "
            "degrees): the thesis did its analysis in mechanical position (§7 preamble), and "
            "only this reading reproduces all three panels of fig. 4.4 — the FDM's ~6 % "
            "ripple and ~2.5 % loss of average torque at 3°, and the TDM/PLM current rising "
            "to ~3.5–5 %. Read as 3 electrical degrees the FDM ripple would be 0.6 %.",
        ],
    )


def fig_4_5() -> StudyResult:
    """Fig. 4.5: 1 Nm of cogging at a single electrical harmonic 1–40 (trapezoidal EMF)."""
    base = trapezoidal_motor()
    cols = ["cogging harmonic"]
    cols += [f"{m.upper()} pulsating %" for m in PRCW]
    cols += [f"{m.upper()} current increase %" for m in PRCW]
    rows = []
    for h in range(1, 41):
        cog = cogging_from_harmonics(P=P, harmonics=[(h, 1.0, 0.0)], n_enc=N_ENC)
        ws = [_w(base.with_cogging(cog), m, True) for m in PRCW]
        rows.append([h] + [w.pulsating_pct for w in ws] + [w.increase_over_mcm_pct for w in ws])
    return StudyResult(
        name="fig-4.5",
        title="Compensating 1 Nm of cogging at one harmonic (fig. 4.5)",
        section="§4.4",
        columns=cols,
        rows=rows,
        thesis={
            "FDM": "cancels only multiples of 3, up to the 33rd (M = N + L = 34); current "
            "rises to ~1e5 % at the highest",
            "TDM, PLM": "cancel every harmonic 1–40 with little extra current",
        },
        full_scale="the 5 Nm reference torque",
        notes=["Electrical harmonic orders; FDM limits L = N = 17 (§4.4); star constraint."],
    )


def fig_4_7() -> StudyResult:
    """Fig. 4.7: current harmonics above the 17th for the trapezoidal back EMF."""
    m = trapezoidal_motor()
    cols = ["harmonic"] + [x.upper() for x in PRCW]
    ws = {x: _w(m, x, True) for x in PRCW}
    amps = {}
    for x in PRCW:
        orders, amps[x] = harmonics_above(ws[x].I_ref, P, 17, up_to=35)
    rows = [[int(o)] + [float(amps[x][i]) for x in PRCW] for i, o in enumerate(orders)]
    cut = _lowpass_electrical(ws["tdm"].I_ref, P, 17)
    ripple_cut = pulsating_pct(torque(m, cut), TAU_REF)
    return StudyResult(
        name="fig-4.7",
        title="Current harmonics above the harmonic limit, trapezoidal EMF (fig. 4.7)",
        section="§4.5",
        columns=cols,
        rows=rows,
        thesis={"TDM 19th harmonic": "about 0.1 % of the fundamental", "FDM": "none above 17"},
        full_scale="",
        units="current harmonics in % of the fundamental",
        notes=[
            f"TDM with every harmonic above the 17th removed: {ripple_cut:.3f} % pulsating "
            "torque (§4.5: 'still no noticeable pulsating torque').",
        ],
    )


def _lowpass_electrical(I: np.ndarray, P: int, limit: int) -> np.ndarray:
    X = np.fft.rfft(I, axis=0)
    keep = np.zeros(X.shape[0], dtype=bool)
    keep[: limit * P + 1 : P] = True
    return np.fft.irfft(np.where(keep[:, None], X, 0.0), n=I.shape[0], axis=0)


STUDIES = {
    "table-4.1": table_4_1,
    "table-4.2": table_4_2,
    "table-4.3": table_4_3,
    "fig-4.3": fig_4_3,
    "fig-4.4": fig_4_4,
    "fig-4.5": fig_4_5,
    "fig-4.7": fig_4_7,
}
