"""Draw docs/img/campaign.png (the README's picture) from a campaign's JSON result.

Fig. 7.23 of the thesis redrawn from the simulated rig: each configuration's pulsating
torque over the 30 set-points, uncalibrated and PTD-calibrated, against the bands the
thesis reports (§8.3). matplotlib is needed for this script only; it is not a
dependency of ripplelab::

    ripplelab campaign --json > campaign.json
    python -m pip install matplotlib   # in any environment
    python docs/img/campaign.py campaign.json docs/img/campaign.png
"""

from __future__ import annotations

import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(src: str, out: str) -> None:
    res = json.load(open(src))
    cfgs = res["configurations"]
    bands = res["thesis"]
    fig, ax = plt.subplots(figsize=(8.0, 3.6), dpi=110)
    x = range(len(cfgs))
    for stage, colour, marker, dx in (
        ("uncalibrated", "#c0392b", "o", -0.12),
        ("calibrated", "#1e8449", "x", 0.12),
    ):
        s = res["stats"][stage]
        mean = [s[c]["mean"] for c in cfgs]
        lo = [s[c]["mean"] - s[c]["min"] for c in cfgs]
        hi = [s[c]["max"] - s[c]["mean"] for c in cfgs]
        ax.errorbar(
            [k + dx for k in x],
            mean,
            yerr=[lo, hi],
            fmt=marker,
            color=colour,
            ms=7,
            capsize=3,
            label=f"{stage} (mean, min–max of 30 set-points)",
        )
    lo, hi = bands["sin_pct"]
    ax.fill_between([-0.4, 0.4], lo, hi, color="#c0392b", alpha=0.12, lw=0)
    lo, hi = bands["uncalibrated_prcw_pct"]
    ax.fill_between(
        [0.6, len(cfgs) - 0.6],
        lo,
        hi,
        color="#c0392b",
        alpha=0.12,
        lw=0,
        label="thesis, uncalibrated (§8.3)",
    )
    lo, hi = bands["calibrated_prcw_pct"]
    ax.fill_between(
        [0.6, len(cfgs) - 0.6],
        lo,
        hi,
        color="#1e8449",
        alpha=0.15,
        lw=0,
        label="thesis, calibrated (about 1 %)",
    )
    ax.set_xticks(list(x), cfgs)
    ax.set_xlim(-0.5, len(cfgs) - 0.5)
    ax.set_ylim(0, 10)
    ax.set_xlabel("reference current method (* star constraint)")
    ax.set_ylabel("pulsating torque (% RMS of 5 Nm)")
    ax.set_title("Fig. 7.23 on the simulated rig: PRCW methods, 0.5–1 Hz × 1–5 Nm", fontsize=10)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=7.5, loc="upper right", frameon=False)
    fig.tight_layout()
    fig.savefig(out)


if __name__ == "__main__":
    main(*sys.argv[1:3])
