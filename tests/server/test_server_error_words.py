"""Field errors a client can act on: what was wrong with the request, in its own terms."""

from __future__ import annotations

from srvkit import API

EMF = "encoder,k_a,k_b,k_c\n0,1,2,3\n"


def _only_error(r) -> dict:
    assert r.status_code == 422, r.text
    (err,) = {e["msg"]: e for e in r.json()["detail"]}.values()
    return err


def test_a_json_body_sent_as_a_form_says_to_send_json(client):
    r = client.post(
        f"{API}/jobs",
        content='{"kind": "selftest"}',
        headers={"content-type": "application/x-www-form-urlencoded"},
    )
    err = _only_error(r)
    assert "Content-Type: application/json" in err["msg"]
    assert "application/x-www-form-urlencoded" in err["msg"]


def test_a_body_with_no_content_type_says_so(client):
    err = _only_error(client.post(f"{API}/motors", content='{"preset": "cdu"}'))
    assert "no content type" in err["msg"]


def test_a_json_array_keeps_the_validation_message(client):
    """Sent as JSON, the body's own fault is reported, not the content type."""
    r = client.post(f"{API}/jobs", json=[1, 2])
    assert r.status_code == 422
    assert all("Content-Type" not in e["msg"] for e in r.json()["detail"])


def test_a_file_sent_as_a_form_field_is_named_and_not_echoed(client):
    r = client.post(f"{API}/motors/upload", data={"emf": EMF, "pole_pairs": "8"})
    assert r.status_code == 400  # the upload routes refuse it first (one_part_each)
    assert "-F emf=@" in r.json()["detail"]
    assert "k_a" not in r.text  # the file's content is not sent back


def test_a_file_field_validation_error_is_explained_without_the_file():
    """The app-wide handler's fallback for any route with a file field: pydantic's
    "Expected UploadFile" in words, the file's text not echoed."""
    from ripplelab.server.errors import _explained

    (err,) = _explained(
        [
            {
                "type": "value_error",
                "loc": ("body", "log"),
                "msg": "Value error, Expected UploadFile, received: <class 'str'>",
                "input": "run,encoder,...",
            }
        ],
        "multipart/form-data; boundary=x",
    )
    assert "-F log=@" in err["msg"] and "input" not in err


def test_messages_do_not_start_with_pydantics_prefix(client):
    r = client.post(f"{API}/jobs", json={"kind": "campaign", "params": {"speeds_hz": [1, 1]}})
    assert r.status_code == 422
    assert r.json()["detail"]
    assert not any(e["msg"].startswith("Value error, ") for e in r.json()["detail"])
