"""``ripplelab waveform``: one method's reference current table and its metrics."""

from __future__ import annotations

import json

from ._files import load_motor
from ._plot import add_plot_argument, check_plot_path, write_plot

ORDER = 10
"""Place in the list of ``ripplelab --help`` (``ripplelab.cli``)."""


def register(sub) -> None:
    p = sub.add_parser(
        "waveform",
        help="reference current table and metrics for a motor file",
        description="Compute a PRCW method's reference current for a motor described in a "
        "JSON file (see the README for the format) and print its metrics. The torque is "
        "evaluated with eq. 2.3 on the same motor, the current controller assumed exact "
        "(§4.1); pulsating torque is in % of the reference torque or of T_max.",
    )
    p.add_argument("--motor", required=True, metavar="FILE", help="motor JSON file")
    p.add_argument("--method", required=True, metavar="NAME", help="sin, mcm, fdm, tdm or plm")
    p.add_argument("--star", action="store_true", help="impose the star constraint")
    p.add_argument(
        "--torque", required=True, type=float, metavar="NM", help="reference torque (Nm)"
    )
    p.add_argument(
        "--no-cogging", action="store_true", help="do not compensate the motor's cogging"
    )
    p.add_argument("--L", type=int, default=None, help="FDM back-EMF harmonic limit")
    p.add_argument("--N", type=int, default=None, help="FDM current harmonic limit")
    p.add_argument(
        "--full-scale",
        choices=("reference", "t_max"),
        default="reference",
        help="full scale of the pulsating torque: the reference torque or T_max = 5 Nm",
    )
    p.add_argument(
        "--json", action="store_true", help="print one JSON object with metrics and the table"
    )
    add_plot_argument(p)
    p.set_defaults(handler=run)


def run(args) -> int:
    from ripplelab.sim.evaluate import waveform

    plot = check_plot_path(args.plot)
    motor = load_motor(args.motor)
    opts = {k: v for k, v in (("L", args.L), ("N", args.N)) if v is not None}
    w = waveform(
        motor,
        args.method,
        args.torque,
        star=args.star,
        cogging=not args.no_cogging,
        full_scale=args.full_scale,
        **opts,
    )
    m = w.metrics()
    if plot is not None:
        from ripplelab.figures.explorer import label, waveform_figures
        from ripplelab.figures.motor import motor_figures

        wd = {"method": w.method, "star": w.star, "I_ref": w.I_ref, "tau": w.tau, "metrics": m}
        fs = waveform_figures([wd], pole_pairs=motor.P, motor_name=motor.name)
        fs.extend(motor_figures(motor.P, motor.K, motor.tau_cog, name=motor.name), "motor_")
        write_plot(
            fs,
            plot,
            f"ripplelab waveform: {label(w.method, w.star)} at {w.tau_ref:g} Nm on {motor.name}",
        )
    if args.json:
        from ripplelab.sim.evaluate import CURRENT_UNITS

        m["motor"] = motor.name
        m["pole_pairs"] = motor.P
        m["encoder_states"] = motor.n_enc
        m["columns"] = ["i_a", "i_b", "i_c"]  # one row per encoder state 0 .. n-1
        m["index"] = "encoder state"
        m["units"] = {
            "I_ref": "A",
            "tau_ref": "Nm",
            "tau_mean": "Nm",
            "pulsating_pct": "% of full_scale",
            "pulsating_rms": "Nm",
            "full_scale": "Nm",
            **CURRENT_UNITS,
        }
        m["I_ref"] = w.I_ref.tolist()
        print(json.dumps(m))
        return 0
    opts = ", ".join(f"{k} = {v}" for k, v in w.options.items())
    print(f"motor {motor.name}: P = {motor.P}, {motor.n_enc} encoder states")
    print(f"method {m['description']} at {w.tau_ref:g} Nm" + (f" ({opts})" if opts else ""))
    print(f"  average torque              {w.tau_mean:10.4f} Nm")
    print(
        f"  pulsating torque            {w.pulsating_pct:10.4f} % of {w.full_scale:g} Nm "
        f"({w.full_scale_kind}), {w.pulsating_rms:.4g} Nm RMS"
    )
    print(
        f"  three-phase RMS current     {w.rms_current:10.4f} A "
        "(√Σ phase RMS², the copper-loss measure)"
    )
    print(
        "  per-phase RMS current       "
        + " ".join(f"{v:10.4f}" for v in w.rms_current_phase)
        + " A (phases a, b, c)"
    )
    print(f"  peak phase current          {w.peak_current:10.4f} A")
    print(f"  increase over MCM           {w.increase_over_mcm_pct:10.4f} % (three-phase RMS)")
    print(f"  increase over SIN           {w.increase_over_sin_pct:10.4f} % (three-phase RMS)")
    if w.note:
        print(f"note: {w.note}")
    return 0
