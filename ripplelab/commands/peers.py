"""``ripplelab peers``: the drives' own anticogging calibrations beside PTD, on the same rig.

``ripplelab peers [--motor FILE] [--speeds-hz HZ ..] [--torques NM ..] [--tables-out DIR]
[--json] [--plot FILE.html]`` runs ODrive v0.5.6's anticogging calibration, moteus's
cogging compensation and ODrive's on-line auto-anticog learning on the simulated rig in
drive mode (each as its firmware does it: docs/peers.md), the campaign's PTD calibration
beside them, then applies each at every set-point (default 0.5–1.0 Hz × 0.25 and 1–5 Nm):
sin, sin+odrive, sin+moteus, sin+odrive-online, tdm, tdm+odrive, tdm+ptd, their true and
measured pulsating torque (% of T_max = 5 Nm). ``--tables-out DIR`` writes NAME.csv for
each compensation that applies a learnt table: encoder,tau_comp (Nm at the motor shaft,
one row per encoder state, as the rig applies it). A progress bar is drawn on stderr
when it is a terminal.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ripplelab.commands import plain

from ._files import load_motor, writing
from ._plot import add_plot_argument, check_plot_path, write_plot

ORDER = 85
"""Place in the list of ``ripplelab --help`` (``ripplelab.cli``)."""


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "peers",
        help="the drives' own anticogging (ODrive, moteus, auto-anticog) beside PTD on the rig",
        description=plain(__doc__),
    )
    p.add_argument(
        "--motor",
        default=None,
        metavar="FILE",
        help="motor JSON file, any pole count and encoder states (default: the cdu preset)",
    )
    p.add_argument(
        "--speeds-hz", type=float, nargs="+", default=None, metavar="HZ", help="speeds (Hz)"
    )
    p.add_argument(
        "--torques", type=float, nargs="+", default=None, metavar="NM", help="set-points (Nm)"
    )
    p.add_argument("--revs", type=int, default=2, help="logged revolutions per set-point (2)")
    p.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    p.add_argument(
        "--tables-out",
        default=None,
        metavar="DIR",
        help="write NAME.csv (encoder,tau_comp) of each compensation's learnt table",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_plot_argument(p)
    p.set_defaults(handler=run)


def _tables_dir(path: str | None) -> Path | None:
    """The ``--tables-out`` directory, refused before any computation if unusable."""
    if path is None:
        return None
    d = Path(path)
    if d.exists() and not d.is_dir():
        raise ValueError(f"--tables-out {path}: exists and is not a directory")
    if not d.exists() and not d.parent.is_dir():
        raise ValueError(f"--tables-out {path}: directory {d.parent} does not exist")
    return d


def write_tables(res, d: Path) -> list[Path]:
    """``NAME.csv`` per compensation with a learnt table: ``encoder,tau_comp`` (Nm)."""
    from ripplelab.sim.peers import TABLES

    with writing("--tables-out", d):
        d.mkdir(exist_ok=True)
        out = []
        for name, table in TABLES.items():
            v = res.tables[table]
            p = d / f"{name}.csv"
            rows = "".join(f"{s},{x:.9g}\n" for s, x in enumerate(v))
            p.write_text("encoder,tau_comp\n" + rows)
            out.append(p)
    return out


def run(args) -> int:
    from ripplelab.sim.motor import cdu_motor
    from ripplelab.sim.peers import PROCEDURES, run_peers
    from ripplelab.sim.peers.compare import TORQUES
    from ripplelab.sim.rig import check_rig_request, rig_for
    from ripplelab.sim.thesis import SPEEDS_HZ

    from .campaign import _Bar

    plot = check_plot_path(args.plot)
    tables_dir = _tables_dir(args.tables_out)
    if args.revs < 1:
        raise ValueError(f"--revs must be at least 1, got {args.revs}")
    motor = cdu_motor() if args.motor is None else load_motor(args.motor)
    rig = rig_for(motor)
    speeds = SPEEDS_HZ if args.speeds_hz is None else tuple(args.speeds_hz)
    torques = TORQUES if args.torques is None else tuple(args.torques)
    check_rig_request(
        pole_pairs=motor.P,
        n_enc=motor.n_enc,
        speeds_hz=list(speeds),
        torques=list(torques),
        rig=rig,
        K=motor.K,
        names={"speed": "--speeds-hz", "torque": "--torques", "motor": "--motor"},
    )
    bar = _Bar(sys.stderr)
    try:
        res = run_peers(
            motor,
            rig,
            speeds_hz=speeds,
            torques=torques,
            revs=args.revs,
            seed=args.seed,
            progress=bar,
        )
    finally:
        bar.close()
    if tables_dir is not None:
        written = write_tables(res, tables_dir)
        print(f"{len(written)} tables written to {tables_dir}", file=sys.stderr)
    if plot is not None:
        from ripplelab.figures.peers import peers_figures

        write_plot(peers_figures(res.to_dict(), res.arrays()), plot, "ripplelab peers")
    if args.json:
        print(json.dumps(res.to_dict()))
        return 0
    _print(res, PROCEDURES)
    return 0


def _print(res, names) -> None:
    t = res.torques
    print(
        f"pulsating torque, % of T_max = 5 Nm (true / measured), mean over "
        f"{res.speeds_hz.min():g}–{res.speeds_hz.max():g} Hz"
    )
    print(" " * 20 + "".join(f"{f'{x:g} Nm':^16s}" for x in t))
    for k, name in enumerate(names):
        cells = "".join(
            f"{res.true_pct[k, :, j].mean():8.3f}/{res.measured_pct[k, :, j].mean():<7.3f}"
            for j in range(t.size)
        )
        print(f"  {name:18s}{cells}")
    print("calibrations (revolutions, simulated s, wall s; table against the true cogging):")
    for key, c in res.costs.items():
        v = res.versus_cogging[key]
        print(
            f"  {key:14s} {c.revolutions:7.1f} rev {c.sim_s:8.1f} s {c.wall_s:6.2f} s   "
            f"correlation {v['correlation']:.3f}, RMS error {v['rms_error_nm']:.3f} Nm "
            f"({v['rms_error_pct']:.1f} % of the cogging's)"
        )
