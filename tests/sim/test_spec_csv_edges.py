"""CSV tables and rig logs at their edges: byte-order marks, other separators, values
beyond any motor, blank run labels, binary files, and how messages name the encoder's
resolution."""

from __future__ import annotations

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from ripplelab.sim.motor import cdu_motor
from ripplelab.sim.ptd.logs import read_emf, read_log, write_emf, write_log
from ripplelab.sim.spec import (
    K_LIMIT,
    TAU_COG_LIMIT,
    load_motor,
    read_cogging_csv,
    read_emf_csv,
    write_cogging_csv,
    write_emf_csv,
)

N_ENC = 512
BOM = "\ufeff"


def _emf() -> str:
    return write_emf_csv(cdu_motor(n_enc=N_ENC).K)


def _log(tmp_path, n_rev: int = 1, runs=("a", "b")):
    path = tmp_path / "log.csv"
    e = np.tile(np.arange(N_ENC), n_rev)
    I = np.ones((e.size, 3))
    write_log(path, [(r, e, I, np.full(e.size, 0.1)) for r in runs])
    return path


def _edit(path, line: int, text: str):
    """Replace line ``line`` (1-based) of a file."""
    rows = path.read_text().splitlines()
    rows[line - 1] = text
    path.write_text("\n".join(rows) + "\n")
    return path


# byte-order marks


def test_tables_with_a_byte_order_mark_read_as_without(tmp_path):
    K = read_emf_csv(_emf())
    assert_allclose(read_emf_csv((BOM + _emf()).encode()), K)
    assert_allclose(read_emf_csv(BOM + _emf()), K)
    (tmp_path / "emf.csv").write_text(BOM + _emf(), encoding="utf-8")
    assert_allclose(read_emf_csv(tmp_path / "emf.csv"), K)
    tau = cdu_motor(n_enc=N_ENC).tau_cog
    assert_allclose(read_cogging_csv((BOM + write_cogging_csv(tau)).encode()), tau, atol=1e-9)


def test_a_log_and_back_emf_with_a_byte_order_mark_read_as_without(tmp_path):
    path = _log(tmp_path)
    plain = read_log(path)
    path.write_text(BOM + path.read_text(), encoding="utf-8")
    assert read_log(path).runs == plain.runs
    write_emf(tmp_path / "emf.csv", cdu_motor(n_enc=N_ENC).K)
    K = read_emf(tmp_path / "emf.csv")
    (tmp_path / "emf.csv").write_text(BOM + (tmp_path / "emf.csv").read_text(), encoding="utf-8")
    assert_allclose(read_emf(tmp_path / "emf.csv"), K)


def test_a_motor_file_with_a_byte_order_mark_loads(tmp_path):
    (tmp_path / "emf.csv").write_text(BOM + _emf(), encoding="utf-8")
    doc = json.dumps({"pole_pairs": 8, "encoder_states": N_ENC, "back_emf": {"table": "emf.csv"}})
    (tmp_path / "m.json").write_text(BOM + doc, encoding="utf-8")
    assert_allclose(load_motor(tmp_path / "m.json").K, read_emf_csv(_emf()))


# other separators


@pytest.mark.parametrize(("sep", "named"), [(";", "';'"), ("\t", "tabs")])
def test_a_table_of_another_separator_is_named_as_such(sep, named):
    with pytest.raises(ValueError, match=f"separated by {named}; ripplelab reads comma-sep"):
        read_emf_csv(_emf().replace(",", sep))
    with pytest.raises(ValueError, match=f"separated by {named}"):
        read_cogging_csv(write_cogging_csv(np.zeros(N_ENC)).replace(",", sep))


@pytest.mark.parametrize(("sep", "named"), [(";", "';'"), ("\t", "tabs")])
def test_a_log_of_another_separator_is_named_as_such(tmp_path, sep, named):
    path = _log(tmp_path)
    path.write_text(path.read_text().replace(",", sep))
    with pytest.raises(ValueError, match=f"separated by {named}; ripplelab reads comma-sep"):
        read_log(path)
    emf = tmp_path / "emf.csv"
    emf.write_text(_emf().replace(",", sep))
    with pytest.raises(ValueError, match=f"separated by {named}"):
        read_emf(emf)


def test_a_comma_separated_header_missing_a_column_still_names_it(tmp_path):
    with pytest.raises(ValueError, match=r"missing column\(s\) \['k_c'\]"):
        read_emf_csv(_emf().replace("k_c", "k;c"))
    path = _log(tmp_path)
    path.write_text(path.read_text().replace("torque", "tau"))
    with pytest.raises(ValueError, match=r"missing column\(s\) torque"):
        read_log(path)


# values beyond any motor


def test_a_back_emf_table_beyond_the_limit_is_refused_naming_line_and_column():
    rows = _emf().splitlines()
    rows[4] = "3,0.1,0.1,1e308"
    with pytest.raises(ValueError, match=r"line 5, column k_c: 1e\+308 is beyond ±1000 V·s/rad"):
        read_emf_csv("\n".join(rows))
    rows[4] = f"3,0.1,0.1,{K_LIMIT}"  # the bound itself is taken
    assert read_emf_csv("\n".join(rows))[3, 2] == K_LIMIT


def test_line_numbers_count_comments_and_blank_lines():
    rows = _emf().splitlines()
    rows[4] = "3,0.1,-2e3,0.1"
    text = "# a comment\n\n" + "\n".join(rows)
    with pytest.raises(ValueError, match="line 7, column k_b"):
        read_emf_csv(text)
    rows[4] = "3,0.1,nan,0.1"
    with pytest.raises(ValueError, match=r"line\(s\) \[7\]"):
        read_emf_csv("# a comment\n\n" + "\n".join(rows))


def test_a_cogging_table_beyond_the_limit_is_refused():
    text = write_cogging_csv(np.r_[np.zeros(N_ENC - 1), 2 * TAU_COG_LIMIT])
    with pytest.raises(ValueError, match=f"line {N_ENC + 1}, column tau_cog: 2e\\+06"):
        read_cogging_csv(text)


def test_log_currents_and_torques_beyond_the_limits_are_refused(tmp_path):
    path = _edit(_log(tmp_path), 4, "a,2,1,-3e6,1,0.1")
    with pytest.raises(ValueError, match=r"line 4, column i_b: -3e\+06 is beyond ±1e\+06 A"):
        read_log(path)
    path = _edit(_log(tmp_path), 9, "a,7,1,1,1,1e300")
    with pytest.raises(ValueError, match=r"line 9, column torque: 1e\+300 is beyond ±1e\+06 Nm"):
        read_log(path)


def test_a_back_emf_csv_beyond_the_limit_is_refused_by_the_log_reader(tmp_path):
    rows = _emf().splitlines()
    rows[2] = "1,1e308,0,0"
    (tmp_path / "emf.csv").write_text("\n".join(rows))
    with pytest.raises(ValueError, match=r"line 3, column k_a: 1e\+308 is beyond ±1000 V·s/rad"):
        read_emf(tmp_path / "emf.csv")


# blank run labels, binary files


def test_a_blank_run_label_names_its_line(tmp_path):
    path = _edit(_log(tmp_path), 6, ",4,1,1,1,0.1")
    with pytest.raises(ValueError, match="line 6: the run column is empty"):
        read_log(path)


def test_line_numbers_of_a_log_count_blank_lines(tmp_path):
    path = _log(tmp_path)
    rows = path.read_text().splitlines()
    rows[3] = "a,2,1,x,1,0.1"
    path.write_text("\n".join(rows[:2] + ["", ""] + rows[2:]) + "\n")
    with pytest.raises(
        ValueError, match=r"column i_b has 1 NaN, empty or non-numeric value\(s\) \(line 6\)"
    ):
        read_log(path)


def test_a_npy_file_read_as_a_log_or_back_emf_is_binary(tmp_path):
    np.save(tmp_path / "K.npy", cdu_motor(n_enc=N_ENC).K)
    with pytest.raises(ValueError, match="the file is binary, expected CSV text"):
        read_log(tmp_path / "K.npy")
    with pytest.raises(ValueError, match="the file is binary, expected CSV text"):
        read_emf(tmp_path / "K.npy")
    (tmp_path / "latin1.csv").write_bytes(b"run,encoder,i_a,i_b,i_c,torque\n\x93a\n")
    with pytest.raises(ValueError, match="not UTF-8 text"):
        read_log(tmp_path / "latin1.csv")


# how the encoder's resolution is named


def test_a_short_run_names_the_callers_encoder_states_option(tmp_path):
    path = _log(tmp_path)
    with pytest.raises(ValueError, match="give --encoder-states if"):
        read_log(path, encoder_states=2 * N_ENC)
    with pytest.raises(ValueError, match="give encoder_states if") as e:
        read_log(path, encoder_states=2 * N_ENC, encoder_states_option="encoder_states")
    assert "--" not in str(e.value)
    path = _edit(path, 2 + N_ENC - 1, "a,0,1,1,1,0.1")  # run a misses its last state
    with pytest.raises(ValueError, match="run 'a' covers 511 of 512 .* give encoder_states if"):
        read_log(path, encoder_states_option="encoder_states")


def test_a_description_beyond_the_tables_bounds_is_refused():
    """A motor description makes only motors whose tables can be written and read back:
    a back EMF beyond ±1000 V·s/rad is refused naming back_emf."""
    from ripplelab.sim.spec import motor_from_spec

    spec = {
        "pole_pairs": 4,
        "encoder_states": 256,
        "back_emf": {"harmonics": [[1, 5e3, 0.0]]},
    }
    with pytest.raises(ValueError, match="back_emf: the table reaches 5000 V·s/rad"):
        motor_from_spec(spec)
    spec["back_emf"]["harmonics"] = [[1, 50.0, 0.0]]
    assert motor_from_spec(spec).K.max() == pytest.approx(50.0, rel=1e-3)
