"""Motor files (JSON) and measured tables (CSV): round trips and clear errors."""

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from ripplelab.sim.motor import cdu_motor, trapezoidal
from ripplelab.sim.spec import (
    load_motor,
    motor_from_spec,
    read_cogging_csv,
    read_emf_csv,
    write_cogging_csv,
    write_emf_csv,
)


def test_csv_round_trip_and_resampling(tmp_path):
    m = cdu_motor(n_enc=1024)
    (tmp_path / "emf.csv").write_text(write_emf_csv(m.K))
    (tmp_path / "cog.csv").write_text(write_cogging_csv(m.tau_cog))
    assert_allclose(read_emf_csv(tmp_path / "emf.csv"), m.K, rtol=1e-9, atol=1e-12)
    spec = {
        "pole_pairs": 8,
        "encoder_states": 4096,
        "back_emf": {"table": "emf.csv"},
        "cogging": {"table": "cog.csv"},
    }
    (tmp_path / "m.json").write_text(json.dumps(spec))
    hi = load_motor(tmp_path / "m.json")
    assert hi.n_enc == 4096
    assert_allclose(hi.K, cdu_motor(n_enc=4096).K, atol=1e-9)  # band-limited tables resample
    assert_allclose(hi.tau_cog, cdu_motor(n_enc=4096).tau_cog, atol=1e-9)


def test_rows_in_any_order_are_placed_by_encoder_state():
    K = trapezoidal(P=2, n_enc=256).K
    lines = write_emf_csv(K).splitlines()
    text = "\n".join([lines[0]] + lines[1:][::-1])
    assert_allclose(read_emf_csv(text), K, atol=1e-9)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("encoder,k_a,k_b\n0,1,2\n", "missing column"),
        ("encoder,k_a,k_b,k_c\n" + "".join(f"{i},1,nan,1\n" for i in range(8)), "NaN"),
        ("encoder,k_a,k_b,k_c\n" + "".join(f"{i},1,x,1\n" for i in range(8)), "not a number"),
        (
            "encoder,k_a,k_b,k_c\n" + "".join(f"{i},1,1,1\n" for i in (0, 1, 2, 2, 4, 5, 6, 7)),
            "exactly once",
        ),
        ("encoder,k_a,k_b,k_c\n0,1,1,1\n1,1,1,1\n", "at least 8"),
        ("encoder,k_a,k_b,k_c\n", "no data"),
        (b"\x00\x01\x02garbage", "binary"),
        (b"\xff\xfe\xfa", "UTF-8"),
    ],
)
def test_bad_tables_give_clear_errors(text, message):
    with pytest.raises(ValueError, match=message):
        read_emf_csv(text)


def test_cogging_csv_columns():
    with pytest.raises(ValueError, match="tau_cog"):
        read_cogging_csv("encoder,torque\n0,1\n")


def test_harmonic_spec_and_errors_name_the_field():
    spec = {
        "pole_pairs": 8,
        "back_emf": {"harmonics": [{"order": 1, "amplitude": 0.13}], "scale": [1, 0.98, 1]},
        "cogging": {"harmonics": [[48, 0.4, 0]], "orders": "mechanical"},
    }
    m = motor_from_spec(spec)
    assert m.n_enc == 4096 and m.K[:, 1].max() == pytest.approx(0.98 * 0.13, rel=1e-4)
    assert np.max(np.abs(m.tau_cog)) == pytest.approx(0.4, rel=1e-3)
    for bad, field in (
        ({**spec, "pole_pairs": 0}, "pole_pairs"),
        ({**spec, "pole_pairs": "8"}, "pole_pairs"),
        ({**spec, "encoder_states": 4000, "pole_pairs": 3}, "encoder_states"),
        ({**spec, "back_emf": {"harmonics": [{"amplitude": 1}]}}, "order"),
        ({**spec, "back_emf": {"harmonics": [[1, 1]], "scale": [1, 1]}}, "scale"),
        ({**spec, "back_emf": {}}, "back_emf"),
        ({**spec, "cogging": {"harmonics": [[6, 0.1]], "orders": "x"}}, "orders"),
        ({"preset": "nope"}, "preset"),
    ):
        with pytest.raises(ValueError, match=field):
            motor_from_spec(bad)


def test_presets_and_missing_files(tmp_path):
    assert motor_from_spec({"preset": "cdu"}).name == "cdu"
    with pytest.raises(ValueError, match="not found"):
        load_motor(tmp_path / "none.json")
    (tmp_path / "bad.json").write_text("{")
    with pytest.raises(ValueError, match="JSON"):
        load_motor(tmp_path / "bad.json")


@pytest.mark.parametrize(
    ("spec", "field"),
    [
        ({"preset": ["cdu"]}, "preset"),
        ({"pole_pairs": 1e400, "back_emf": {"harmonics": [[1, 1]]}}, "pole_pairs"),
        ({"pole_pairs": 8, "back_emf": {"table": None}}, "table"),
        (
            {"pole_pairs": 8, "encoder_states": 10**12, "back_emf": {"harmonics": [[1, 1]]}},
            "encoder_states",
        ),
        (
            {"pole_pairs": 8, "back_emf": {"trapezoidal": {"k_peak": 0.1, "n_max": 10**6}}},
            "n_max",
        ),
        ({"pole_pairs": 8, "back_emf": {"harmonics": [[1, "0.1"]]}}, "amplitude"),
        ({"pole_pairs": 8, "back_emf": {"harmonics": 5}}, "list of harmonics"),
        (
            {
                "pole_pairs": 8,
                "back_emf": {"harmonics": [{"order": 1, "amplitude": 1, "phase": 3}]},
            },
            "unknown key",
        ),
        (
            {"pole_pairs": 8, "encoder_state": 4096, "back_emf": {"harmonics": [[1, 1]]}},
            "unknown key",
        ),
        ({"pole_pairs": 8, "back_emf": {"harmonics": [[1, 1]], "scale": ["a", "b", "c"]}}, "scale"),
        ({"pole_pairs": 8, "back_emf": {"table": "emf.csv", "scale": [1, 1, 1]}}, "scale"),
    ],
)
def test_malformed_specs_are_value_errors_naming_the_field(spec, field):
    with pytest.raises(ValueError, match=field):
        motor_from_spec(spec)


# ----------------------------------------------------------------------------------------
# Unknown and missing keys, at every level of a description

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

VALID_SPECS = [
    {
        "name": "ten-pole",
        "pole_pairs": 5,
        "encoder_states": 4000,
        "back_emf": {
            "harmonics": [
                {"order": 1, "amplitude": 0.1, "phase_deg": 0},
                {"order": 5, "amplitude": 0.004, "phase_deg": 180},
            ],
            "scale": [1, 0.99, 1.01],
            "shift_deg": [0, 0.5, -0.5],
        },
        "cogging": {
            "harmonics": [{"order": 6, "amplitude": 0.05, "phase_deg": 10}],
            "orders": "electrical",
        },
    },
    {
        "pole_pairs": 4,
        "encoder_states": 1024,
        "back_emf": {
            "trapezoidal": {"k_peak": 0.2, "rise_deg": 40, "n_max": 13},
            "scale": [1, 1, 1],
        },
        "cogging": {"harmonics": [{"order": 24, "amplitude": 0.02}], "orders": "mechanical"},
    },
    {"pole_pairs": 2, "encoder_states": 512, "back_emf": {"sinusoidal": {"k_peak": 0.3}}},
    {"preset": "cdu", "name": "thesis motor", "encoder_states": 512},
]


def _key_paths(d, path=()):
    """Every (path to an object, key) of a description."""
    if isinstance(d, dict):
        for k, v in d.items():
            yield path, k
            yield from _key_paths(v, (*path, k))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            yield from _key_paths(v, (*path, i))


def _renamed(spec, path, key, new):
    import copy

    out = copy.deepcopy(spec)
    obj = out
    for p in path:
        obj = obj[p]
    obj[new] = obj.pop(key)
    return out


def _known_at(spec, path):
    """The keys that are valid in the object at ``path`` (so a rename into one is no typo)."""
    from ripplelab.sim import spec as S

    if not path:
        return set(S.PRESET_KEYS) | set(S.TOP_KEYS)
    known = {
        "back_emf": S.EMF_KEYS,
        "trapezoidal": S.TRAPEZOID_KEYS,
        "sinusoidal": S.SINUSOID_KEYS,
        "cogging": S.COG_KEYS,
    }
    last = path[-1]
    return set(S.HARMONIC_KEYS) if isinstance(last, int) else set(known[last])


def test_every_valid_description_builds():
    for spec in VALID_SPECS:
        m = motor_from_spec(spec)
        assert m.n_enc == spec["encoder_states"]


def test_the_trapezoid_peak_misspelt_is_an_error_naming_it():
    """The documented trap: ``kpeak`` must not fall back to a default peak."""
    spec = {"pole_pairs": 8, "back_emf": {"trapezoidal": {"kpeak": 0.2, "rise_deg": 40}}}
    with pytest.raises(ValueError, match="'kpeak'"):
        motor_from_spec(spec)
    with pytest.raises(ValueError, match="k_peak"):
        motor_from_spec({"pole_pairs": 8, "back_emf": {"trapezoidal": {"rise_deg": 40}}})


@pytest.mark.parametrize(
    ("spec", "needle"),
    [
        ({"back_emf": {"sinusoidal": {"k_peak": 0.1}}}, "pole_pairs"),
        ({"pole_pairs": 8}, "back_emf"),
        ({"pole_pairs": 8, "back_emf": {"harmonics": [{"order": 1}]}}, "amplitude"),
        ({"pole_pairs": 8, "back_emf": {"sinusoidal": {}}}, "k_peak"),
        (
            {"pole_pairs": 8, "back_emf": {"sinusoidal": {"k_peak": 1}, "harmonics": [[1, 1]]}},
            "exactly one",
        ),
        ({"pole_pairs": 8, "back_emf": {"sinusoidal": {"k_peak": 1}}, "cogging": {}}, "exactly"),
        ({"preset": "cdu", "pole_pairs": 8}, "'pole_pairs'"),
        ({"pole_pairs": 8, "back_emf": {"sinusoidal": {"k_peak": 1e400}}}, "finite"),
        ({"pole_pairs": 8, "back_emf": {"sinusoidal": {"k_peak": 10**400}}}, "too large"),
        ({"pole_pairs": 8, "name": 5, "back_emf": {"sinusoidal": {"k_peak": 1}}}, "name"),
    ],
)
def test_missing_required_keys_and_mixed_shapes_are_errors(spec, needle):
    with pytest.raises(ValueError, match=needle):
        motor_from_spec(spec)


_PATHS = [(i, path, key) for i, s in enumerate(VALID_SPECS) for path, key in _key_paths(s)]


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    which=st.sampled_from(_PATHS),
    edit=st.sampled_from(["drop", "insert", "swap", "case", "replace"]),
    pos=st.integers(min_value=0, max_value=30),
    char=st.sampled_from(list("abcdeiklmnoprst_-0 ")),
)
def test_any_key_misspelt_anywhere_is_an_error_naming_it(which, edit, pos, char):
    """Any key of a valid description, misspelt, makes the description an error that
    names the misspelt key: no default ever takes the place of a key the user meant."""
    i, path, key = which
    spec = VALID_SPECS[i]
    j = pos % (len(key) + 1)
    if edit == "drop":
        new = key[: min(j, len(key) - 1)] + key[min(j, len(key) - 1) + 1 :]
    elif edit == "insert":
        new = key[:j] + char + key[j:]
    elif edit == "swap" and len(key) > 1:
        j = min(j, len(key) - 2)
        new = key[:j] + key[j + 1] + key[j] + key[j + 2 :]
    elif edit == "case":
        new = key.upper() if key != key.upper() else key.lower() + "x"
    else:
        j = min(j, len(key) - 1)
        new = key[:j] + char + key[j + 1 :]
    if new in _known_at(spec, path) or not new:
        return  # not a misspelling: another valid key (or nothing)
    bad = _renamed(spec, path, key, new)
    with pytest.raises(ValueError) as e:
        motor_from_spec(bad)
    assert repr(new) in str(e.value), (path, key, new, str(e.value))
