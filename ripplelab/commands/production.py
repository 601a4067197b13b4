"""``ripplelab production``: a production line of motors calibrated from a brief test run.

``ripplelab production --motors N [--revs R] [--setpoints S] [--seed SEED] [--search]
[--workers W] [--json] [--plot FILE.html]`` draws N motors off the line, each the cdu motor with
manufacturing spread (back EMF, cogging, its drive's current chain within the parts'
datasheets, the bench's torque sensor gain), tests each on the rig (open-circuit test,
harmonic injection, the uncalibrated TDM at S set-points over 1-5 Nm for R revolutions),
calibrates it by PTD and measures it before and after (§8.2.2). It prints the pulsating
torque's distribution (p10, p50, p90, worst) and the share of motors under 1 % and 0.5 %
of T_max; ``--search`` also calibrates every motor with the tests of a small (R, S) grid
and names the shortest one that keeps 95 % of the motors under 1 %. A progress bar is
drawn on stderr when it is a terminal.
"""

from __future__ import annotations

import json
import sys

from ripplelab.commands import as_options, plain

from ._plot import add_plot_argument, check_plot_path, write_plot

ORDER = 90
"""Place in the list of ``ripplelab --help`` (``ripplelab.cli``)."""


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "production",
        help="a production line of motors, each PTD-calibrated from a brief test run (§8.2.2)",
        description=plain(__doc__),
    )
    p.add_argument("--motors", type=int, required=True, metavar="N", help="motors off the line")
    p.add_argument(
        "--revs", type=int, default=1, metavar="R", help="revolutions per PTD set-point (1)"
    )
    p.add_argument(
        "--setpoints",
        type=int,
        default=3,
        metavar="S",
        help="PTD torque set-points, evenly over 1-5 Nm (3; at least 2)",
    )
    p.add_argument("--seed", type=int, default=0, help="the line's seed (default 0)")
    p.add_argument(
        "--workers",
        type=int,
        default=1,
        metavar="W",
        help="processes the motors are spread over (1: this one, each batch over the cores)",
    )
    p.add_argument(
        "--search",
        action="store_true",
        help="also search the shortest (R, S) keeping 95 %% of the motors under 1 %% of T_max",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_plot_argument(p)
    p.set_defaults(handler=run)


def run(args) -> int:
    from ripplelab.sim.campaign import DEFAULT_SEARCH, ProductionSettings, production_study

    from .campaign import _Bar, _plain_json

    plot = check_plot_path(args.plot)
    if args.motors < 1:
        raise ValueError(f"--motors needs at least one motor, got {args.motors}")
    if args.workers < 1:
        raise ValueError(f"--workers must be at least 1, got {args.workers}")
    try:
        settings = ProductionSettings(revs=args.revs, setpoints=args.setpoints, seed=args.seed)
    except ValueError as e:
        options = {"revs": "--revs", "setpoints": "--setpoints", "seed": "--seed"}
        raise as_options(e, "ProductionSettings", options) from None
    bar = _Bar(sys.stderr)
    try:
        st = production_study(
            args.motors,
            settings,
            search=DEFAULT_SEARCH if args.search else (),
            workers=args.workers,
            progress=bar,
        )
    finally:
        bar.close()
    if plot is not None:
        from ripplelab.figures.production import production_figures

        fs = production_figures(_plain_json(st.to_dict()), st.arrays())
        write_plot(fs, plot, f"ripplelab production --motors {args.motors}")
    if args.json:
        print(json.dumps(_plain_json(st.to_dict())))
        return 0
    _print(st)
    return 0


def _print(st) -> None:
    s = st.summary()
    cfg = st.settings
    print(
        f"{s['motors']} motors off the line (seed {cfg.seed}); PTD test: {cfg.revs} rev x "
        f"{cfg.setpoints} set-points ({cfg.torque_range[0]:g}-{cfg.torque_range[1]:g} Nm at "
        f"{cfg.f_hz:g} Hz), {st.wall_s:.1f} s"
    )
    print("pulsating torque, % RMS of T_max = 5 Nm   p10     p50     p90   worst   <1 %  <0.5 %")
    for key, label in (
        ("before", "before (true torque)"),
        ("after", "after (true torque)"),
        ("before_measured", "before (as the bench reads it)"),
        ("after_measured", "after (as the bench reads it)"),
    ):
        d = s[key]
        print(
            f"  {label:38s} {d['p10']:6.3f}  {d['p50']:6.3f}  {d['p90']:6.3f}  "
            f"{d['worst']:6.3f}  {100 * d['share_under_1_pct']:4.0f} %  "
            f"{100 * d['share_under_0.5_pct']:4.0f} %"
        )
    print(f"calibration lowered the pulsating torque of {100 * s['improved_share']:.1f} % of them")
    rows = st.search_table()
    if rows:
        print("shortest test: R x S revolutions, share of motors under 1 % after calibration")
        for r in rows:
            print(
                f"  R={r['revs']} S={r['setpoints']}  {r['test_revs']:2d} revs  "
                f"p50 {r['p50']:.3f} %  worst {r['worst']:.3f} %  "
                f"{100 * r['share_under_1_pct']:5.1f} %{'  ok' if r['meets_target'] else ''}"
            )
        best = s["shortest_test"]
        if best is None:
            print(f"  no searched test keeps {100 * s['target_share']:g} % under 1 %")
        else:
            print(
                f"  shortest: R={best['revs']} S={best['setpoints']} "
                f"({best['test_revs']} revolutions)"
            )
