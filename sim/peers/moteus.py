"""moteus's cogging compensation, as ``utils/compensate_cogging.py`` and the firmware's
histogram do it (mjbots/moteus @ db1a7623).

The procedure (``compensate_cogging.py`` l.55–100, l.150–185; ``fw/board_debug.cc``
l.877–944, l.1019–1090; ``utils/histogram.py`` l.22–51):

- constant velocity of ``2 / poles`` rotor revolutions a second (``--speed 2``; moteus
  counts poles, so one electrical revolution a second), first backwards then forwards,
  in position mode with no position (``d pos nan v nan a4``), after 2 s to settle;
- the firmware's histogram samples the measured q current (``yq``) at 1 kHz against the
  encoder's position in a turn, in ``split_count = 8`` windows of an eighth of a turn,
  one after the other, each for ``int(average_count / speed)`` s (one turn with
  ``--average-count 1``) and 128 bins: 1024 bins a turn; samples outside the window are
  left out, the first of each window is not counted; each bin's mean;
- the table: each of the 1024 bins' mean over the two directions (so that friction,
  opposite in the two, cancels), quantised to int8 with ``scale = max|x| / 127`` and
  ``int(x / scale)`` (which truncates towards zero): ``cogging_dq_scale`` and
  ``cogging_dq_comp``;
- applied by the firmware in its position modes (``ISR_DoPositionCommon``,
  ``bldc_servo_control.h`` l.1270–1298): the table interpolated linearly on the position
  (entry ``i`` at ``i / 1024`` turn) times the scale, added to the q current (A) after
  the torque limit. In its current mode it is not applied: a torque command with the
  table applied is position mode with ``kp = kd = 0`` and the torque as feed-forward,
  which is how the comparison runs it.

The 2 s after ``d stop`` in each direction are counted in the procedure's time but not
simulated (the motor coasting to rest learns nothing). A histogram bin averages the
positions of an interval, which the firmware then treats as the interval's start: the
table is applied half a bin (two of the rig's encoder states) early.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..methods import torque_constant
from ..motor import Motor
from ..rig import Rig
from ..rig.servo import Servo, run_servo
from .maps import Cost, LearntMap

TABLE_SIZE = 1024
"""``COGGING_TABLE_SIZE`` (``compensate_cogging.py`` l.29)."""
HISTOGRAM_BINS = 128
"""``HISTOGRAM_BIN_COUNT`` (l.36; ``kHistogramBinCount``, ``board_debug.cc`` l.1232)."""
SPLIT_COUNT = 8
"""``--split-count`` default (l.103–107)."""
SETTLE_S = 2.0
"""The script's sleep after each velocity command, and after each stop (s)."""
SAMPLE_HZ = 1000.0
"""The histogram's rate: ``PollMillisecond`` (``fw/moteus.cc`` l.364–368)."""


def histogram(x: np.ndarray, y: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """One window of the firmware's histogram (``DoHistogram``): the mean of ``y`` in
    each of 128 bins of ``x`` over ``[lo, hi]``, the first sample not counted, samples
    outside the window left out; NaN in an empty bin."""
    x, y = x[1:], y[1:]
    inside = (x >= lo) & (x <= hi)
    idx = np.clip(((x[inside] - lo) / (hi - lo) * HISTOGRAM_BINS).astype(int), 0, 127)
    s = np.bincount(idx, weights=y[inside], minlength=HISTOGRAM_BINS)
    c = np.bincount(idx, minlength=HISTOGRAM_BINS)
    with np.errstate(invalid="ignore", divide="ignore"):
        return s / c


def quantise(avg: np.ndarray) -> tuple[float, np.ndarray]:
    """``(scale, int8 table)`` as the script stores them: ``scale = max|x| / 127``,
    ``int(x / scale)``; ValueError on an all-zero table (the script divides by it)."""
    scale = float(max(abs(float(np.max(avg))), abs(float(np.min(avg)))) / 127.0)
    if not scale > 0:
        raise ValueError("moteus: every bin's mean current is 0, there is no table to scale")
    return scale, np.trunc(avg / scale).astype(np.int8)


def calibrate_moteus(
    motor: Motor, rig: Rig, servo: Servo, *, commutation: Motor | None = None, seed: int = 1
) -> LearntMap:
    """Run moteus's cogging calibration on the rig (module notes): the table in A."""
    n = rig.encoder.n_enc
    speed = 1.0 / motor.P  # 2 / poles rotor rev/s, poles = 2 P
    sample_time = int(1.0 / speed)  # int(average_count / speed), average_count 1
    if sample_time < 1:
        raise ValueError("moteus: the script's sample time int(1 / speed) is 0 at this speed")
    duration = SETTLE_S + SPLIT_COUNT * sample_time
    t0 = time.perf_counter()
    passes, revs = {}, 0.0
    for name, v in (("reverse", -speed), ("forward", speed)):
        r = run_servo(
            motor,
            servo,
            rig=rig,
            mode="position",
            vel_set=2.0 * math.pi * v,
            duration=duration,
            log_hz=SAMPLE_HZ,
            seed=seed + (0 if v < 0 else 1),
            commutation=commutation,
        )
        revs += r.revolutions
        lg = r.log
        count = np.floor(lg["theta"] * n / (2.0 * math.pi)).astype(np.int64) % n
        x = count / n  # the encoder's position in a turn
        values = []
        for i in range(SPLIT_COUNT):
            ta, tb = SETTLE_S + i * sample_time, SETTLE_S + (i + 1) * sample_time
            w = (lg["t"] >= ta) & (lg["t"] < tb)
            values.append(histogram(x[w], lg["iq_meas"][w], i / SPLIT_COUNT, (i + 1) / SPLIT_COUNT))
        h = np.concatenate(values)
        if not np.all(np.isfinite(h)):
            raise ValueError(
                "moteus: a histogram bin is empty: 'Ensure that PID values are set for smooth "
                "motion'"
            )
        passes[name] = h
    avg = 0.5 * (passes["forward"] + passes["reverse"])  # one bin per table entry
    scale, table = quantise(avg)
    wall = time.perf_counter() - t0
    est = motor if commutation is None else commutation
    return LearntMap(
        values=table.astype(float) * scale,
        apply="iq_linear",
        kt=torque_constant(est),
        cost=Cost(revolutions=revs, sim_s=2 * (duration + SETTLE_S), wall_s=wall),
        detail={
            "scale_a": scale,
            "table_int8": table.tolist(),
            "speed_rev_s": speed,
            "forward_a": passes["forward"].tolist(),
            "reverse_a": passes["reverse"].tolist(),
        },
    )
