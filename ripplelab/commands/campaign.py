"""``ripplelab campaign``: the comparison of PRCW methods of chapter 7 on the simulated rig.

``ripplelab campaign [--motor FILE] [--json] [--revs N] [--seed S] [--speeds HZ ..]
[--torques NM ..] [--sensitivity] [--floor]`` runs the
uncalibrated and PTD-calibrated series of SIN, FDM, TDM, PLM, FDM*, TDM* over 0.5–1.0 Hz
× 1–5 Nm (fig. 7.23), with Table 7.1's induced-error check, on the cdu motor or a motor
file of any pole count and encoder states (the rig's encoder follows its tables);
``--sensitivity`` adds the rig sensitivity of figs 7.28–7.31 and ``--floor`` the ripple
floor of §9.1.1. What the rig cannot measure (a speed at the torque sensor's resonance,
§6.3.2; a torque beyond the brake, §7.3; a back EMF whose phases sum to nothing, which
hides a common current offset from the PTD) is refused before anything runs.
``--tolerance N`` instead runs a reduced campaign on N rigs whose current chains are drawn
within their parts' datasheet limits and prints the distribution (where the thesis's
bands sit in it). A progress bar is drawn on stderr when it is a terminal.
"""

from __future__ import annotations

import json
import sys

from ripplelab.commands import as_options, plain

from ._files import load_motor
from ._plot import add_plot_argument, check_plot_path, write_plot

ORDER = 50
"""Place in the list of ``ripplelab --help`` (``ripplelab.cli``)."""


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "campaign",
        help="the chapter 7 campaign: PRCW methods uncalibrated and PTD-calibrated on the rig",
        description=plain(__doc__),
    )
    p.add_argument(
        "--motor",
        default=None,
        metavar="FILE",
        help="motor JSON file, any pole count and encoder states (default: the cdu preset)",
    )
    p.add_argument("--revs", type=int, default=2, help="logged revolutions per set-point (2)")
    p.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    p.add_argument(
        "--speeds", type=float, nargs="+", default=None, metavar="HZ", help="set speeds (Hz)"
    )
    p.add_argument(
        "--torques", type=float, nargs="+", default=None, metavar="NM", help="set-points (Nm)"
    )
    p.add_argument(
        "--sensitivity", action="store_true", help="also the rig sensitivity (figs 7.28-7.31)"
    )
    p.add_argument("--floor", action="store_true", help="also the ripple floor (§9.1.1)")
    p.add_argument(
        "--tolerance",
        type=int,
        default=None,
        metavar="N",
        help="instead: N rigs with current chains drawn within the datasheet limits "
        "(reduced grid, about 0.8 s each; 200 chose the default rig)",
    )
    p.add_argument(
        "--out",
        default=None,
        metavar="CAL.json",
        help="write the campaign's PTD calibration file (TDM tables at the set-points, "
        "true units) for 'ripplelab export'",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_plot_argument(p)
    p.set_defaults(handler=run)


class _Bar:
    def __init__(self, stream, width: int = 30):
        self.stream, self.width, self.on = stream, width, stream.isatty()

    def __call__(self, fraction: float, message: str) -> None:
        if not self.on:
            return
        n = int(round(self.width * fraction))
        line = f"\r[{'#' * n}{'.' * (self.width - n)}] {100 * fraction:5.1f} % {message[:60]}"
        self.stream.write(line.ljust(self.width + 72))
        self.stream.flush()

    def close(self) -> None:
        if self.on:
            self.stream.write("\n")
            self.stream.flush()


def run(args) -> int:
    from ripplelab.sim.campaign import CampaignSettings, rig_sensitivity, ripple_floor, run_campaign

    plot = check_plot_path(args.plot)
    motor, rig = _motor_rig(args)
    if args.tolerance is not None:
        return _tolerance(args, plot, motor, rig)

    try:
        settings = CampaignSettings(revs=args.revs, seed=args.seed, **_grid(args))
    except ValueError as e:
        raise as_options(e, "CampaignSettings", SETTINGS_OPTIONS) from None
    _check(motor, rig, settings)
    bar = _Bar(sys.stderr)
    parts = 1 + int(args.sensitivity) + int(args.floor)

    def stage(k: int, label: str):
        return lambda f, m: bar((k + f) / parts, f"{label}: {m}")

    try:
        res = run_campaign(motor, rig, settings=settings, progress=stage(0, "campaign"))
        k = 1
        sens = floor = None
        if args.sensitivity:
            sens = rig_sensitivity(
                res,
                motor,
                rig,
                speeds_hz=settings.speeds_hz[:: max(1, len(settings.speeds_hz) - 1)],
                torques=settings.torques,
                progress=stage(k, "sensitivity"),
            )
            k += 1
        if args.floor:
            floor = ripple_floor(motor, rig, settings=settings, progress=stage(k, "floor"))
    except RuntimeError as e:  # a run the rotor could not complete (sim.rig.results)
        raise _stalled(e, settings) from e
    finally:
        bar.close()
    cal = res.calibration() if args.out else None
    if cal is not None:
        from ripplelab.sim.ptd.calibration_file import save_calibration

        try:
            save_calibration(cal, args.out)
        except OSError as e:
            raise ValueError(f"--out: cannot write {args.out}: {e.strerror or e}") from None
    if plot is not None:
        from ripplelab.figures.campaign import campaign_figures

        arrays = {**res.arrays(), "tau_cog": res.calibrated.tau_cog}
        fs = campaign_figures(_plain_json(res.to_dict()), arrays)
        write_plot(fs, plot, "ripplelab campaign (chapter 7)")
    if args.json:
        out = res.to_dict()
        out["sensitivity"] = None if sens is None else sens.to_dict()
        out["floor"] = None if floor is None else floor.to_dict()
        out["reference"] = {
            "alpha, beta": "referred to the torque sensor's datasheet scaling (eqs 5.1-5.2)",
            "calibration_file": "true units: divided by the system gain epsilon (eq. 5.24)",
        }
        out["calibration_file"] = args.out
        print(json.dumps(out))
        return 0
    _print(res, sens, floor)
    if cal is not None:
        print(f"calibration (TDM at {', '.join(f'{t:g}' for t in cal.tau_ref)} Nm, true units):")
        print("  alpha      " + " ".join(f"{a:.4f}" for a in cal.alpha))
        print("  beta (A)   " + " ".join(f"{b:+.3f}" for b in cal.beta))
        print(f"written to {args.out}")
    return 0


def _motor_rig(args):
    """The motor (``--motor`` or the cdu preset) and the rig with an encoder of its
    states."""
    from ripplelab.sim.motor import cdu_motor
    from ripplelab.sim.rig import rig_for

    motor = cdu_motor() if args.motor is None else load_motor(args.motor)
    return motor, rig_for(motor)


SETTINGS_OPTIONS = {
    "speeds_hz": "--speeds",
    "torques": "--torques",
    "revs": "--revs",
    "seed": "--seed",
}
"""The options of the fields of ``CampaignSettings`` (named so in its refusals)."""


def _stalled(e: RuntimeError, settings) -> ValueError:
    """The refusal of a grid on which a rig run stalled: what to raise."""
    return ValueError(
        f"{e}; give higher --speeds or --torques (the lowest are "
        f"{min(settings.speeds_hz):g} Hz and {min(settings.torques):g} Nm)"
    )


def _check(motor, rig, settings) -> None:
    """Refuse what the rig cannot measure before anything runs (``sim.rig.limits``)."""
    from ripplelab.sim.rig import check_rig_request

    check_rig_request(
        pole_pairs=motor.P,
        n_enc=motor.n_enc,
        speeds_hz=settings.speeds_hz,
        torques=settings.torques,
        rig=rig,
        K=motor.K,
        names={"speed": "--speeds", "torque": "--torques", "motor": "--motor"},
    )


def _grid(args) -> dict:
    """The speeds and torques given on the command line (the settings' defaults else)."""
    grid = {}
    if args.speeds:
        grid["speeds_hz"] = tuple(args.speeds)
    if args.torques:
        grid["torques"] = tuple(args.torques)
    return grid


def _plain_json(d: dict) -> dict:
    """The document as the server stores it (numpy to Python, NaN to null)."""
    from ripplelab.jsonable import jsonable

    return json.loads(json.dumps(jsonable(d)))


POOL_MIN_DRAWS_PER_CORE = 4
"""Draws per core from which ``--tolerance`` runs them on a pool of processes."""


def _tolerance(args, plot=None, motor=None, rig=None) -> int:
    import os

    from ripplelab.sim.campaign.tolerance import STUDY_SEED, study_settings, tolerance_study
    from ripplelab.sim.dispatch import LOCAL, ProcessMapper, use_mapper

    if args.tolerance < 1:
        raise ValueError(f"--tolerance needs at least one rig, got {args.tolerance}")
    try:
        settings = study_settings(revs=args.revs, seed=args.seed, **_grid(args))
    except ValueError as e:
        raise as_options(e, "CampaignSettings", SETTINGS_OPTIONS) from None
    if motor is not None:
        _check(motor, rig, settings)
    seed = STUDY_SEED if args.seed == 0 else args.seed
    bar = _Bar(sys.stderr)
    try:
        # the draws spread over the cores, one process each (same result as in one), when
        # each process gets enough draws to pay for its start (imports, kernel cache load)
        cores = os.cpu_count() or 1
        many = cores > 1 and args.tolerance >= POOL_MIN_DRAWS_PER_CORE * cores
        with use_mapper(ProcessMapper(cores) if many else LOCAL):
            st = tolerance_study(
                args.tolerance, seed=seed, settings=settings, motor=motor, rig=rig, progress=bar
            )
    except RuntimeError as e:  # a run the rotor could not complete (sim.rig.results)
        raise _stalled(e, settings) from e
    finally:
        bar.close()
    if plot is not None:
        from ripplelab.figures.tolerance import tolerance_figures

        arrays = {
            k: getattr(st, k)
            for k in (
                "uncalibrated_pct",
                "calibrated_pct",
                "epsilon",
                "beta_common_A",
                "beta_differential_A",
            )
        }
        fs = tolerance_figures(_plain_json(st.to_dict()), arrays)
        write_plot(fs, plot, f"ripplelab campaign --tolerance {args.tolerance}")
    if args.json:
        print(json.dumps(st.to_dict()))
        return 0
    s = st.summary()
    print(
        f"{s['draws']} rigs, current chains drawn within the datasheet limits (seed {s['seed']});"
        f" {len(settings.speeds_hz)} speeds x {len(settings.torques)} torques"
    )
    print("  % RMS of T_max (measured)      p10     p50     p90")
    for stage in ("uncalibrated_pct", "calibrated_pct"):
        for c, p in s[stage].items():
            print(
                f"  {stage[:-4]:13s} {c:6s}      {p['p10']:6.2f}  {p['p50']:6.2f}  {p['p90']:6.2f}"
            )
    for k in ("epsilon", "beta_common_A", "beta_differential_A"):
        p = s[k]
        print(f"  {k:28s} {p['p10']:6.3f}  {p['p50']:6.3f}  {p['p90']:6.3f}")
    print(
        "share of rigs in the thesis's bands: "
        + ", ".join(f"{k} {100 * v:.0f} %" for k, v in s["share_in_thesis_band"].items())
    )
    print(f"median rig (uncalibrated TDM): draw {s['median_draw']}")
    return 0


def _print(res, sens, floor) -> None:
    print(
        f"campaign: {len(res.configurations)} configurations x {res.ripple_pct[0, 0].size} "
        f"set-points ({res.speeds_hz[0]:g}-{res.speeds_hz[-1]:g} Hz x "
        f"{res.torques[0]:g}-{res.torques[-1]:g} Nm), {res.settings.revs} rev each, "
        f"{res.wall_s:.1f} s"
    )
    print("pulsating torque, % RMS of T_max = 5 Nm (measured, datasheet units; true in brackets)")
    head = f"  {'':6s} {'uncalibrated':>26s} {'calibrated':>26s}"
    print(head + "  three-phase RMS current +% vs SIN (cal)")
    for row in res.table():
        print(
            f"  {row['configuration']:6s} "
            f"{row['uncalibrated_mean_pct']:6.2f} ± {row['uncalibrated_std_pct']:4.2f} "
            f"[{row['uncalibrated_true_mean_pct']:5.2f}]      "
            f"{row['calibrated_mean_pct']:6.2f} ± {row['calibrated_std_pct']:4.2f} "
            f"[{row['calibrated_true_mean_pct']:5.2f}]      "
            f"{row.get('calibrated_current_increase_pct', float('nan')):6.2f}"
        )
    print("against the thesis (fig. 7.23, §7.6.1, fig. 8.1):")
    for k, b in res.bands().items():
        if "thesis" in b and isinstance(b["thesis"], list):
            print(f"  {k:24s} {b['value']:7.3f}  thesis {b['thesis']}  {b['side']}")
        elif k == "tdm_lowest_or_tied":
            print(f"  {k:24s} {b['value']!s:>7s}  (lowest: {b['lowest']})")
        else:
            print(f"  {k:24s} {b['value']:7.3f}  thesis {b['thesis']}")
    c = res.calibrated
    print(
        f"PTD: epsilon {res.epsilon:.4f} (sensor gain x common current gain); in true units "
        "(divided by epsilon): alpha/eps "
        + " ".join(f"{a / res.epsilon:.4f}" for a in c.alpha)
        + "; beta/eps "
        + " ".join(f"{b / res.epsilon:+.3f}" for b in c.beta)
        + " A; rig truth alpha "
        + " ".join(f"{a:.4f}" for a in res.rig_alpha)
        + ", beta "
        + " ".join(f"{b:+.3f}" for b in res.rig_beta)
        + f" A; FDM N = {res.uncalibrated.fdm_N}/{c.fdm_N}"
    )
    if res.induced is not None:
        d = res.induced
        print("Table 7.1 (induced -> calculated, error %, ripple % if used):")
        for name, ind, calc, err, rip in (
            ("alpha", d.induced_alpha, d.calculated_alpha, d.alpha_error_pct, d.alpha_ripple_pct),
            ("beta", d.induced_beta, d.calculated_beta, d.beta_error_pct, d.beta_ripple_pct),
        ):
            for p, ph in enumerate("abc"):
                print(
                    f"  {name}_{ph} {ind[p]:7.4f} -> {calc[p]:7.4f}  {err[p]:+6.1f} %  "
                    f"{rip[p]:6.3f} %"
                )
    if sens is not None:
        print(f"rig sensitivity ({sens.method}, ripple < {sens.threshold_pct:g} %):")
        for k, b in sens.bands().items():
            band = "none" if b["band"] is None else f"{b['band'][0]:.3f} .. {b['band'][1]:.3f}"
            print(f"  {k:10s} {band:22s} thesis: {b['thesis']}")
    if floor is not None:
        print(f"ripple floor ({floor.method} calibrated, target {floor.target_pct:g} %):")
        for r in floor.to_dict()["rows"]:
            print(
                f"  {r['step']:26s} {r['calibrated_pct']:6.3f} % "
                f"(true {r['calibrated_true_pct']:.3f} %)"
            )
