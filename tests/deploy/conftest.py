"""Fixtures of the container tests: the machine set up, one image built per session.

The image is built from a copy of the checkout into which the fixture plants decoys: a
``.env`` with an API token, a pip configuration, a data directory and a certificate file.
``.dockerignore`` must keep all of them out of the image; the layer scan looks for them.
"""

from __future__ import annotations

import secrets
import shutil
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import podkit
import pytest


@dataclass
class BuiltImage:
    tag: str
    context: Path
    build_s: float
    decoys: dict[str, bytes]  # name -> bytes that must not be in any layer
    secret: Path | None  # the CA bundle handed to the build as a secret


@pytest.fixture(scope="session")
def machine() -> None:
    reason = podkit.skip_reason()
    if reason:
        pytest.skip(f"container tests skipped ({reason})")
    t0 = time.monotonic()
    podkit.setup_machine()
    print(f"\ncontainers-setup: {time.monotonic() - t0:.1f} s")


@pytest.fixture(scope="session")
def image(machine, tmp_path_factory) -> Iterator[BuiltImage]:
    work = tmp_path_factory.mktemp("image")
    context = podkit.copy_context(work / "context")
    token = "rl-decoy-" + secrets.token_hex(16)
    (context / ".env").write_text(f"RIPPLELAB_TOKEN={token}\n")
    (context / "server" / ".env").write_text(f"RIPPLELAB_TOKEN={token}\n")
    (context / "pip.conf").write_text(f"[global]\nindex-url = https://{token}@pypi.invalid/\n")
    (context / "ripplelab-data").mkdir(exist_ok=True)
    (context / "ripplelab-data" / "ripplelab.sqlite").write_text(token)
    (context / "proxy-ca.crt").write_text(token)
    secret = podkit.HOST_CA if podkit.HOST_CA.is_file() else None
    if secret is not None and not podkit.extra_cas(secret):
        secret = None  # nothing beyond the public CAs: the build needs no secret
    podkit.untag_stale_test_images()
    tag = f"localhost/ripplelab:{podkit.unique('t')}"
    build_s = podkit.build_image(context, tag, secret=secret)
    print(f"\npodman build: {build_s:.1f} s")
    decoys = {"decoy token": token.encode()}
    if secret is not None:
        decoys |= podkit.ca_needles(podkit.extra_cas(secret))
    try:
        yield BuiltImage(tag=tag, context=context, build_s=build_s, decoys=decoys, secret=secret)
    finally:
        # the run's own tag goes; CACHED_TAG keeps the layers for the next run's build
        podkit.podman("untag", tag, tag, check=False)
        shutil.rmtree(work, ignore_errors=True)
