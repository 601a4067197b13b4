"""``ripplelab calibrate``: PTD calibration of a real rig's log (§5.2–5.4)."""

from __future__ import annotations

import json

from ._files import writing
from ._plot import add_plot_argument, check_plot_path, write_plot

ORDER = 60
"""Place in the list of ``ripplelab --help`` (``ripplelab.cli``)."""


def register(sub) -> None:
    p = sub.add_parser(
        "calibrate",
        help="PTD calibration of a rig log: alpha, beta, epsilon and the cogging estimate",
        description="Decouple the pulsating torque of a rig log into current-scaling "
        "(alpha) and offset (beta) errors and the cogging torque (Heins 2008, §5.2; a "
        "dynamic sensor with the system gain epsilon, §5.3–5.4). Log CSV: "
        "run,encoder,i_a,i_b,i_c,torque (reference currents in A, torque in Nm as scaled "
        "with the sensor's datasheet gain, one row per encoder state); back-EMF CSV: "
        "encoder,k_a,k_b,k_c (V·s/rad). See the README for the formats.",
    )
    p.add_argument("--log", required=True, metavar="LOG.csv", help="rig log CSV")
    p.add_argument("--emf", required=True, metavar="EMF.csv", help="back-EMF CSV")
    p.add_argument(
        "--epsilon",
        type=float,
        default=None,
        metavar="E",
        help="system gain of a dynamic sensor (§5.4); estimated from injected "
        "harmonics in the log when omitted",
    )
    p.add_argument(
        "--sensor",
        choices=("auto", "full", "dynamic"),
        default="auto",
        help="whether the torque sensor measures the average torque (full) or "
        "not (dynamic); auto decides from the log",
    )
    p.add_argument(
        "--model",
        choices=("auto", "shared", "residual"),
        default="auto",
        help="one cogging for all runs (shared) or the thesis's residual per "
        "set-point; auto: shared with two or more set-points",
    )
    p.add_argument(
        "--pole-pairs",
        type=int,
        default=None,
        metavar="P",
        help="pole pairs (default: from the back EMF's fundamental)",
    )
    p.add_argument(
        "--encoder-states",
        type=int,
        default=None,
        metavar="N",
        help="encoder states per revolution (default: the back-EMF table's rows, one per "
        "state, when the log's runs cover exactly those states; else the power of two "
        "above the log's largest state)",
    )
    p.add_argument(
        "--method",
        default="tdm",
        metavar="NAME",
        help="PRCW method of the calibrated tables (tdm, fdm, plm; * for star)",
    )
    p.add_argument(
        "--torque",
        type=float,
        nargs="+",
        default=None,
        metavar="NM",
        help="set-points of the calibrated tables (default: the log's)",
    )
    p.add_argument(
        "--out",
        default=None,
        metavar="FILE",
        help="write the calibration file (JSON) for `ripplelab export`",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_plot_argument(p)
    p.set_defaults(handler=run)


def run(args) -> int:
    import numpy as np

    from ripplelab.sim.ptd.calibration_file import save_calibration
    from ripplelab.sim.ptd.log_calibration import SENSOR_REFERENCE, TRUE_REFERENCE, calibrate_log

    plot = check_plot_path(args.plot)
    if args.pole_pairs is not None and args.pole_pairs < 1:
        raise ValueError(f"--pole-pairs must be at least 1, got {args.pole_pairs}")
    log, K = _read_files(args.log, args.emf, args.encoder_states)
    method = args.method
    res = calibrate_log(
        log,
        K,
        P=args.pole_pairs,
        sensor=args.sensor,
        epsilon=args.epsilon,
        model=args.model,
        method=method.rstrip("*"),
        star=method.endswith("*"),
        tau_ref=args.torque,
    )
    if args.out:
        with writing("--out", args.out):
            save_calibration(res.calibration, args.out)
    d = res.decoupling
    if plot is not None:
        write_plot(_figures(res, log), plot, f"ripplelab calibrate: {args.log}")
    if args.json:
        out = res.summary()
        out["runs"] = list(log.runs)
        out["calibration_file"] = args.out
        print(json.dumps(out))
        return 0
    print(
        f"log {args.log}: {len(log.runs)} run(s), {log.n_enc} encoder states, "
        f"{int(log.samples.min())}+ revolution(s) per run"
    )
    for note in res.notes:
        print(f"  {note}")
    print(f"sensor {d.sensor}, model {d.model}; phases a, b, c")
    print(f"  {SENSOR_REFERENCE}:")
    print("    alpha      " + "  ".join(f"{v:9.5f}" for v in d.alpha))
    print("    beta (A)   " + "  ".join(f"{v:9.5f}" for v in d.beta))
    print(f"  epsilon      {d.epsilon:9.5f} ({res.epsilon_source})")
    cal = res.calibration
    ref = TRUE_REFERENCE if cal.units == "true" else SENSOR_REFERENCE
    print(f"  handed on in the calibration file, {ref}:")
    print("    alpha      " + "  ".join(f"{v:9.5f}" for v in cal.alpha))
    print("    beta (A)   " + "  ".join(f"{v:9.5f}" for v in cal.beta))
    cog = d.tau_cog
    spec = np.abs(np.fft.rfft(cog)) * 2 / cog.size
    top = np.argsort(-spec)[:4]
    orders = ", ".join(f"{int(m)} ({spec[m]:.3g} Nm)" for m in top if spec[m] > 0)
    print(
        f"  cogging      {np.sqrt(np.mean(cog**2)):9.5f} Nm RMS, peak {np.max(np.abs(cog)):.4g} "
        f"Nm (torque sensor); largest mechanical orders {orders}"
    )
    if cal.units == "true":
        c = cal.tau_cog
        print(
            f"               {np.sqrt(np.mean(c**2)):9.5f} Nm RMS, peak {np.max(np.abs(c)):.4g} "
            "Nm in true units (the calibration file)"
        )
    print(
        f"  residual     {d.residual_rms:9.5f} Nm RMS after the cogging estimate "
        f"('rest' {d.rest_rms:.4g} Nm RMS; torque sensor)"
    )
    if len(log.runs) > 1:
        print(f"  cogging spread between set-points {d.cogging_spread_pct():.2f} % (fig. 7.22)")
    if args.out:
        print(f"calibration written to {args.out}")
    return 0


def _read_files(log_path: str, emf_path: str, encoder_states: int | None):
    """The log and the back-EMF table, the log read first (its errors said first). The
    log at ``encoder_states``; when not given, at the power of two above its largest state
    (``sim.ptd.logs.read_log``'s default), or else at the table's states (one row per
    state) if every run covers exactly those; a log on neither keeps the first refusal."""
    from ripplelab.sim.ptd.logs import read_emf, read_log

    if encoder_states is not None:
        return read_log(log_path, encoder_states=encoder_states), read_emf(emf_path)
    try:
        log = read_log(log_path)
    except ValueError as first:
        try:
            K = read_emf(emf_path)
            return read_log(log_path, encoder_states=K.shape[0]), K
        except ValueError:
            raise first from None
    return log, read_emf(emf_path)


def _figures(res, log):
    """The calibration page's figures from the arrays a calibration job stores: H1 at every
    order (figs 7.17, 7.18), the cogging per set-point (7.21, 7.22), the decoupled torque
    (7.19, 7.20)."""
    from ripplelab.figures.calibration import calibration_figures
    from ripplelab.figures.calibration_arrays import decoupled_arrays, gain_arrays

    d, cal = res.decoupling, res.calibration
    arrays = {"tau_cog": cal.tau_cog, **decoupled_arrays(log.tau_meas, d)}
    if d.tau_cog_runs.shape[0] > 1:
        arrays["cogging_runs"] = d.tau_cog_runs
    if res.gain is not None:
        arrays.update(gain_arrays(res.gain))
    summary = res.summary()
    summary.pop("tau_cog", None)
    return calibration_figures(
        {"alpha": list(d.alpha), "beta": list(d.beta), "epsilon": d.epsilon, "metrics": summary},
        arrays,
        pole_pairs=cal.P,
        run_labels=list(log.runs),
    )
