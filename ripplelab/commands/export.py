"""``ripplelab export``: calibrated tables and cogging compensation for firmware."""

from __future__ import annotations

from . import LazyChoices
from ._files import os_reason, writing

ORDER = 70
"""Place in the list of ``ripplelab --help`` (``ripplelab.cli``)."""

FORMAT_HELP = (
    "currents-csv (per-phase tables in A and ADC counts), currents-h (the same as a C99/C++ "
    "header), odrive (float[3600] anticogging map, Nm, for ODrive 0.5.x: stock firmware "
    "cannot load it, see docs/exports.md), moteus (moteus_tool --write-config file: "
    "int8[1024] + float scale, A of q current), ax8000 (at most 10 coefficient sets: order, "
    "amplitude Nm, phase), ax8000-startup (the same as CoE startup-list writes), "
    "ax8000-check (startup list of the one-run convention check)"
)


def _formats() -> tuple[str, ...]:
    from ripplelab.sim.ptd.exports import FORMATS

    return tuple(FORMATS)


def _conventions() -> tuple[str, ...]:
    from ripplelab.sim.ptd.firmware import AX8000_CONVENTIONS

    return tuple(AX8000_CONVENTIONS)


def register(sub) -> None:
    p = sub.add_parser(
        "export",
        help="export a calibration for firmware",
        description="Write a PTD calibration (from `ripplelab calibrate --out`) in a "
        "firmware's form: " + FORMAT_HELP + ". docs/exports.md says how each is loaded.",
    )
    p.add_argument("--calibration", required=True, metavar="FILE", help="calibration JSON")
    p.add_argument(
        "--format",
        required=True,
        choices=LazyChoices(_formats),
        metavar="NAME",
        help="%(choices)s",
    )
    p.add_argument("--out", required=True, metavar="PATH", help="output file")
    p.add_argument(
        "--encoder-offset",
        type=float,
        default=0.0,
        metavar="DEG",
        help="the device's position in degrees (mechanical, in the device's own direction) "
        "with the rotor at the calibration's encoder state 0 (default 0; modulo 360, within "
        "±1e6); for currents-* a whole number of encoder states",
    )
    p.add_argument(
        "--reverse",
        action="store_true",
        help="the device's position runs against the calibration's: mirror the table (and "
        "negate torque and q-current tables, since the device's positive torque then acts "
        "the other way; per-phase tables keep their currents and are labelled -tau_ref)",
    )
    p.add_argument(
        "--terms",
        type=int,
        default=None,
        metavar="N",
        help="coefficient sets for ax8000 / ax8000-startup, from 1 to the most the drive "
        "takes (the default)",
    )
    convention = p.add_argument(
        "--convention",
        default="sin",
        help="ax8000: the form r·f(n psi + phi) the drive uses, as the ax8000-check run "
        "decodes it (default sin)",
    )
    convention.choices = LazyChoices(_conventions)  # after add_argument (see LazyChoices)
    p.add_argument(
        "--channel", choices=("A", "B"), default="A", help="ax8000: drive channel (default A)"
    )
    p.set_defaults(handler=run)


def run(args) -> int:
    from ripplelab.sim.ptd.calibration_file import load_calibration
    from ripplelab.sim.ptd.exports import AX8000_MAX_SETS, Alignment, render_export

    alignment = Alignment(offset_deg=args.encoder_offset, reverse=args.reverse)
    try:
        cal = load_calibration(args.calibration)
    except UnicodeDecodeError:
        raise ValueError(f"--calibration {args.calibration}: not UTF-8 text") from None
    except OSError as e:
        raise ValueError(
            f"--calibration {args.calibration}: cannot read it: {os_reason(e)}"
        ) from None
    out = render_export(
        cal,
        args.format,
        alignment=alignment,
        n_terms=AX8000_MAX_SETS if args.terms is None else args.terms,
        convention=args.convention,
        channel=args.channel,
    )
    from pathlib import Path

    path = Path(args.out)
    with writing("--out", path):
        path.write_text(out.text)
    print(f"{args.format}: wrote {path}")
    for note in out.notes:
        print(f"  {note}")
    return 0
