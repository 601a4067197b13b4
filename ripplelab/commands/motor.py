"""``ripplelab motor``: a motor file's tables in the import formats, and its spectrum.

``ripplelab motor table --motor FILE --out EMF.csv [--cogging COG.csv]`` writes the back
EMF (CSV ``encoder,k_a,k_b,k_c``, V·s/rad) and the cogging torque (CSV
``encoder,tau_cog``, Nm), one row per encoder state: the formats ``calibrate --emf``,
``POST /motors/upload`` and a motor file's ``table`` read. ``ripplelab motor show --motor
FILE [--orders electrical|mechanical] [--up-to N] [--json]`` prints the motor's harmonics.
"""

from __future__ import annotations

import argparse
import json

from ripplelab.commands import plain

from ._files import load_motor, writing

ORDER = 20
"""Place in the list of ``ripplelab --help`` (``ripplelab.cli``)."""


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "motor",
        help="a motor file's back-EMF and cogging tables (CSV) and their spectrum",
        description=plain(__doc__),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = p.add_subparsers(dest="motor_command", metavar="ACTION")
    sub.required = True
    t = sub.add_parser(
        "table",
        help="write the back-EMF (and cogging) table in the import formats",
        description="Write the motor's back-EMF table as CSV encoder,k_a,k_b,k_c (V·s/rad) "
        "and, with --cogging, its cogging table as CSV encoder,tau_cog (Nm), one row per "
        "encoder state.",
    )
    t.add_argument("--motor", required=True, metavar="FILE", help="motor JSON file")
    t.add_argument("--out", required=True, metavar="EMF.csv", help="back-EMF CSV to write")
    t.add_argument("--cogging", default=None, metavar="COG.csv", help="cogging CSV to write")
    t.set_defaults(handler=_table)
    s = sub.add_parser(
        "show",
        help="print the motor's back-EMF and cogging spectrum",
        description="Print the peak amplitude of each harmonic of the motor's back EMF "
        "(V·s/rad, per phase) and cogging torque (Nm), in electrical or mechanical orders, "
        "with the tables' peaks and RMS values.",
    )
    s.add_argument("--motor", required=True, metavar="FILE", help="motor JSON file")
    s.add_argument(
        "--orders",
        choices=("electrical", "mechanical"),
        default="electrical",
        help="number the harmonics per electrical (default) or mechanical revolution",
    )
    s.add_argument(
        "--up-to", type=int, default=40, metavar="N", help="highest order listed (default 40)"
    )
    s.add_argument(
        "--floor",
        type=float,
        default=0.1,
        metavar="PCT",
        help="omit harmonics below this %% of the table's largest (default 0.1)",
    )
    s.add_argument("--json", action="store_true", help="print one JSON object")
    s.set_defaults(handler=_show)


def _table(args) -> int:
    from pathlib import Path

    from ripplelab.sim.spec import write_cogging_csv, write_emf_csv

    motor = load_motor(args.motor)
    out = Path(args.out)
    _write(out, write_emf_csv(motor.K), "--out")
    print(f"back EMF (V·s/rad), {motor.n_enc} encoder states: wrote {out}")
    if args.cogging:
        cog = Path(args.cogging)
        _write(cog, write_cogging_csv(motor.tau_cog), "--cogging")
        print(f"cogging torque (Nm), {motor.n_enc} encoder states: wrote {cog}")
    return 0


def _write(path, text: str, option: str) -> None:
    with writing(option, path):
        path.write_text(text, encoding="utf-8")


def spectrum_summary(motor, *, orders: str = "electrical", up_to: int = 40) -> dict:
    """The motor's harmonics as a plain dict (JSON-ready).

    Back EMF: peak amplitude per phase of each order (V·s/rad); cogging: peak amplitude
    of each order (Nm); ``order`` numbered per electrical (multiples of P only) or
    mechanical revolution.
    """
    import numpy as np

    from ripplelab.sim.evaluate import spectrum

    if up_to < 1:
        raise ValueError(f"--up-to must be at least 1, got {up_to}")
    order, amp_k = spectrum(motor.K, motor.P, orders=orders)
    _, amp_c = spectrum(motor.tau_cog, motor.P, orders=orders)
    n = min(up_to + 1, order.shape[0])
    rms_k = np.sqrt(np.mean(motor.K**2, axis=0))
    return {
        "motor": motor.name,
        "pole_pairs": motor.P,
        "encoder_states": motor.n_enc,
        "orders": orders,
        "units": {"back_emf": "V·s/rad", "cogging": "Nm"},
        "back_emf_peak": np.max(np.abs(motor.K), axis=0).tolist(),
        "back_emf_rms": rms_k.tolist(),
        "cogging_peak": float(np.max(np.abs(motor.tau_cog))),
        "cogging_rms": float(np.sqrt(np.mean(motor.tau_cog**2))),
        "order": order[:n].tolist(),
        "back_emf": np.asarray(amp_k[:n]).tolist(),
        "cogging": np.asarray(amp_c[:n]).tolist(),
    }


def _show(args) -> int:
    if not args.floor >= 0:
        raise ValueError(f"--floor must be a non-negative percentage, got {args.floor}")
    motor = load_motor(args.motor)
    s = spectrum_summary(motor, orders=args.orders, up_to=args.up_to)
    if args.json:
        print(json.dumps(s))
        return 0
    print(f"motor {motor.name}: P = {motor.P}, {motor.n_enc} encoder states")
    pk, rms = s["back_emf_peak"], s["back_emf_rms"]
    print(
        "back EMF (V·s/rad)   peak a/b/c "
        + " ".join(f"{v:.5g}" for v in pk)
        + ", RMS a/b/c "
        + " ".join(f"{v:.5g}" for v in rms)
    )
    print(f"cogging torque (Nm)  peak {s['cogging_peak']:.5g}, RMS {s['cogging_rms']:.5g}")
    top_k = max((max(row) for row in s["back_emf"][1:]), default=0.0)
    top_c = max(s["cogging"][1:], default=0.0)
    print(f"{args.orders} order   back EMF a        b          c  (V·s/rad)   cogging (Nm)")
    for n, k, c in zip(s["order"], s["back_emf"], s["cogging"], strict=True):
        if n == 0:
            continue
        show_k = top_k > 0 and max(k) >= args.floor / 100 * top_k
        show_c = top_c > 0 and c >= args.floor / 100 * top_c
        if not (show_k or show_c):
            continue
        ks = " ".join(f"{v:10.4g}" for v in k) if show_k else " " * 32
        cs = f"{c:12.4g}" if show_c else ""
        print(f"  {n:6d}        {ks}    {cs}")
    return 0
