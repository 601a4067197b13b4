"""Bad input never breaks the server: fuzzing every endpoint with what schemathesis does
not generate.

Classes of input, each of which must give a 4xx with a clear message, write nothing (no
row, no artifact file) and leave the server healthy:

- numbers JSON cannot carry: ``NaN``, ``Infinity``, ``-Infinity``, literals that overflow
  a double (``1e999``) and integers of thousands of digits, anywhere in a body — nested
  motor descriptions and job parameters included;
- text that is not Unicode: lone surrogates escaped in JSON strings (``"\\ud800"``) in
  values and keys, raw bytes that are not UTF-8, in bodies and in the headers the API
  reads;
- sizes beyond the limits, in uploads and bodies: an encoder state far above
  ``RIPPLELAB_MAX_ENCODER_STATES`` in a log or a back-EMF table, a harmonic order in the
  millions — refused before anything of that size is allocated (measured with
  tracemalloc).

The endpoints are walked from ``app.openapi()``, so a new route is fuzzed too.
"""

from __future__ import annotations

import copy
import json
import re
import tracemalloc
from pathlib import Path

import httpx
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from srvkit import API, ThreadedUvicorn, make_settings, wait_job

from ripplelab.server.main import create_app

POISON = [
    "NaN",
    "Infinity",
    "-Infinity",
    "1e999",
    "-1e999",
    "1" * 5000,
    '"\\ud800"',
    '"\\udfff tail"',
    '"x\\ud83d"',
]
"""JSON text of values the server must refuse wherever they sit."""

VALID_BODIES = {
    "/motors": [
        {"preset": "cdu", "encoder_states": 512},
        {
            "name": "m",
            "pole_pairs": 4,
            "encoder_states": 512,
            "back_emf": {
                "harmonics": [{"order": 1, "amplitude": 0.2, "phase_deg": 0}],
                "scale": [1, 1, 1],
            },
            "cogging": {"harmonics": [{"order": 6, "amplitude": 0.1}], "orders": "electrical"},
        },
        {
            "pole_pairs": 2,
            "encoder_states": 256,
            "back_emf": {"trapezoidal": {"k_peak": 0.1, "rise_deg": 30, "n_max": 7}},
        },
    ],
    "/waveforms": [
        {
            "motor": {"preset": "cdu", "encoder_states": 512},
            "method": "tdm",
            "star": True,
            "tau_ref": 2.0,
            "tables": False,
        },
        {
            "motor": {
                "pole_pairs": 2,
                "encoder_states": 256,
                "back_emf": {"sinusoidal": {"k_peak": 0.3}},
            },
            "method": "fdm",
            "tau_ref": 1.0,
            "L": 3,
            "tables": False,
        },
    ],
    "/jobs": [
        {"kind": "selftest", "params": {"n": 2}},
        {
            "kind": "rig",
            "params": {
                "method": "tdm",
                "f_hz": 0.5,
                "tau_ref": 3,
                "motor": {
                    "pole_pairs": 8,
                    "back_emf": {"harmonics": [{"order": 1, "amplitude": 0.13}]},
                },
            },
        },
        {"kind": "sensitivity", "params": {"threshold_pct": 1.0}},
        {"kind": "campaign", "params": {"speeds_hz": [0.5, 1.0], "torques": [1, 3]}},
    ],
    "/figures/motor": [
        {"motor": {"preset": "cdu", "encoder_states": 512}},
        {
            "motor": {
                "pole_pairs": 2,
                "encoder_states": 256,
                "back_emf": {"trapezoidal": {"k_peak": 0.1, "rise_deg": 30, "n_max": 7}},
                "cogging": {"harmonics": [{"order": 6, "amplitude": 0.1}]},
            }
        },
    ],
    "/figures/waveform": [
        {
            "motor": {"preset": "cdu", "encoder_states": 512},
            "method": "tdm",
            "tau_ref": 2.0,
            "overlay": ["SIN", "TDM*"],
        },
    ],
}
"""Valid bodies of the JSON endpoints, into which poison is injected (paths under API)."""


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    data = tmp_path_factory.mktemp("fuzz") / "data"
    app = create_app(make_settings(data, workers=1, max_upload_bytes=400_000))
    with ThreadedUvicorn(app) as server:
        httpx.post(f"{server.url}{API}/motors", json={"preset": "cdu", "encoder_states": 512})
        server.app = app
        server.data = data
        yield server


def _state(live) -> dict:
    """What the server holds: row counts (read from its database) and the files under
    its artifact store."""
    from sqlmodel import Session, func, select

    from ripplelab.server.models import Artifact, Calibration, Job, Motor

    with Session(live.app.state.engine) as session:
        out = {
            t.__name__: session.exec(select(func.count()).select_from(t)).one()
            for t in (Motor, Job, Artifact, Calibration)
        }
    root = live.data / "artifacts"
    out["files"] = sorted(str(p) for p in root.rglob("*") if p.is_file()) if root.exists() else []
    return out


def _healthy(live) -> None:
    r = httpx.get(f"{live.url}{API}/health", timeout=10)
    assert r.status_code == 200 and r.json()["status"] == "ok"


def _refused(r: httpx.Response, *, what: str) -> dict:
    """A 4xx whose body is JSON with a message."""
    assert 400 <= r.status_code < 500, (what, r.status_code, r.text[:300])
    body = r.json()
    assert body.get("detail"), (what, body)
    return body


def _json_operations(app) -> list[str]:
    """Every POST path of the schema that takes a JSON body (relative to API)."""
    out = []
    for path, ops in app.openapi()["paths"].items():
        for method, op in ops.items():
            if method == "post" and "application/json" in op.get("requestBody", {}).get(
                "content", {}
            ):
                out.append(path.removeprefix(API))
    return out


def test_every_json_endpoint_has_bodies_to_fuzz(live):
    """The fuzzing below covers every JSON endpoint of the schema."""
    assert sorted(_json_operations(live.app)) == sorted(VALID_BODIES)


# ----------------------------------------------------------------------------------------
# Poison injected into valid bodies, anywhere


def _leaves(doc, path=()):
    """Paths of every value (leaves and containers) of a JSON document."""
    yield path
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from _leaves(v, (*path, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from _leaves(v, (*path, i))


MARK = "__POISON__"


def _inject(doc, path, *, as_key: bool):
    """``doc`` with the value at ``path`` replaced by the marker (or the marker as a new
    key of the object there)."""
    doc = copy.deepcopy(doc)
    if not path:
        return {MARK: 1} if as_key else MARK
    parent = doc
    for p in path[:-1]:
        parent = parent[p]
    if as_key and isinstance(parent, dict):
        parent[MARK] = 1
    else:
        parent[path[-1]] = MARK
    return doc


def _body_text(doc, poison: str) -> bytes:
    """The document's JSON text with the marker (a value or a key) replaced by poison."""
    return json.dumps(doc).replace(json.dumps(MARK), poison).encode()


_CASES = [
    (path, i, leaf)
    for path, bodies in VALID_BODIES.items()
    for i, body in enumerate(bodies)
    for leaf in list(_leaves(body))
]


@settings(
    max_examples=30,
    deadline=None,
    suppress_health_check=list(HealthCheck),
    derandomize=True,
)
@given(
    case=st.sampled_from(_CASES),
    poison=st.sampled_from(POISON),
    as_key=st.booleans(),
)
def test_poison_anywhere_in_a_json_body_is_a_4xx_that_writes_nothing(live, case, poison, as_key):
    """NaN, infinities, overflowing literals, huge integers and lone surrogates, injected
    at any depth of a valid body (motor descriptions, job parameters, keys), are refused
    with a 4xx naming where they sit; no row or file is written; the server stays up."""
    path, i, leaf = case
    if as_key and not poison.startswith('"'):
        as_key = False  # a key is a string: only the text poisons fit there
    doc = _inject(VALID_BODIES[path][i], leaf, as_key=as_key)
    body = _body_text(doc, poison)
    before = _state(live)
    r = httpx.post(
        f"{live.url}{API}{path}",
        content=body,
        headers={"content-type": "application/json"},
        timeout=60,
    )
    err = _refused(r, what=(path, leaf, poison))
    if r.status_code == 422 and isinstance(err["detail"], list):
        locs = [e["loc"] for e in err["detail"]]
        if not as_key:  # the error names the poisoned field
            want = ["body", *leaf]
            assert any(loc[: len(want)] == want for loc in locs), (want, locs)
    assert _state(live) == before
    _healthy(live)


@settings(max_examples=15, deadline=None, suppress_health_check=list(HealthCheck))
@given(
    doc=st.recursive(
        st.none()
        | st.booleans()
        | st.integers()
        | st.floats(allow_nan=True, allow_infinity=True)
        | st.text(max_size=8),
        lambda inner: (
            st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4)
        ),
        max_leaves=20,
    ),
    path=st.sampled_from(sorted(VALID_BODIES)),
    surrogate=st.booleans(),
)
def test_generated_bodies_never_give_a_server_error(live, doc, path, surrogate):
    """Arbitrary JSON documents (with NaN and infinities as Python writes them, and lone
    surrogates) on every JSON endpoint: never a 5xx, and anything not finite or not
    Unicode is refused."""
    text = json.dumps(doc)  # writes NaN / Infinity for non-finite floats
    if surrogate:
        text = text.replace('"', '"\\ud800', 1) if '"' in text else '"\\ud800"'
    r = httpx.post(
        f"{live.url}{API}{path}",
        content=text.encode(),
        headers={"content-type": "application/json"},
        timeout=60,
    )
    assert r.status_code < 500, (path, text[:200], r.text[:300])
    r.json()
    if re.search(r"\bNaN\b|\bInfinity\b|\\ud800", text):
        assert 400 <= r.status_code < 500, (path, text[:200])
    _healthy(live)


def test_raw_bytes_that_are_not_utf8_are_refused_on_every_json_endpoint(live):
    """A body of bytes that are not UTF-8 (a surrogate's UTF-8 bytes, 0xff) under any
    content type is a 4xx, never a 500 from echoing it back."""
    raw = b'{"kind": "selftest", "params": {"n": 1}, "x": "\xff\xed\xa0\x80"}'
    for path in VALID_BODIES:
        for ctype in ("application/json", "text/plain", "application/octet-stream", None):
            headers = {} if ctype is None else {"content-type": ctype}
            r = httpx.post(f"{live.url}{API}{path}", content=raw, headers=headers)
            _refused(r, what=(path, ctype))
    _healthy(live)


def test_deep_nesting_is_a_422_not_a_recursion_error(live):
    for depth in (100, 100_000):
        body = '{"kind": "selftest", "params": ' + "[" * depth + "]" * depth + "}"
        r = httpx.post(
            f"{live.url}{API}/jobs", content=body, headers={"content-type": "application/json"}
        )
        assert r.status_code == 422 and "deeper" in r.text, r.text[:200]
    _healthy(live)


# ----------------------------------------------------------------------------------------
# Query, path and header parameters


QUERY_POISON = ["nan", "1e999", "9" * 400, "%ED%A0%80", "\\ud800", "-inf", "%00", ""]


def _get_operations(app) -> list[tuple[str, list[dict]]]:
    out = []
    for path, ops in app.openapi()["paths"].items():
        if "get" in ops and not path.endswith("/events"):
            out.append((path, ops["get"].get("parameters", [])))
    return out


def test_poison_in_every_query_and_path_parameter_is_never_a_server_error(live):
    """Every GET of the schema with each parameter (query or path) set to a value that
    is not finite, too large or not Unicode: a 2xx (an ignored or empty filter) or a
    4xx, with a JSON body."""
    n = 0
    for path, params in _get_operations(live.app):
        names = [(p["name"], p["in"]) for p in params if p["in"] in ("query", "path")]
        base = re.sub(r"\{[^}]+\}", "1", path)
        for j, (name, where) in enumerate(names):
            # two poison values a parameter, every value over the parameters
            for v in (QUERY_POISON[j % 8], QUERY_POISON[(j + 3) % 8]):
                if where == "path":
                    url = path.replace("{" + name + "}", v or "x")
                    url = re.sub(r"\{[^}]+\}", "1", url)
                else:
                    url = f"{base}?{name}={v}"
                r = httpx.get(f"{live.url}{url}", timeout=30)
                assert r.status_code < 500, (url, r.status_code, r.text[:300])
                if r.headers.get("content-type", "").startswith("application/json"):
                    r.json()
                n += 1
    assert n > 60
    _healthy(live)


@pytest.mark.parametrize(
    "value",
    [b"\xed\xa0\x80", b"\xff\xfe", b"key\x01", "k\u00e9y".encode("latin-1")],
)
def test_a_header_the_api_reads_that_is_not_utf8_text_is_a_400(live, value):
    before = _state(live)
    for header in (b"Idempotency-Key", b"Authorization", b"If-None-Match"):
        r = httpx.post(
            f"{live.url}{API}/jobs",
            json={"kind": "selftest", "params": {"n": 1}},
            headers=[(header, value)],
        )
        body = _refused(r, what=header)
        assert header.decode().lower() in body["detail"].lower()
    assert _state(live) == before
    _healthy(live)


def test_escaped_surrogate_text_in_a_header_is_plain_text(live):
    """``\\ud800`` written in a header is six ASCII characters, not a surrogate: a valid
    idempotency key."""
    r = httpx.post(
        f"{live.url}{API}/jobs",
        json={"kind": "selftest", "params": {"n": 1}},
        headers={"Idempotency-Key": "\\ud800"},
    )
    assert r.status_code == 201, r.text
    assert r.json()["idempotency_key"] == "\\ud800"
    with httpx.Client(base_url=live.url) as c:  # done before the next test counts files
        assert wait_job(c, r.json()["id"], timeout=120)["state"] == "succeeded"


# ----------------------------------------------------------------------------------------
# Sizes: refused before allocating


def _log_csv(states, extra: str = "") -> bytes:
    rows = ["run,encoder,i_a,i_b,i_c,torque"] + [f"1,{s},1,0,0,0.1" for s in states]
    return ("\n".join(rows) + "\n" + extra).encode()


def _emf_csv(states) -> bytes:
    rows = ["encoder,k_a,k_b,k_c"] + [f"{s},0.1,0,0" for s in states]
    return ("\n".join(rows) + "\n").encode()


@pytest.mark.parametrize("top", ["5000000", "1000000000000", "1e300", "70000"])
def test_an_encoder_state_far_above_the_limit_is_a_400_without_allocating(live, top):
    """A log or back-EMF table with one state far above RIPPLELAB_MAX_ENCODER_STATES
    (65536 here): 400 naming the limit, nothing stored, and no table of that size is
    ever allocated (peak traced allocation far below the 200 MB a 5-million-state table
    takes)."""
    log = _log_csv([*range(64), top])
    emf = _emf_csv([*range(64), top])
    before = _state(live)
    tracemalloc.start()
    try:
        r1 = httpx.post(
            f"{live.url}{API}/calibrations",
            files={"log": ("log.csv", log, "text/csv"), "emf": ("emf.csv", _emf_csv(range(64)))},
        )
        r2 = httpx.post(
            f"{live.url}{API}/calibrations",
            files={"log": ("log.csv", _log_csv(range(64))), "emf": ("emf.csv", emf)},
        )
        r3 = httpx.post(
            f"{live.url}{API}/motors/upload",
            files={"emf": ("emf.csv", emf, "text/csv")},
            data={"pole_pairs": "1"},
        )
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    for r in (r1, r2, r3):
        _refused(r, what=top)
    assert "65536" in r1.json()["detail"] and "65536" in r2.json()["detail"], r1.text
    assert peak < 20e6, f"peak traced allocation {peak / 1e6:.1f} MB"
    assert _state(live) == before
    _healthy(live)


def test_a_log_whose_runs_are_shorter_than_its_encoder_is_refused_before_sizing(live):
    """A log claiming 65536 states in each of 900 runs with a few rows: refused from the
    row count, before 900 x 65536 x 3 doubles (1.4 GB) would be allocated."""
    rows = [f"{k},{s},1,0,0,0.1" for k in range(900) for s in (0, 65535)]
    log = ("run,encoder,i_a,i_b,i_c,torque\n" + "\n".join(rows) + "\n").encode()
    tracemalloc.start()
    try:
        r = httpx.post(
            f"{live.url}{API}/calibrations",
            files={"log": ("log.csv", log), "emf": ("emf.csv", _emf_csv(range(64)))},
        )
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert r.status_code == 400 and "shorter than a revolution" in r.text, r.text[:300]
    assert peak < 50e6, f"peak traced allocation {peak / 1e6:.1f} MB"


@pytest.mark.parametrize(
    "body",
    [
        {"pole_pairs": 8, "back_emf": {"harmonics": [{"order": 3_000_000, "amplitude": 0.1}]}},
        {
            "pole_pairs": 8,
            "back_emf": {"harmonics": [{"order": 1, "amplitude": 0.1}]},
            "cogging": {"harmonics": [{"order": 10**12, "amplitude": 0.1}]},
        },
        {"pole_pairs": 8, "encoder_states": 10**9, "back_emf": {"sinusoidal": {"k_peak": 1}}},
        {"preset": "cdu", "encoder_states": 10**8},
        {
            "pole_pairs": 8,
            "back_emf": {"harmonics": [{"order": 1, "amplitude": 0.1}] * 1000},
        },
    ],
)
def test_sizes_in_motor_descriptions_are_refused_before_building(live, body):
    """A harmonic order in the millions, an encoder of a billion states, a thousand
    harmonics: 422 from the description's limits, nothing built or stored,
    also inside a waveform request and a job's parameters."""
    before = _state(live)
    tracemalloc.start()
    try:
        rs = [
            httpx.post(f"{live.url}{API}/motors", json=body, timeout=60),
            httpx.post(
                f"{live.url}{API}/waveforms",
                json={"motor": body, "method": "sin", "tau_ref": 1.0, "tables": False},
                timeout=60,
            ),
            httpx.post(
                f"{live.url}{API}/jobs",
                json={
                    "kind": "rig",
                    "params": {"method": "tdm", "f_hz": 0.5, "tau_ref": 1, "motor": body},
                },
                timeout=60,
            ),
        ]
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    for r in rs:
        assert r.status_code == 422, (r.status_code, r.text[:300])
    assert peak < 100e6, f"peak traced allocation {peak / 1e6:.1f} MB"
    assert _state(live) == before
    _healthy(live)


def test_the_sim_limits_refuse_huge_orders_and_states_without_allocating(tmp_path: Path):
    """The same limits in ``sim`` (motor files on the command line, logs read by
    ``ripplelab calibrate``)."""
    from ripplelab.sim.ptd.logs import read_emf, read_log
    from ripplelab.sim.spec import motor_from_spec

    (tmp_path / "log.csv").write_bytes(_log_csv([*range(8), "1000000000000"]))
    (tmp_path / "emf.csv").write_bytes(_emf_csv([*range(8), "1000000000000"]))
    tracemalloc.start()
    try:
        for call, needle in (
            (lambda: read_log(tmp_path / "log.csv"), "beyond the largest encoder"),
            (lambda: read_emf(tmp_path / "emf.csv"), "beyond the largest encoder"),
            (
                lambda: motor_from_spec(
                    {"pole_pairs": 8, "back_emf": {"harmonics": [[3_000_000, 0.1]]}}
                ),
                "encoder's limit",
            ),
            (
                lambda: motor_from_spec(
                    {"pole_pairs": 8, "encoder_states": 10**9, "back_emf": {"harmonics": [[1, 1]]}}
                ),
                "encoder_states",
            ),
        ):
            with pytest.raises(ValueError, match=needle):
                call()
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 20e6
