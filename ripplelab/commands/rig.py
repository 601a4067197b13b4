"""``ripplelab rig``: the simulated test rig (chapter 6) and the experiments of §7.1–7.3.

``ripplelab rig run --method NAME [--star] --speed-hz F (--torque NM | --torques NM ..)
[--motor FILE] [--log-out LOG.csv] [--revs N] [--seed S] [--json]`` runs operating points
on the rig (and writes their log); ``ripplelab rig EXPERIMENT [--json]`` runs an
experiment (back-emf, cogging, plant, tracking, proportionality, brake) and compares it
with the thesis, every figure with its unit.
"""

from __future__ import annotations

import argparse
import json
from functools import partial

from ripplelab.commands import plain

from ._files import load_motor
from ._plot import add_plot_argument, check_plot_path, write_plot

ORDER = 40
"""Place in the list of ``ripplelab --help`` (``ripplelab.cli``)."""

EXPERIMENT_HELP = {
    "back-emf": "back EMF over 0.5-1.0 Hz with the external drive (figs 7.2-7.4, 7.10, 7.11)",
    "cogging": "dynamic cogging measurement, motor unpowered (figs 7.12-7.16)",
    "plant": "plant identification, step response and Ziegler-Nichols tuning (figs 7.6, 7.7)",
    "tracking": "current tracking error and duty over the operating range (figs 7.8, 7.9)",
    "proportionality": "torque proportional to current by injected harmonics (fig. 7.5)",
    "brake": "eddy-current brake capability (§7.3)",
}


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "rig",
        help="simulated test rig: run an operating point or an experiment of chapter 7",
        description=plain(__doc__),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = p.add_subparsers(dest="rig_command", metavar="EXPERIMENT")
    sub.required = True
    r = sub.add_parser(
        "run",
        help="run operating points on the rig and optionally write their log",
        description="Run a PRCW method's table at one or more torque set-points on the "
        "simulated rig and print what was measured. The motor is the cdu preset or a "
        "motor file of any pole count and encoder resolution: the rig's encoder has the "
        "motor's table length (Gray code for 2^n states, binary otherwise), its other "
        "parts are the cdu rig's. Refused before anything runs, with what to change: a "
        "speed whose 6th electrical torque order (6 P f) reaches a fifth of the torque "
        "sensor's 756 Hz resonance (§6.3.2), a set-point the brake cannot hold (§7.3), an "
        "encoder too coarse for the 18th electrical order. --log-out writes the "
        "position-based log in the import format of 'ripplelab calibrate': "
        "run,encoder,i_a,i_b,i_c,torque with the "
        "reference currents (A) and the measured torque (Nm, the sensor's datasheet "
        "scaling), one row per encoder state and revolution, run numbered 1, 2, ... per "
        "set-point.",
    )
    r.add_argument("--method", required=True, help="sin, mcm, fdm, tdm or plm ('*': star)")
    r.add_argument("--star", action="store_true", help="impose the star constraint")
    r.add_argument("--speed-hz", type=float, required=True, help="set speed (Hz)")
    tq = r.add_mutually_exclusive_group(required=True)
    tq.add_argument("--torque", type=float, help="torque set-point (Nm)")
    tq.add_argument(
        "--torques", type=float, nargs="+", metavar="NM", help="several set-points (Nm)"
    )
    r.add_argument(
        "--motor",
        default=None,
        metavar="FILE",
        help="motor JSON file, any pole count and encoder states (default: the cdu preset)",
    )
    r.add_argument("--log-out", default=None, metavar="LOG.csv", help="write the rig log")
    r.add_argument("--revs", type=int, default=2, help="logged revolutions (default 2)")
    r.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    r.add_argument("--L", type=int, default=None, help="FDM back-EMF harmonic limit (9)")
    r.add_argument("--N", type=int, default=None, help="FDM current harmonic limit")
    r.add_argument("--json", action="store_true", help="print one JSON object")
    add_plot_argument(r)
    r.set_defaults(handler=_run)
    for name, text in EXPERIMENT_HELP.items():
        e = sub.add_parser(name, help=text)
        e.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
        e.add_argument("--json", action="store_true", help="print one JSON object")
        e.set_defaults(handler=partial(_experiment, name))


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return str(v)


def _run(args) -> int:
    from ripplelab.sim.methods import describe
    from ripplelab.sim.rig import rig_for

    plot = check_plot_path(args.plot)
    info, star, options = _method(args)
    motor = _motor(args)
    torques = [args.torque] if args.torques is None else list(args.torques)
    rig = rig_for(motor)
    _check_request(args, motor, rig, torques)
    out = _run_points(args, motor, rig, info, star, options, torques)
    if args.log_out:
        _write_log(args.log_out, [(str(m["run"]), res) for m, res in out])
    label = describe(info.name, star)
    if plot is not None:  # the first set-point's run
        _plot_run(plot, out[0], info.name, motor.P, torques[0], args.speed_hz)
    if args.json:
        print(json.dumps(_run_document(args, info.name, label, out)))
        return 0
    for m, _ in out:
        _print_run(m, label)
    if args.log_out:
        n = sum(r.revs * r.n_enc for _, r in out)
        print(f"log ({len(out)} run(s), {n} rows, run,encoder,i_a,i_b,i_c,torque): {args.log_out}")
    return 0


def _method(args):
    """The method's registry entry, whether the star is imposed and the FDM's options."""
    from ripplelab.sim.methods import get_method

    info = get_method(args.method)
    star = bool(args.star or str(args.method).endswith("*"))
    options = {}
    if info.name == "fdm":
        from ripplelab.sim.thesis import FDM_L

        options = {"L": FDM_L if args.L is None else args.L}
        if args.N is not None:
            options["N"] = args.N
    elif args.L is not None or args.N is not None:
        raise ValueError("--L and --N are options of the FDM only")
    return info, star, options


def _motor(args):
    """The motor of ``--motor``, or the cdu preset."""
    if args.motor is None:
        from ripplelab.sim.motor import cdu_motor

        return cdu_motor()
    return load_motor(args.motor)


def _torque_option(args) -> str:
    return "--torque" if args.torques is None else "--torques"


def _check_request(args, motor, rig, torques) -> None:
    """Refuse what the rig cannot measure before anything runs (``sim.rig.limits``)."""
    from ripplelab.sim.rig import check_rig_request

    check_rig_request(
        pole_pairs=motor.P,
        n_enc=motor.n_enc,
        speeds_hz=[args.speed_hz],
        torques=torques,
        rig=rig,
        names={"speed": "--speed-hz", "torque": _torque_option(args), "motor": "--motor"},
    )


def _run_points(args, motor, rig, info, star, options, torques) -> list[tuple[dict, object]]:
    """Each set-point's run on the rig with its figures, run numbered 1, 2, ...; a run
    the rotor cannot complete (it stalls) is refused naming the options to raise."""
    from ripplelab.sim.rig import OperatingPoint, run_method

    out = []
    for k, t in enumerate(torques):
        try:
            res = run_method(
                motor,
                args.method,
                OperatingPoint(tau_ref=t, f_hz=args.speed_hz),
                rig,
                star=star,
                revs=args.revs,
                seed=args.seed + k,
                **options,
            )
        except RuntimeError as e:  # the rotor slowed down or stalled (sim.rig.results)
            raise ValueError(
                f"--speed-hz {args.speed_hz:g} Hz, {_torque_option(args)} {t:g} Nm: {e}; "
                f"give a higher --speed-hz or {_torque_option(args)}"
            ) from e
        m = {"method": info.name, "star": bool(star or info.always_star)}
        m.update({k2: _plain(v) for k2, v in res.metrics().items()})
        m.update(_current_figures(res.i_true))
        m["motor"] = motor.name
        m["pole_pairs"] = motor.P
        m["encoder_states"] = motor.n_enc
        m["encoder"] = rig.encoder.kind
        m["run"] = k + 1
        out.append((m, res))
    return out


def _plot_run(plot, first, method: str, pole_pairs: int, tau_ref: float, f_hz: float) -> None:
    """The figures of the first set-point's run as an HTML file."""
    from ripplelab.figures.run import run_figures, run_label

    m0, res0 = first
    names = ("tau_meas", "tau_true", "i_ref", "i_fb", "i_true", "omega")
    title = run_label({"method": method, "star": m0["star"], "tau_ref": tau_ref, "f_hz": f_hz})
    fs = run_figures({n: getattr(res0, n) for n in names}, m0, pole_pairs=pole_pairs, title=title)
    write_plot(fs, plot, f"ripplelab rig run: {title}")


def _run_document(args, method: str, label: str, out) -> dict:
    """The ``--json`` document: the run's figures (``--torque``) or every run's
    (``--torques``), with the log's path and the units."""
    if args.torques is None:
        doc = {**out[0][0], "log": args.log_out, "label": label}
    else:
        doc = {"method": method, "label": label, "log": args.log_out}
        doc["runs"] = [m for m, _ in out]
    doc["units"] = RUN_UNITS
    return doc


def _print_run(m: dict, label: str) -> None:
    print(
        f"rig run {m['run']}: {label} on motor {m['motor']} at {m['tau_ref']:g} Nm, "
        f"{m['f_hz_set']:g} Hz (brake strength {m['brake_strength']:.3f}), {m['revs']} rev"
    )
    print(f"  encoder                         {m['encoder']}")
    print(f"  pulsating torque, measured      {m['pulsating_pct']:8.3f} % of T_max = 5 Nm")
    print(f"  pulsating torque, true          {m['pulsating_pct_true']:8.3f} % of T_max = 5 Nm")
    print(
        f"  three-phase RMS current         {m['rms_current']:8.3f} A "
        "(√Σ phase RMS², the copper-loss measure)"
    )
    print(
        "  per-phase RMS current           "
        + " ".join(f"{v:8.3f}" for v in m["rms_current_phase"])
        + " A (phases a, b, c)"
    )
    print(f"  peak phase current              {m['peak_current']:8.3f} A")
    print(f"  mean speed                      {m['f_hz_mean']:8.4f} Hz")
    print(f"  current tracking error          {m['tracking_error_pct']:8.3f} % of peak")
    print(f"  duty, largest state average     {m['duty_max_state']:8.3f} of the bus voltage")
    print(f"  duty, largest PWM period        {m['duty_max']:8.3f} of the bus voltage")


RUN_UNITS = {
    "pulsating_pct": "% of T_max = 5 Nm, measured torque (RMS about the mean, eq. 2.45)",
    "pulsating_pct_true": "% of T_max = 5 Nm, true motor torque",
    "rms_current": "A, three-phase RMS: sqrt(sum_p RMS(i_p)^2), the copper-loss measure",
    "rms_current_phase": "A, RMS of each phase a, b, c",
    "peak_current": "A, largest |i_p| of any phase",
    "f_hz_mean": "Hz",
    "f_hz_set": "Hz",
    "omega_mean": "rad/s",
    "tau_ref": "Nm",
    "tracking_error_pct": "% of the reference's peak",
    "duty_max": "fraction of the bus voltage",
    "duty_max_state": "fraction of the bus voltage",
    "brake_strength": "fraction of full strength",
}


def _plain(v):
    return float(v) if hasattr(v, "__float__") and not isinstance(v, int | str | bool) else v


def _current_figures(i_true) -> dict:
    """Per-phase RMS and peak of the true phase currents (A)."""
    import numpy as np

    i = np.asarray(i_true).reshape(-1, 3)
    return {
        "rms_current_phase": np.sqrt(np.mean(i**2, axis=0)).tolist(),
        "peak_current": float(np.max(np.abs(i))),
    }


def _write_log(path, runs) -> None:
    """The runs' logs in the import format of ``sim.ptd.logs`` (reference currents in A,
    measured torque in Nm with the sensor's datasheet scaling)."""
    import numpy as np

    from ripplelab.sim.ptd.logs import write_log

    rows = []
    for name, r in runs:
        enc = np.tile(np.arange(r.n_enc), r.revs)
        rows.append((name, enc, r.i_ref.reshape(-1, 3), r.tau_meas.reshape(-1)))
    try:
        write_log(path, rows)
    except OSError as e:
        raise ValueError(f"--log-out: cannot write {path}: {e.strerror or e}") from None


def _experiment(name: str, args) -> int:
    from ripplelab.commands._units import unit
    from ripplelab.sim.rig import EXPERIMENTS

    if args.seed < 0:
        raise ValueError(f"--seed must be a non-negative integer, got {args.seed}")
    res = EXPERIMENTS[name](seed=args.seed)
    s = res.summary()
    if args.json:
        units = {k: unit(name, k) for k in s if k != "thesis" and unit(name, k)}
        units.update({f"thesis.{k}": unit(name, k, thesis=True) for k in s.get("thesis", {})})
        print(json.dumps({"experiment": name, **s, "units": units}))
        return 0
    thesis = s.pop("thesis")
    print(f"rig {name}:")
    for k, v in s.items():
        print(f"  {k:24s} {_fmt(v)} {unit(name, k)}".rstrip())
    if thesis:
        print("  thesis:")
        for k, v in thesis.items():
            print(f"    {k:22s} {_fmt(v)} {unit(name, k, thesis=True)}".rstrip())
    return 0
