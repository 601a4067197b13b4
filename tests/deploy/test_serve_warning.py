"""``ripplelab serve`` warns when it listens beyond loopback without an API token.

Without ``RIPPLELAB_TOKEN`` every mutating route is open, which is safe only when nothing
but this machine can reach the port.
"""

from __future__ import annotations

import pytest

from ripplelab.commands.serve import is_loopback, token_warning


@pytest.mark.parametrize("host", ["127.0.0.1", "127.0.0.53", "localhost", "LOCALHOST", "::1",
                                  "[::1]"])  # fmt: skip
def test_loopback_addresses_need_no_token(host):
    assert is_loopback(host)
    assert token_warning(host, None) is None


@pytest.mark.parametrize("host", ["0.0.0.0", "::", "192.168.1.20", "10.0.0.1", "lab-server",
                                  "fe80::1", ""])  # fmt: skip
def test_any_other_address_without_a_token_is_warned_about(host):
    assert not is_loopback(host)
    warning = token_warning(host, None)
    assert warning is not None and "RIPPLELAB_TOKEN" in warning and host in warning
    assert token_warning(host, "") is not None  # an empty token is no token
    assert token_warning(host, "s3cret") is None


def test_serve_prints_the_warning_on_stderr(monkeypatch, capsys, tmp_path):
    """The command itself prints it before starting uvicorn (uvicorn is replaced here)."""
    import uvicorn

    from ripplelab.cli import main

    started = {}
    monkeypatch.setattr(uvicorn, "run", lambda app, **kw: started.update(kw))
    for k in ("RIPPLELAB_TOKEN", "RIPPLELAB_HOST"):
        monkeypatch.delenv(k, raising=False)
    monkeypatch.chdir(tmp_path)  # no .env of the checkout
    assert main(["serve", "--host", "0.0.0.0", "--data", str(tmp_path / "d")]) == 0
    assert started["host"] == "0.0.0.0"
    assert "listening on 0.0.0.0 without RIPPLELAB_TOKEN" in capsys.readouterr().err
    monkeypatch.setenv("RIPPLELAB_TOKEN", "s3cret")
    assert main(["serve", "--host", "0.0.0.0", "--data", str(tmp_path / "d")]) == 0
    assert "RIPPLELAB_TOKEN" not in capsys.readouterr().err
