"""``ripplelab rig``: the simulated test rig (chapter 6) and the experiments of §7.1–7.3.

``ripplelab rig run --method NAME [--star] --speed-hz F --torque NM [--revs N] [--seed S]
[--json]`` runs one operating point on the default rig; ``ripplelab rig EXPERIMENT
[--json]`` runs an experiment (back-emf, cogging, plant, tracking, proportionality,
brake) and compares it with the thesis.
"""

from __future__ import annotations

import argparse
import json
from functools import partial

from ._plot import add_plot_argument, check_plot_path, write_plot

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
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = p.add_subparsers(dest="rig_command", metavar="EXPERIMENT")
    sub.required = True
    r = sub.add_parser("run", help="run one operating point on the default (cdu) rig")
    r.add_argument("--method", required=True, help="sin, mcm, fdm, tdm or plm ('*': star)")
    r.add_argument("--star", action="store_true", help="impose the star constraint")
    r.add_argument("--speed-hz", type=float, required=True, help="set speed (Hz)")
    r.add_argument("--torque", type=float, required=True, help="torque set-point (Nm)")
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
    from sim.methods import get_method
    from sim.motor import cdu_motor
    from sim.rig import OperatingPoint, cdu_rig, run_method

    plot = check_plot_path(args.plot)
    info = get_method(args.method)
    options = {}
    if info.name == "fdm":
        options = {"L": 9 if args.L is None else args.L}
        if args.N is not None:
            options["N"] = args.N
    elif args.L is not None or args.N is not None:
        raise ValueError("--L and --N are options of the FDM only")
    op = OperatingPoint(tau_ref=args.torque, f_hz=args.speed_hz)
    motor = cdu_motor()
    res = run_method(
        motor,
        args.method,
        op,
        cdu_rig(),
        star=args.star,
        revs=args.revs,
        seed=args.seed,
        **options,
    )
    m = {
        "method": info.name,
        "star": bool(args.star or str(args.method).endswith("*") or info.always_star),
    }
    m.update(
        {
            k: (float(v) if hasattr(v, "__float__") and not isinstance(v, int | str | bool) else v)
            for k, v in res.metrics().items()
        }
    )
    if plot is not None:
        from server.figures.run import run_figures, run_label

        names = ("tau_meas", "tau_true", "i_ref", "i_fb", "i_true", "omega")
        label = run_label(
            {"method": info.name, "star": m["star"], "tau_ref": args.torque, "f_hz": args.speed_hz}
        )
        fs = run_figures({n: getattr(res, n) for n in names}, m, pole_pairs=motor.P, title=label)
        write_plot(fs, plot, f"ripplelab rig run: {label}")
    if args.json:
        print(json.dumps(m))
        return 0
    print(
        f"rig run: {m['method']}{'*' if m['star'] else ''} at {args.torque:g} Nm, "
        f"{args.speed_hz:g} Hz (brake strength {m['brake_strength']:.3f}), {m['revs']} rev"
    )
    print(f"  pulsating torque, measured   {m['pulsating_pct']:8.3f} % of T_max")
    print(f"  pulsating torque, true       {m['pulsating_pct_true']:8.3f} % of T_max")
    print(f"  RMS current                  {m['rms_current']:8.3f} A")
    print(f"  mean speed                   {m['f_hz_mean']:8.4f} Hz")
    print(f"  current tracking error       {m['tracking_error_pct']:8.3f} % of peak")
    print(f"  duty, largest state average  {m['duty_max_state']:8.3f}")
    print(f"  duty, largest PWM period     {m['duty_max']:8.3f}")
    return 0


def _experiment(name: str, args) -> int:
    from sim.rig import EXPERIMENTS

    res = EXPERIMENTS[name](seed=args.seed)
    s = res.summary()
    if args.json:
        print(json.dumps({"experiment": name, **s}))
        return 0
    thesis = s.pop("thesis")
    print(f"rig {name}:")
    for k, v in s.items():
        print(f"  {k:24s} {_fmt(v)}")
    if thesis:
        print("  thesis:")
        for k, v in thesis.items():
            print(f"    {k:22s} {_fmt(v)}")
    return 0
