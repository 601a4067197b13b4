"""Each firmware's own lookup on the exported data applies -tau_cog* of a real calibration.

The emulations in ``sim.ptd.firmware`` repeat ODrive 0.5.x's ``Controller::update`` and
moteus's ``ISR_DoPositionCommon`` arithmetic (index, interpolation or none, float32,
int8 × scale); the AX8000 has a drive model with its undocumented conventions explicit.
The residual is RMS(applied - (-tau_cog*)) / RMS(tau_cog*), evaluated at 4 device
positions per encoder state and translated back to the calibration's angle and torque
sign.
"""

import numpy as np
import pytest
from cdu_calibration import cdu_calibration
from export_readers import read_ax8000, read_ax8000_startup, read_moteus, read_odrive, startup_terms

from ripplelab.sim.ptd.exports import Alignment, export_calibration, render_export
from ripplelab.sim.ptd.exports.alignment import device_table
from ripplelab.sim.ptd.exports.ax8000 import ax8000_alignment, ax8000_terms
from ripplelab.sim.ptd.exports.fourier import sample_periodic
from ripplelab.sim.ptd.exports.moteus import moteus_table
from ripplelab.sim.ptd.exports.odrive import odrive_map
from ripplelab.sim.ptd.firmware import (
    AX8000_CHECK_TERMS,
    AX8000_CONVENTIONS,
    ax8000_torque,
    decode_ax8000_check,
    moteus_commutation_position,
    moteus_q_comp,
    moteus_tables,
    moteus_write_config,
    odrive_anticogging_torque,
    odrive_bin,
)

ALIGNMENTS = [
    Alignment(),
    Alignment(offset_deg=37.3),
    Alignment(offset_deg=-200.05, reverse=True),
    Alignment(reverse=True),
]
IDS = ["aligned", "offset", "offset-reversed", "reversed"]
MOTEUS_CPR = 16384  # the onboard AS5047P's counts (fw/motor_position.h)


@pytest.fixture(scope="module")
def cal():
    return cdu_calibration()[0]


@pytest.fixture(scope="module")
def truth(cal):
    """(theta turns, -tau_cog* there, its RMS) at 4 positions per encoder state."""
    theta = np.arange(4 * cal.n_enc) / (4 * cal.n_enc)
    comp = sample_periodic(-cal.tau_cog, theta)
    return theta, comp, float(np.sqrt(np.mean(cal.tau_cog**2)))


def _rel(applied, want, rms):
    return float(np.sqrt(np.mean((applied - want) ** 2)) / rms)


def _odrive_residual(m, device: Alignment, truth, turns=(0, 1, 2)) -> float:
    theta, want, rms = truth
    res = []
    for k in turns:
        pos = np.mod(device.to_device(theta), 1.0) + k  # pos_estimate is linear, in turns
        res.append(device.sign * odrive_anticogging_torque(m, pos) - want)
    return _rel(np.concatenate(res), 0.0, rms)


def _moteus_residual(scale, q, kt, device: Alignment, truth) -> float:
    theta, want, rms = truth
    counts = np.mod(device.to_device(theta), 1.0) * MOTEUS_CPR  # filtered_value, counts
    p = moteus_commutation_position(counts, MOTEUS_CPR)
    return _rel(device.sign * kt * moteus_q_comp(scale, q, p), want, rms)


def test_the_calibration_is_a_real_one(cal):
    """The cogging estimate comes out of the decoupling, not the plant: close to the
    truth but not it (sensor noise), in the calibration's units."""
    motor = cdu_calibration()[1]
    err = np.sqrt(np.mean((cal.tau_cog - motor.tau_cog) ** 2)) / np.std(motor.tau_cog)
    assert 1e-5 < err < 0.02


# ----------------------------------------------------------------------------------------
# ODrive 0.5.x


def test_odrive_index_is_the_firmwares_cast_and_modulo():
    """(int)(pos / (1/3600)) truncates towards zero, mod() wraps negatives, 3600 bins a turn."""
    pos = np.array(
        [0.0, 0.4 / 3600, 1.0 / 3600, 1.0, 2.25, 1 - 0.5 / 3600, -0.4 / 3600, -1.5 / 3600]
    )
    assert odrive_bin(pos).tolist() == [0, 0, 1, 0, 900, 3599, 0, 3599]


@pytest.mark.parametrize("al", ALIGNMENTS, ids=IDS)
def test_odrive_applies_the_compensation_within_3_percent(tmp_path, cal, truth, al):
    """ODrive's lookup over three turns of positive pos_estimate applies -tau_cog* within
    3 % RMS; the zero-order hold over 3600 bins leaves ~2.4 % on the 48th harmonic."""
    m = read_odrive(export_calibration(cal, "odrive", tmp_path / "o.json", alignment=al))
    r = _odrive_residual(m, al, truth)
    assert 0.015 < r <= 0.03, r


def test_odrive_bins_sampled_at_their_edges_would_fail(cal, truth):
    """The same map sampled at i/3600 instead of the bin's centre lags half a bin: ~5 %."""
    m = device_table(-cal.tau_cog, np.arange(3600) / 3600).astype(np.float32)
    assert _odrive_residual(m, Alignment(), truth) > 0.04


def test_odrive_negative_positions_read_one_bin_late(cal, truth):
    """A C cast truncates towards zero: for pos_estimate < 0 entry i serves (i-1, i]
    bins, so the centre-sampled map lags a whole bin there (documented, ~9 %)."""
    m = odrive_map(cal.tau_cog)
    r = _odrive_residual(m, Alignment(), truth, turns=(-3, -2))
    assert r > 0.06


def test_odrive_export_says_stock_firmware_cannot_load_it(cal):
    out = render_export(cal, "odrive")
    assert '"loads_into_stock_firmware": false' in out.text
    assert any("cannot load" in n and "input_torque" in n for n in out.notes)


# ----------------------------------------------------------------------------------------
# moteus


def test_moteus_interpolates_like_the_firmware():
    """left = (int)(1024 p), right = left + 1 wrapping to 0, linear in between, × scale."""
    t = np.zeros(1024, np.int8)
    t[0], t[1], t[1023] = 10, 20, -30
    p = np.array([0.0, 0.5 / 1024, 1.0 / 1024, 1023.5 / 1024])
    assert np.allclose(moteus_q_comp(0.5, t, p), [5.0, 7.5, 10.0, -5.0], atol=1e-4)


def test_moteus_file_loads_with_write_config(tmp_path, cal):
    """moteus_tool --write-config sends every non-empty line: the file holds only
    conf set lines the device takes (the scale, 1024 int8 entries) and conf write."""
    text = export_calibration(cal, "moteus", tmp_path / "m.cfg").read_text()
    w = moteus_write_config(text)
    assert w.errors == [] and w.persisted and len(w.commands) == 1026
    assert not any(line.lstrip().startswith("#") for line in text.splitlines())
    scale, q = moteus_tables(w)
    assert 0 < scale and np.max(np.abs(q)) == 127
    # what the device stores is what the exporter meant (float32 scale, int8 entries)
    want_scale, want_q = moteus_table(-cal.tau_cog / cal.torque_constant())
    assert scale == want_scale and np.array_equal(q, want_q)
    # a comment is sent as a command and refused
    assert moteus_write_config("# note\n" + text).errors == ["# note"]


def test_moteus_device_wraps_an_out_of_range_entry_instead_of_refusing_it():
    """mjlib parses with strtoll and narrows to int8: 200 is stored as -56, with no error,
    so only the stored table (checked above) shows an exporter that overflows; an index
    past 1024 is an unknown key and refused."""
    w = moteus_write_config(
        "conf set motor.cogging_dq_scale 0.5\nconf set motor.cogging_dq_comp.3 200\n"
        "conf set motor.cogging_dq_comp.1024 1\nconf write\n"
    )
    assert w.errors == ["conf set motor.cogging_dq_comp.1024 1"] and w.persisted
    scale, q = moteus_tables(w)
    assert scale == 0.5 and q[3] == -56


@pytest.mark.parametrize("al", ALIGNMENTS, ids=IDS)
def test_moteus_applies_the_compensation_within_1_5_percent(tmp_path, cal, truth, al):
    """q current (A) × K_t from the firmware's interpolation over the commutation
    encoder's counts applies -tau_cog* within 1.5 % RMS (int8 steps and linear
    interpolation over 1024 entries)."""
    scale, q = read_moteus(export_calibration(cal, "moteus", tmp_path / "m.cfg", alignment=al))
    r = _moteus_residual(scale, q, cal.torque_constant(), al, truth)
    assert r <= 0.015, r


# ----------------------------------------------------------------------------------------
# What misalignment costs


def test_misalignment_costs_on_the_cdu_motor(cal, truth):
    """A table exported for offset X on a device at X + 1° leaves most of the cogging,
    at X + 3.75° (half the 48th harmonic's period) it doubles it; a reversed device fed
    the unreversed table gets 2 × the even part of -tau_cog* about encoder state 0."""
    X = 37.3
    al = Alignment(offset_deg=X)
    m = odrive_map(cal.tau_cog, al)
    kt = cal.torque_constant()
    scale, q = moteus_table(-cal.tau_cog / kt, al)
    cost = {}
    for name, dev in (
        ("1deg", Alignment(offset_deg=X + 1.0)),
        ("3.75deg", Alignment(offset_deg=X + 3.75)),
        ("reversed", Alignment(offset_deg=X, reverse=True)),
    ):
        cost[name] = (
            _odrive_residual(m, dev, truth, turns=(0,)),
            _moteus_residual(scale, q, kt, dev, truth),
        )
    assert all(0.75 < c < 0.9 for c in cost["1deg"])
    assert all(1.9 < c < 2.05 for c in cost["3.75deg"])
    theta, want, rms = truth
    even = _rel(sample_periodic(-cal.tau_cog, -theta) + want, 0.0, rms)
    assert np.allclose(cost["reversed"], even, atol=0.01)


def test_a_reversed_direction_costs_up_to_double_where_the_zero_falls(cal):
    """The cost of a missed --reverse depends on where encoder state 0 falls on the
    cogging: from ~0 (its 48th harmonic odd about it) to ~2× (even about it)."""
    n = cal.n_enc
    comp = -cal.tau_cog
    rms = np.sqrt(np.mean(comp**2))
    costs = []
    for z in np.linspace(0, 7.5, 31):  # a period of the 48th harmonic, in degrees
        c = sample_periodic(comp, np.arange(n) / n + z / 360)
        costs.append(np.sqrt(np.mean((c + c[np.mod(-np.arange(n), n)]) ** 2)) / rms)
    assert min(costs) < 0.25 and max(costs) > 1.9


# ----------------------------------------------------------------------------------------
# Beckhoff AX8000


def test_ax8000_sets_respect_the_drives_ranges(tmp_path, cal):
    """At most 10 sets, order an integer 0–200, phase in [0, 360)°, amplitude >= 0 Nm."""
    for al in ALIGNMENTS:
        terms = read_ax8000(export_calibration(cal, "ax8000", tmp_path / "a.csv", alignment=al))
        assert 1 <= len(terms) <= 10
        for n, r, ph in terms:
            assert isinstance(n, int) and 0 <= n <= 200 and r >= 0 and 0 <= ph < 360
        assert terms[0][0] == 48  # the 6th electrical harmonic
        assert [t[1] for t in terms] == sorted((t[1] for t in terms), reverse=True)


def test_ax8000_ten_largest_leave_what_they_report(tmp_path, cal, truth):
    """The drive model sums the sets; what it leaves is the reported residual, and the
    10 largest terms leave less than 1 %, 3 terms more."""
    res = ax8000_terms(-cal.tau_cog)
    theta, want, rms = truth
    applied = ax8000_torque(res.terms, 360 * theta)
    assert np.isclose(_rel(applied, want, rms), res.residual_rel, rtol=0.05, atol=1e-4)
    assert res.residual_rel < 0.01
    assert ax8000_terms(-cal.tau_cog, n_terms=3).residual_rel > res.residual_rel
    with pytest.raises(ValueError, match="1 to 10"):
        ax8000_terms(-cal.tau_cog, n_terms=11)


def test_ax8000_startup_list_writes_the_sets_gain_and_source(tmp_path, cal):
    """0x32CB:01 = 3 (startup list), :02 gain 1, Coef k at 0x07 + 3k (n, phi, r)."""
    terms = read_ax8000(export_calibration(cal, "ax8000", tmp_path / "a.csv"))
    w = read_ax8000_startup(export_calibration(cal, "ax8000-startup", tmp_path / "s.csv"))
    assert w[(0x32CB, 0x01)] == "3" and float(w[(0x32CB, 0x02)]) == 1.0
    assert len(w) == 2 + 30 and max(s for _, s in w) == 0x24
    back, gain = startup_terms(w)
    assert gain == 1.0 and np.allclose(back, terms, rtol=1e-8, atol=1e-6)
    wb = read_ax8000_startup(
        export_calibration(cal, "ax8000-startup", tmp_path / "b.csv", channel="B")
    )
    assert {i for i, _ in wb} == {0x36CB}


@pytest.mark.parametrize("convention", list(AX8000_CONVENTIONS))
@pytest.mark.parametrize("direction", [1, -1])
def test_ax8000_one_run_check_tells_the_conventions_apart(
    tmp_path, cal, truth, convention, direction
):
    """A drive with any of the 4 forms, either direction and an unknown zero: one logged
    revolution of the check's sets decodes them, and the export made with the decoded
    options applies -tau_cog* on the drive within the reported residual."""
    rng = np.random.default_rng([list(AX8000_CONVENTIONS).index(convention), direction + 1])
    zero = float(rng.uniform(0, 360))
    check, gain = startup_terms(
        read_ax8000_startup(export_calibration(cal, "ax8000-check", tmp_path / "check.csv"))
    )
    assert [(n, ph) for n, _, ph in check] == [*AX8000_CHECK_TERMS, (48, 0.0)] and gain == 1

    def drive(terms, phi_deg):  # the drive's cogging angle psi = dir (phi - zero)
        return ax8000_torque(terms, direction * (phi_deg - zero), convention=convention)

    phi_log = np.linspace(-30, 400, 20000)  # a slow revolution and a bit, noisy readout
    demand = drive(check, phi_log) + rng.normal(0, 0.01, phi_log.size)
    got = decode_ax8000_check(phi_log, demand, P=cal.P, fine_order=48)
    assert (got.convention, got.direction, got.basis) == (convention, direction, "mechanical")
    assert abs((got.zero_deg - zero + 180) % 360 - 180) < 0.005 and got.misfit_deg < 3
    user = Alignment(offset_deg=123.0, reverse=True)  # position actual value vs calibration
    al, conv = ax8000_alignment(got, user)
    res = ax8000_terms(-cal.tau_cog, al, convention=conv)
    theta, want, rms = truth
    phi = user.to_device(theta) * 360
    applied = user.sign * drive(res.terms, phi)
    assert _rel(applied, want, rms) < res.residual_rel + 0.01


def test_an_offset_counts_modulo_a_turn(cal):
    """The device's position zero is periodic: X + k·360° gives the table of X (the offset
    is reduced exactly before it meets the sub-degree angles), -X that of 360° - X."""
    m = odrive_map(cal.tau_cog, Alignment(offset_deg=37.3))
    np.testing.assert_allclose(
        odrive_map(cal.tau_cog, Alignment(offset_deg=37.3 + 360.0 * 2000)), m, atol=1e-6
    )
    np.testing.assert_allclose(
        odrive_map(cal.tau_cog, Alignment(offset_deg=-37.3)),
        odrive_map(cal.tau_cog, Alignment(offset_deg=360.0 - 37.3)),
        atol=1e-6,
    )
    with pytest.raises(ValueError, match="within"):
        Alignment(offset_deg=1e300)
