"""Property-based tests from the OpenAPI schema (schemathesis) against a live uvicorn.

Every operation gets generated valid and invalid requests; the checks are that nothing
is a server error, the token is enforced where the schema says so, every status code,
content type and response body conforms to the schema, and invalid data is rejected.
Schema-valid requests may still be refused for physics reasons (a motor whose harmonics
are above the encoder's limit, a job kind's own parameters), so "positive data
acceptance" is not checked.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import httpx
import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.specs.openapi import checks
from srvkit import API, ThreadedUvicorn, make_settings

from ripplelab.server.main import create_app

TOKEN = "schema-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}

# The schema of the app, read without starting it (no lifespan, nothing on disk).
_schema_app = create_app(make_settings(Path(tempfile.gettempdir()) / "ripplelab-schema-unused"))
schema = schemathesis.openapi.from_dict(_schema_app.openapi()).exclude(path_regex=r".*/events$")


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    data = tmp_path_factory.mktemp("schema") / "data"
    app = create_app(make_settings(data, workers=2, max_upload_bytes=200_000, token=TOKEN))
    with ThreadedUvicorn(app) as server:
        for path, body in (
            ("motors", {"preset": "cdu", "encoder_states": 512}),
            ("jobs", {"kind": "selftest", "params": {"n": 3}}),
        ):
            httpx.post(f"{server.url}{API}/{path}", json=body, headers=AUTH).raise_for_status()
        yield server


@schema.parametrize()
@settings(
    max_examples=20,
    deadline=None,
    suppress_health_check=list(HealthCheck),
    derandomize=True,
)
def test_api_conforms_to_its_schema(case, live):
    case.call_and_validate(
        base_url=live.url,
        headers=AUTH,
        excluded_checks=[checks.positive_data_acceptance],
        timeout=30,
    )
