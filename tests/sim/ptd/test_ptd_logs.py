"""Calibration of real-rig logs: the import format, its checks and its round trip."""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from ptd_helpers import log_rows, rel_rms, weighted_alpha

from ripplelab.sim.methods import reference_current
from ripplelab.sim.motor import cdu_motor
from ripplelab.sim.ptd import calibrate_log, injection_tables, measured_torque, read_emf, read_log
from ripplelab.sim.ptd.logs import write_emf, write_log


def _write(tmp_path, motor, truth, I, *, sensor, n_rev=3, noise=0.0, seed=0, labels=None):
    T = measured_torque(
        motor,
        truth,
        I,
        sensor=sensor,
        noise_rms=noise,
        n_rev=n_rev,
        rng=np.random.default_rng(seed),
        revolutions=True,
    )
    Ir = np.repeat(I[:, None], n_rev, axis=1)
    labels = labels or [f"{i + 1}Nm" for i in range(len(I))]
    path = tmp_path / "log.csv"
    write_log(path, log_rows(Ir, T, labels))
    return path


def test_full_sensor_log_round_trip(tmp_path, motor, table71, uncompensated):
    """A log written from known alpha, beta and cogging (full sensor, three revolutions
    per run) reads back and calibrates to them; P comes from the back EMF."""
    log_path = _write(tmp_path, motor, table71, uncompensated, sensor="full")
    write_emf(tmp_path / "emf.csv", motor.K)
    log = read_log(log_path)
    assert log.n_enc == motor.n_enc and len(log.runs) == 5 and log.samples.min() == 3
    res = calibrate_log(log, read_emf(tmp_path / "emf.csv"))
    d = res.decoupling
    assert d.sensor == "full" and d.model == "shared" and res.calibration.P == 8
    assert_allclose(d.alpha, table71.alpha, rtol=1e-5)
    assert_allclose(d.beta, table71.beta, atol=1e-5)
    assert rel_rms(d.tau_cog, motor.tau_cog) < 1e-4
    assert res.epsilon_source == "not needed"
    assert_allclose(res.calibration.tau_ref, [1, 2, 3, 4, 5], atol=0.01)


def test_dynamic_log_with_injection_estimates_epsilon(tmp_path, motor, table71, uncompensated):
    """A dynamic sensor's log with runs that inject torque harmonics: epsilon is estimated
    (§5.4) and alpha, beta, cogging recovered with 0.05 Nm noise within Table 7.1."""
    inj, _ = injection_tables(motor.with_cogging(None), n_tables=4)
    I = np.concatenate([uncompensated, inj])
    labels = [f"{i}Nm" for i in range(1, 6)] + [f"inject{i}" for i in range(4)]
    path = _write(tmp_path, motor, table71, I, sensor="dynamic", noise=0.05, labels=labels)
    res = calibrate_log(read_log(path), motor.K)
    assert res.decoupling.sensor == "dynamic" and res.epsilon_source == "estimated"
    eps = weighted_alpha(I, motor.K, table71.alpha)
    assert_allclose(res.decoupling.epsilon, eps, rtol=0.01)
    assert np.max(np.abs(res.decoupling.alpha / table71.alpha - 1)) < 0.035
    assert np.max(np.abs(res.decoupling.beta - table71.beta)) < 0.12
    assert rel_rms(res.decoupling.tau_cog, motor.tau_cog) < 0.03


def test_other_encoder_resolution_is_resampled(tmp_path, table71):
    """A 1024-state log with a 4096-state back EMF: K is resampled to the drive's encoder."""
    fine = cdu_motor(n_enc=4096)
    coarse = cdu_motor(n_enc=1024)
    I = np.stack([reference_current(coarse.with_cogging(None), "tdm", t) for t in (1, 3, 5)])
    path = _write(tmp_path, coarse, table71, I, sensor="dynamic", n_rev=2)
    res = calibrate_log(read_log(path), fine.K, epsilon=weighted_alpha(I, coarse.K, table71.alpha))
    assert any("resampled" in n for n in res.notes)
    assert res.calibration.n_enc == 1024
    assert_allclose(res.decoupling.alpha, table71.alpha, rtol=1e-3)
    assert_allclose(res.decoupling.beta, table71.beta, atol=1e-3)


def _csv(tmp_path, text, name="bad.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_bad_logs_give_clear_errors(tmp_path, motor, table71, uncompensated):
    """Missing columns, NaN, a run shorter than a revolution and a rank-deficient X each
    name their problem."""
    with pytest.raises(ValueError, match="missing column.*torque"):
        read_log(_csv(tmp_path, "run,encoder,i_a,i_b,i_c\n1,0,1,2,3\n"))
    rows = "run,encoder,i_a,i_b,i_c,torque\n" + "".join(
        f"1,{e},0.1,0.2,0.3,{'nan' if e == 5 else 0.1}\n" for e in range(16)
    )
    with pytest.raises(ValueError, match="torque has 1 NaN.*line 7"):
        read_log(_csv(tmp_path, rows))
    rows = "run,encoder,i_a,i_b,i_c,torque\n" + "".join(
        f"1,{e},0.1,0.2,0.3,0.1\n" for e in list(range(10)) + [15]
    )
    with pytest.raises(ValueError, match="shorter than a revolution"):
        read_log(_csv(tmp_path, rows))
    with pytest.raises(ValueError, match="no such file"):
        read_log(tmp_path / "none.csv")
    # one set-point only, dynamic sensor, no injection, no epsilon: epsilon cannot be had
    path = _write(tmp_path, motor, table71, uncompensated[2:3], sensor="dynamic", n_rev=2)
    with pytest.raises(ValueError, match="cannot estimate epsilon"):
        calibrate_log(read_log(path), motor.K)
    # one set-point, forced shared model: imbalance not separable from cogging
    path = _write(tmp_path, motor, table71, uncompensated[2:3], sensor="full", n_rev=1)
    with pytest.raises(ValueError, match="rank-deficient X.*two set-points"):
        calibrate_log(read_log(path), motor.K, model="shared")


def test_bad_emf_gives_clear_errors(tmp_path):
    with pytest.raises(ValueError, match="missing column.*k_c"):
        read_emf(_csv(tmp_path, "encoder,k_a,k_b\n0,1,2\n"))
    rows = "encoder,k_a,k_b,k_c\n" + "".join(f"{e},1,2,3\n" for e in (0, 1, 2, 3, 4, 5, 6, 6))
    with pytest.raises(ValueError, match="exactly once"):
        read_emf(_csv(tmp_path, rows))
    rows = "encoder,k_a,k_b,k_c\n" + "".join(f"{e},1,,3\n" for e in range(8))
    with pytest.raises(ValueError, match="k_b has 8 NaN, empty"):
        read_emf(_csv(tmp_path, rows))
