"""``ripplelab online``: PTD on-line with an observer, from the uncalibrated rig (§9.1.3).

``ripplelab online [--motor FILE] [--observer sensor|encoder] [--revs R] [--speed-hz F]
[--profile steps|constant] [--temperature-rise K] [--json] [--plot FILE.html]`` prepares
as the campaign does (the open-circuit test, harmonic injection for the torque sensor's
dynamics), then runs the motor through the profile (steps: 1, 5, 2, 4, 3 Nm, two
revolutions each; constant: 3 Nm), observing its pulsating torque every revolution and
rebuilding the tables every N revolutions from a recursive decoupling of §5.2–5.3. It
prints the ripple and the estimates against revolutions, and at the end the final
tables' ripple at each set-point beside batch PTD (calibrated cold before the run) and
the drive's own on-line learning (ODrive's auto-anticog), in % of T_max = 5 Nm. With
``--temperature-rise K`` the motor warms by K kelvin over the run. docs/online.md says
what each part does. A progress bar is drawn on stderr when it is a terminal.
"""

from __future__ import annotations

import json
import sys

from ripplelab.commands import plain

from ._files import load_motor
from ._plot import add_plot_argument, check_plot_path, write_plot

ORDER = 87
"""Place in the list of ``ripplelab --help`` (``ripplelab.cli``)."""


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "online",
        help="PTD on-line with an observer while the motor runs (§9.1.3, beyond the thesis)",
        description=plain(__doc__),
    )
    p.add_argument(
        "--motor",
        default=None,
        metavar="FILE",
        help="motor JSON file, any pole count and encoder states (default: the cdu preset)",
    )
    p.add_argument(
        "--observer",
        choices=("sensor", "encoder"),
        default="sensor",
        help="the torque sensor through its identified dynamics, or the encoder alone",
    )
    p.add_argument("--revs", type=int, default=40, metavar="R", help="revolutions (40)")
    p.add_argument("--speed-hz", type=float, default=1.0, metavar="F", help="speed (Hz, 1)")
    p.add_argument(
        "--profile", choices=("steps", "constant"), default="steps", help="torque profile (steps)"
    )
    p.add_argument(
        "--torques",
        type=float,
        nargs="+",
        default=None,
        metavar="NM",
        help="set-points (Nm; default 1 5 2 4 3, visited in that order)",
    )
    p.add_argument(
        "--update-every",
        type=int,
        default=4,
        metavar="N",
        help="revolutions between two rebuilds of the tables (4)",
    )
    p.add_argument(
        "--forgetting",
        type=float,
        default=0.95,
        help="the estimator's forgetting factor per revolution (0.95)",
    )
    p.add_argument(
        "--temperature-rise",
        type=float,
        default=0.0,
        metavar="K",
        help="kelvin the motor warms over the run (0)",
    )
    p.add_argument(
        "--speed-study",
        action="store_true",
        help="also run the final and batch tables from 1 to 19 Hz at 3 Nm "
        "(the torque sensor's mode, §9.1.2)",
    )
    p.add_argument(
        "--dynamic-study",
        action="store_true",
        help="also run the final and batch tables through a torque step and a "
        "ramp between the lowest and highest set-point (§9.1.2)",
    )
    p.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_plot_argument(p)
    p.set_defaults(handler=run)


def run(args) -> int:
    from ripplelab.sim.motor import cdu_motor
    from ripplelab.sim.online import OnlineSettings, run_online
    from ripplelab.sim.online.run import STEP_ORDER
    from ripplelab.sim.rig import check_rig_request, rig_for

    from .campaign import _Bar

    plot = check_plot_path(args.plot)
    settings = OnlineSettings(
        observer=args.observer,
        revs=args.revs,
        speed_hz=args.speed_hz,
        profile=args.profile,
        torques=STEP_ORDER if args.torques is None else tuple(args.torques),
        update_every=args.update_every,
        forgetting=args.forgetting,
        temperature_rise=args.temperature_rise,
        speed_study=args.speed_study,
        dynamic_study=args.dynamic_study,
        seed=args.seed,
    )
    motor = cdu_motor() if args.motor is None else load_motor(args.motor)
    rig = rig_for(motor)
    check_rig_request(
        pole_pairs=motor.P,
        n_enc=motor.n_enc,
        speeds_hz=[settings.speed_hz],
        torques=list(settings.torques),
        rig=rig,
        K=motor.K,
        names={"speed": "--speed-hz", "torque": "--torques", "motor": "--motor"},
    )
    bar = _Bar(sys.stderr)
    try:
        res = run_online(motor, rig, settings, progress=bar)
    finally:
        bar.close()
    if plot is not None:
        from ripplelab.figures.online import online_figures

        write_plot(online_figures(res.to_dict(), res.arrays()), plot, "ripplelab online")
    if args.json:
        print(json.dumps(res.to_dict()))
        return 0
    _print(res)
    return 0


def _print(res) -> None:
    s = res.settings
    print(
        f"on-line PTD, {s.observer} observer, {s.revs} revolutions at {s.speed_hz:g} Hz, "
        f"profile {s.profile}, tables rebuilt every {s.update_every}"
        + (f", the motor warming {s.temperature_rise:g} K" if s.temperature_rise else "")
    )
    print("  rev  set-point   true ripple   alpha (a, b, c)            beta (A)")
    for r in res.revolutions:
        a = " ".join(f"{x:.4f}" for x in r["alpha"])
        b = " ".join(f"{x:+.3f}" for x in r["beta"])
        print(
            f"  {r['rev']:3d}  {r['tau_ref']:5.2f} Nm   {r['pulsating_true_pct']:7.3f} %   "
            f"{a}   {b}"
        )
    print(
        "true pulsating torque at the end, % of T_max (on-line / batch PTD / drive's "
        "learning / uncalibrated):"
    )
    for k in sorted(res.final_pct, key=float):
        print(
            f"  {k:>5s} Nm  {res.final_pct[k]:7.3f}  {res.batch_pct[k]:7.3f}  "
            f"{res.peer_pct[k]:7.3f}  {res.uncalibrated_pct[k]:7.3f}"
        )
    reached = "not reached" if res.reached_rev is None else f"from revolution {res.reached_rev}"
    print(f"within 1.25 x batch PTD at every set-point: {reached}")
    c = res.cost
    print(
        f"update cost: {1e3 * c['update_s_per_rev']:.2f} ms a revolution, "
        f"{100 * (c['update_share'] or 0):.1f} % of the rig's own simulation "
        f"({1e3 * c['rig_s_per_rev']:.1f} ms a revolution)"
    )
