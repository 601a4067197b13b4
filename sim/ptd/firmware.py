"""The firmware's own arithmetic on an exported cogging compensation.

Each function repeats, in numpy, what one firmware does with the table it is given, so
that a test can put an export through it and compare the torque applied with the
calibration's compensation ``-tau_cog*`` (eq. 5.12: the current that cancels the cogging
estimate; §5.2.3). Single-precision steps are kept in float32 as the firmware computes
them.

- ODrive 0.5.x (``Firmware/MotorControl/controller.cpp``, ``Controller::update``, tags
  fw-v0.5.1 .. fw-v0.5.6): ``anticogging_pos = pos_estimate / (1/3600)`` with
  ``pos_estimate`` the encoder's linear position in turns, then
  ``torque += cogging_map[clamp(mod((int)anticogging_pos, 3600), 0, 3600)]`` in Nm: a
  C cast (truncation towards zero), a positive modulo, no interpolation.
- moteus (``fw/bldc_servo_control.h``, ``ISR_DoPositionCommon``, firmware/v1.0.0):
  ``p = sources[commutation_source].filtered_value / cpr`` in [0, 1);
  ``left = min(1023, (int)(1024 p))``, ``right = (left + 1) % 1024``,
  ``frac = (p - left / 1024) 1024``, q current (A) ``= (right·s - left·s) frac + left·s``
  with ``s = motor.cogging_dq_scale``; only in the position modes.
- Beckhoff AX8000 (objects 0x32CB / 0x36CB, no public source): a drive model with the
  conventions left open, ``sign · sum r f(n psi + phi)`` with ``f`` sine or cosine,
  and the decoding of the one-run check that tells them apart.
- moteus_tool ``--write-config`` (``lib/python/moteus/moteus_tool.py``,
  ``write_config_stream``, python/v1.0.0): every line, right-stripped, that is not empty
  is sent to the device as a command, comments included; the device parses the values
  with ``strtof`` / ``strtoll`` and narrows them to the field's type (mjlib).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

ODRIVE_MAP_SIZE = 3600
MOTEUS_TABLE_SIZE = 1024
AX8000_CONVENTIONS = {
    "sin": (np.sin, 1.0),
    "cos": (np.cos, 1.0),
    "neg-sin": (np.sin, -1.0),
    "neg-cos": (np.cos, -1.0),
}
"""The four forms ``sign · f`` an AX8000 coefficient set could take (undocumented)."""


# ----------------------------------------------------------------------------------------
# ODrive 0.5.x


def odrive_bin(pos_estimate_turns) -> np.ndarray:
    """The ``cogging_map`` index ODrive 0.5.x reads at ``pos_estimate`` (turns).

    ``(int)(pos / getCoggingRatio())`` with ``getCoggingRatio() = 1.0f / 3600.0f``, in
    float32; the cast truncates towards zero, ``mod`` adds 3600 to a negative remainder.
    """
    pos = np.asarray(pos_estimate_turns, dtype=np.float32)
    ratio = np.float32(1.0) / np.float32(3600.0)
    q = np.trunc((pos / ratio).astype(np.float32)).astype(np.int64)
    r = np.fmod(q, ODRIVE_MAP_SIZE)
    r = np.where(r < 0, r + ODRIVE_MAP_SIZE, r)
    return np.clip(r, 0, ODRIVE_MAP_SIZE)


def odrive_anticogging_torque(cogging_map, pos_estimate_turns) -> np.ndarray:
    """Torque (Nm, float32) ODrive 0.5.x adds to the torque setpoint at ``pos_estimate``."""
    m = np.asarray(cogging_map, dtype=np.float32)
    if m.shape != (ODRIVE_MAP_SIZE,):
        raise ValueError(f"cogging_map must have {ODRIVE_MAP_SIZE} entries, got {m.shape}")
    return m[odrive_bin(pos_estimate_turns)]


# ----------------------------------------------------------------------------------------
# moteus


def moteus_commutation_position(filtered_value, cpr: int) -> np.ndarray:
    """``filtered_value * commutation_inv_cpr_`` (float32), the table's position in [0, 1)."""
    inv = np.float32(1.0) / np.float32(cpr)
    return (np.asarray(filtered_value, dtype=np.float32) * inv).astype(np.float32)


def moteus_q_comp(scale: float, table, commutation_position) -> np.ndarray:
    """q-axis current (A, float32) moteus adds at ``commutation_position`` (turns, [0, 1)).

    The firmware's ``sample`` lambda: linear interpolation between ``table[left]`` and
    ``table[(left + 1) % 1024]`` with each entry multiplied by ``cogging_dq_scale``.
    """
    t = np.asarray(table)
    if t.shape != (MOTEUS_TABLE_SIZE,):
        raise ValueError(f"cogging_dq_comp must have {MOTEUS_TABLE_SIZE} entries, got {t.shape}")
    t = t.astype(np.int8)
    n = np.float32(MOTEUS_TABLE_SIZE)
    p = np.asarray(commutation_position, dtype=np.float32)
    left = np.minimum(MOTEUS_TABLE_SIZE - 1, np.trunc(n * p).astype(np.int64))
    right = (left + 1) % MOTEUS_TABLE_SIZE
    frac = ((p - left.astype(np.float32) / n) * n).astype(np.float32)
    s = np.float32(scale)
    lc = t[left].astype(np.float32) * s
    rc = t[right].astype(np.float32) * s
    return ((rc - lc) * frac + lc).astype(np.float32)


@dataclass(frozen=True, kw_only=True, slots=True)
class MoteusWrite:
    """What ``moteus_tool --write-config FILE`` does with a file.

    Parameters
    ----------
    config : dict
        ``conf set`` keys and their values as the device stores them (``float`` of a
        float32 for the scale, ``int`` of an int8 for the table entries).
    commands : list of str
        Every line sent to the device, in order.
    errors : list of str
        Lines the device answers with ``ERR`` (not a command, an unknown key, an index past
        the table), which the tool lists as "Some config could not be set".
    persisted : bool
        A ``conf write`` was sent after the last ``conf set``.
    """

    config: dict
    commands: list
    errors: list
    persisted: bool


_CONF_SET = re.compile(r"conf set (\S+) (\S+)")
_STRTOLL = re.compile(r"\s*([+-]?)(0[xX][0-9a-fA-F]+|0[0-7]*|[1-9][0-9]*)")
_STRTOF = re.compile(
    r"\s*[+-]?(?:(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|inf(?:inity)?|nan)", re.IGNORECASE
)


def _strtoll(text: str) -> int:
    """C ``strtoll(text, NULL, 0)``: the longest numeric prefix (0x hex, 0 octal), else 0."""
    m = _STRTOLL.match(text)
    if m is None:
        return 0
    sign, digits = m.groups()
    value = (
        int(digits, 16)
        if digits[:2].lower() == "0x"
        else int(digits, 8 if digits[0] == "0" else 10)
    )
    return -value if sign == "-" else value


def _strtof(text: str) -> float:
    """C ``strtof(text, NULL)`` for decimal text: the longest float prefix as float32, else 0."""
    m = _STRTOF.match(text)
    return float(np.float32(float(m.group(0)))) if m else 0.0


def moteus_write_config(text: str) -> MoteusWrite:
    """Replay ``moteus_tool --write-config``: each non-empty right-stripped line is a command.

    The tool (``write_config_stream``) sends every line, comments included, and collects
    the ones the device answers with ``ERR``. The device side is modelled for the commands
    a cogging export needs, as mjlib's ``SetArchive`` parses them
    (``mjlib/micro/serializable_handler_detail.h``): ``conf set motor.cogging_dq_scale V``
    stores ``strtof(V)``; ``conf set motor.cogging_dq_comp.N V`` needs ``N`` a decimal index
    below 1024 and stores ``strtoll(V, 0)`` narrowed to int8, so an out-of-range value is
    not refused but wraps (200 is stored as -56); ``conf write`` persists. Any other line
    counts as refused here.
    """
    config, commands, errors = {}, [], []
    persisted = False
    for raw in text.splitlines():
        line = raw.rstrip()
        if not line:
            continue
        commands.append(line)
        if line == "conf write":
            persisted = True
            continue
        m = _CONF_SET.fullmatch(line)
        km = m and re.fullmatch(r"motor\.cogging_dq_comp\.(0|[1-9]\d*)", m.group(1))
        if m and m.group(1) == "motor.cogging_dq_scale":
            config[m.group(1)] = _strtof(m.group(2))
        elif km and int(km.group(1)) < MOTEUS_TABLE_SIZE:
            v = min(max(_strtoll(m.group(2)), -(2**63)), 2**63 - 1)  # strtoll saturates
            config[m.group(1)] = (v + 128) % 256 - 128  # then the int8 field wraps
        else:
            errors.append(line)
            continue
        persisted = False
    return MoteusWrite(config=config, commands=commands, errors=errors, persisted=persisted)


def moteus_tables(write: MoteusWrite) -> tuple[float, np.ndarray]:
    """``(cogging_dq_scale, cogging_dq_comp)`` as the device holds them after a write."""
    if "motor.cogging_dq_scale" not in write.config:
        raise ValueError("no motor.cogging_dq_scale was set")
    scale = float(write.config["motor.cogging_dq_scale"])
    t = np.zeros(MOTEUS_TABLE_SIZE, np.int8)
    for i in range(MOTEUS_TABLE_SIZE):
        t[i] = write.config.get(f"motor.cogging_dq_comp.{i}", 0)
    return scale, t


# ----------------------------------------------------------------------------------------
# Beckhoff AX8000


def ax8000_torque(terms, psi_deg, *, convention: str = "sin", gain: float = 1.0) -> np.ndarray:
    """Compensation torque (Nm) of coefficient sets ``(n, r, phi_deg)`` at angle ``psi``.

    A model of the drive with its undocumented conventions made explicit:
    ``gain · sign · sum r f(n psi + phi)``, ``(f, sign)`` from :data:`AX8000_CONVENTIONS`.
    """
    if convention not in AX8000_CONVENTIONS:
        raise ValueError(f"convention must be one of {tuple(AX8000_CONVENTIONS)}")
    f, sign = AX8000_CONVENTIONS[convention]
    psi = np.deg2rad(np.asarray(psi_deg, dtype=float))
    out = np.zeros_like(psi)
    for n, r, ph in terms:
        out += r * f(n * psi + np.deg2rad(ph))
    return gain * sign * out


AX8000_CHECK_TERMS = ((1, 0.0), (2, 0.0), (3, 90.0))
"""The check's coefficient sets ``(order, phase_deg)``, all of one amplitude: orders 1 and
2 fix the angle zero and the form ``sign · f``; the 3rd's 90° lands +90° or -90° off the
prediction of the first two as the drive's angle runs with its position or against it."""


@dataclass(frozen=True, kw_only=True, slots=True)
class AX8000Conventions:
    """What the one-run check tells of the drive's cogging compensation.

    Parameters
    ----------
    convention : str
        ``sin``, ``cos``, ``neg-sin`` or ``neg-cos``: the form of one coefficient set.
    direction : int
        +1 when the drive's cogging angle increases with the logged position, else -1.
    zero_deg : float
        The logged position (deg, mechanical) at which the drive's cogging angle is 0.
    basis : str
        ``mechanical`` (order n = n periods a revolution) or ``electrical`` (n P).
    misfit_deg : float
        How far the measured phases are from the nearest consistent reading (deg); a few
        degrees is measurement noise, tens of degrees means the log does not fit the model.
    """

    convention: str
    direction: int
    zero_deg: float
    basis: str
    misfit_deg: float


def _wrap180(x):
    return (np.asarray(x, dtype=float) + 180.0) % 360.0 - 180.0


def decode_ax8000_check(
    position_deg, demand_Nm, *, P: int, fine_order: int | None = None, n_bins: int = 360
) -> AX8000Conventions:
    """Read the drive's conventions off a logged run of the check's coefficient sets.

    Parameters
    ----------
    position_deg : array
        The drive's position actual value (deg, mechanical, any number of turns) logged
        with ``demand_Nm`` while the rotor turns through at least one revolution.
    demand_Nm : array
        The drive's cogging compensation torque demand (0x3241:0C, Nm) at those positions.
    P : int
        Pole pairs (to tell mechanical from electrical orders).
    fine_order : int, optional
        The order of the check's 4th set (phase 0), when it has one: the zero is then
        refined to its period (a zero error of e degrees turns the n-th harmonic by n e).
    """
    phi = np.mod(np.asarray(position_deg, dtype=float), 360.0)
    d = np.asarray(demand_Nm, dtype=float)
    if phi.shape != d.shape or phi.size < n_bins:
        raise ValueError("position and demand need the same length, a revolution's worth")
    idx = np.minimum((phi / 360.0 * n_bins).astype(int), n_bins - 1)
    if np.any(np.bincount(idx, minlength=n_bins) == 0):
        raise ValueError("the log does not cover a whole revolution")
    x = np.deg2rad(phi)
    best = None
    for basis, m in (("mechanical", 1), ("electrical", int(P))):
        orders = [k * m for k, _ in AX8000_CHECK_TERMS]
        if fine_order:
            orders.append(int(fine_order) * m)
        # least squares on the raw samples: d = sum a_o sin(o x) + b_o cos(o x) + c
        A = np.column_stack(
            [f(o * x) for o in orders for f in (np.sin, np.cos)] + [np.ones_like(x)]
        )
        coef, *_ = np.linalg.lstsq(A, d, rcond=None)
        fit = float(np.sum((A @ coef - d) ** 2))
        if best is None or fit < best[0]:
            best = (fit, basis, m, coef)
    _, basis, m, coef = best
    # a sin(o x) + b cos(o x) = A sin(o x + delta), delta = atan2(b, a)
    delta = [
        float(np.rad2deg(np.arctan2(coef[2 * i + 1], coef[2 * i]))) for i in range(len(coef) // 2)
    ]
    d1, d2, d3 = delta[:3]
    e = float(_wrap180(d3 - (2 * d2 - d1)))
    direction = 1 if e > 0 else -1
    if direction > 0:
        psi0, C = d2 - d1, 2 * d1 - d2
    else:
        psi0, C = d1 - d2, 180.0 - 2 * d1 + d2
    k = int(np.rint(np.mod(C, 360.0) / 90.0)) % 4
    convention = ("sin", "cos", "neg-sin", "neg-cos")[k]
    misfit = max(abs(float(_wrap180(C - 90.0 * k))), abs(abs(e) - 90.0))
    if fine_order:
        n_h = int(fine_order)
        c_k = 90.0 * k  # the form's phase, exact once decoded
        base = delta[3] - c_k if direction > 0 else 180.0 - delta[3] - c_k
        period = 360.0 / n_h
        fine = base / n_h + period * np.arange(n_h)
        psi0 = float(fine[np.argmin(np.abs(_wrap180(fine - psi0)))])
    zero = float(np.mod(-direction * psi0 / m, 360.0 / m))
    return AX8000Conventions(
        convention=convention, direction=direction, zero_deg=zero, basis=basis, misfit_deg=misfit
    )
