"""The on-line PTD update's cost per revolution against the rig's own simulation of that
revolution (issue 25: ≤ 10 %).

One process, the default rig and cdu motor, 1 Hz, the torque sensor's and the encoder's
observers. The update is what the drive would do each revolution: the observer, the
recursive estimator's update, its solve every N = 4 revolutions and the table of the next
set-point (eq. 5.15) every two, each timed on its own over many repetitions (median).
The rig's simulation of a revolution is the wall time of one 10-revolution run at 3 Nm
divided by 10 (one core). Prints each part and, last, ``update_share_pct: X`` (the
larger of the two observers).

    .venv/bin/python benchmarks/online.py [--repeat R]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np


def _median_ms(f, k: int) -> float:
    ts = []
    for _ in range(k):
        t0 = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(ts))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=200, help="repetitions of each part")
    args = ap.parse_args()

    from ripplelab.sim.campaign.campaign import injection, open_circuit, plan
    from ripplelab.sim.campaign.settings import CampaignSettings
    from ripplelab.sim.campaign.setup import Configuration
    from ripplelab.sim.campaign.stages import stage_tables
    from ripplelab.sim.motor import cdu_motor
    from ripplelab.sim.online import EncoderObserver, OnlinePTD, SensorObserver
    from ripplelab.sim.online.run import _stage
    from ripplelab.sim.rig import OperatingPoint, rig_for, run_many

    motor = cdu_motor()
    rig = rig_for(motor)
    cs = CampaignSettings(configurations=("TDM",), induced=False, parallel=False)
    p = plan(motor, rig, cs, None)
    oc = open_circuit(p)
    gain = injection(p, oc.estimate)
    tdm = Configuration(method="tdm")
    table = stage_tables(oc.estimates, tdm, [3.0], P=motor.P, L=cs.L)[0]
    op = OperatingPoint(tau_ref=3.0, f_hz=1.0)
    run_many(motor, [table], [op], rig, revs=1)  # compile or load the kernel
    rig_ms = min(
        _median_ms(lambda: run_many(motor, [table], [op], rig, revs=10), 1) / 10 for _ in range(3)
    )
    low, high = run_many(
        motor,
        stage_tables(oc.estimates, tdm, [1.0, 5.0], P=motor.P, L=cs.L),
        [OperatingPoint(tau_ref=t, f_hz=1.0) for t in (1.0, 5.0)],
        rig,
        revs=2,
    )
    run = low
    print(f"on-line PTD update cost, cdu motor, 1 Hz, load average {os.getloadavg()[0]:.1f}")
    print(f"  the rig's simulation of one revolution (10-revolution run / 10): {rig_ms:.2f} ms")
    worst = 0.0
    for obs in (SensorObserver(gain, cs.injection_f_hz), EncoderObserver(rig, motor.P)):
        band = obs.max_order(1.0, motor.n_enc)
        est = OnlinePTD(
            oc.estimates.K, P=motor.P, epsilon=obs.epsilon, forgetting=1.0, max_order=band
        )
        for r in (low, high):  # two torques: alpha apart from the cogging
            for k in range(2):
                est.update(r.i_ref[k], obs.observe(r, k))
        t_obs = _median_ms(lambda o=obs: o.observe(run, 0, cut=False), args.repeat)
        t_upd = (
            _median_ms(
                lambda e=est, o=obs: e.update(run.i_ref[0], o.observe(run, 0, cut=False)),
                args.repeat,
            )
            - t_obs
        )
        t_solve = _median_ms(est.solve, args.repeat)
        cal = _stage(est.solve(), oc.estimates.K, oc.estimates.fdm_N)  # eq. 5.15's tables
        t_tab = _median_ms(
            lambda c=cal: stage_tables(c, tdm, [3.0], P=motor.P, L=cs.L),
            max(20, args.repeat // 4),
        )
        per_rev = t_obs + t_upd + t_solve / 4 + t_tab / 2
        share = 100.0 * per_rev / rig_ms
        worst = max(worst, share)
        print(
            f"  {obs.name:7s} observer {t_obs:.3f} ms, update {t_upd:.3f} ms, solve "
            f"{t_solve:.3f} ms (every 4), table {t_tab:.3f} ms (every 2): {per_rev:.3f} ms "
            f"a revolution, {share:.1f} % of the rig's"
        )
    print(f"update_share_pct: {worst:.1f}")


if __name__ == "__main__":
    main()
