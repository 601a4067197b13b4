"""``ripplelab sensitivity``: ripple against calibration errors (§5.5, appendix C.1)."""

from __future__ import annotations

import json

from ._files import load_motor

ORDER = 80
"""Place in the list of ``ripplelab --help`` (``ripplelab.cli``)."""


def register(sub) -> None:
    p = sub.add_parser(
        "sensitivity",
        help="theoretical sensitivity of the ripple to alpha, beta, cogging and epsilon",
        description="RMS pulsating torque (% of T_max = 5 Nm, mean over 1–5 Nm) of the "
        "motor (the cdu preset, or --motor FILE) when the table is compensated with "
        "mismatched alpha_a, beta_a, cogging scale or epsilon (eq. 5.5 with eq. 5.15; "
        "figs 5.4, C.1), and the band of "
        "each that keeps the ripple below the threshold.",
    )
    p.add_argument(
        "--method",
        default="tdm",
        metavar="NAME",
        help="PRCW method (tdm, fdm, plm; * for star), default tdm",
    )
    p.add_argument(
        "--threshold",
        type=float,
        default=1.0,
        metavar="PCT",
        help="ripple bound of the bands (%%, default 1)",
    )
    p.add_argument(
        "--motor",
        default=None,
        metavar="FILE",
        help="motor JSON file, any pole count and encoder states (default: the cdu preset)",
    )
    p.add_argument(
        "--json",
        action="store_true",
        help="print one JSON object with bands, curves and the C.1 grids",
    )
    p.set_defaults(handler=run)


def run(args) -> int:
    from ripplelab.sim.ptd.sensitivity import sensitivity

    if not args.threshold > 0:
        raise ValueError(f"--threshold must be positive, got {args.threshold}")
    motor = None
    if args.motor is not None:
        motor = load_motor(args.motor)
    s = sensitivity(
        motor,
        method=args.method.rstrip("*"),
        star=args.method.endswith("*"),
        threshold_pct=args.threshold,
        grids=args.json,
    )
    if args.json:
        print(json.dumps(s.summary()))
        return 0
    if motor is not None:
        print(f"motor {motor.name}: {2 * motor.P} poles, {motor.n_enc} encoder states")
    print(
        f"{s.method.upper()}{'*' if s.star else ''}: ripple in % of {s.full_scale:g} Nm, "
        f"mean over {', '.join(f'{t:g}' for t in s.tau_ref)} Nm; "
        f"{s.nominal_pct:.3f} % with exact estimates"
    )
    units = {"alpha_a": "", "beta_a": " A", "cog_scale": "", "epsilon": ""}
    for name, b in s.bands().items():
        if b["band"] is None:
            band = f"none (nominal already >= {s.threshold_pct:g} %)"
        else:
            lo, hi = b["band"]
            band = (
                f"{'<=' if b['open_low'] else ''}{lo:.3f} .. "
                f"{'>=' if b['open_high'] else ''}{hi:.3f}{units[name]}"
            )
        print(f"  {name:10s} ripple < {s.threshold_pct:g} % for {band:30s} thesis: {b['thesis']}")
    return 0
