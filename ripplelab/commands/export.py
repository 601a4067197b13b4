"""``ripplelab export``: calibrated tables and cogging compensation for firmware."""

from __future__ import annotations

FORMAT_HELP = (
    "currents-csv (per-phase tables in A and ADC counts), currents-h (the same as a C "
    "header), odrive (float[3600] anticogging map, Nm), moteus (int8[1024] + float scale, "
    "A of q current, as conf set lines), ax8000 (Fourier terms: order, amplitude Nm, phase)"
)


def register(sub) -> None:
    from sim.ptd.export import FORMATS

    p = sub.add_parser(
        "export",
        help="export a calibration for firmware",
        description="Write a PTD calibration (from `ripplelab calibrate --out`) in a "
        "firmware's form: " + FORMAT_HELP + ". See the README for each format.",
    )
    p.add_argument("--calibration", required=True, metavar="FILE", help="calibration JSON")
    p.add_argument(
        "--format", required=True, choices=FORMATS, metavar="NAME", help=", ".join(FORMATS)
    )
    p.add_argument("--out", required=True, metavar="PATH", help="output file")
    p.add_argument(
        "--terms",
        type=int,
        default=32,
        metavar="N",
        help="Fourier terms kept for ax8000 (default 32)",
    )
    p.set_defaults(handler=run)


def run(args) -> int:
    from sim.ptd.export import export_calibration, load_calibration

    cal = load_calibration(args.calibration)
    path = export_calibration(cal, args.format, args.out, n_terms=args.terms)
    print(f"{args.format}: wrote {path}")
    return 0
