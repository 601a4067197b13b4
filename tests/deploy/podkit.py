"""Helpers of the container tests: podman on these machines, the test image, live containers.

There is no Docker engine and no reachable registry here: ``.ci/containers-setup`` installs
podman, runc, podman-compose and debootstrap from Debian's packages and makes a local base
image (a debootstrap of bookworm with python3, cached in ``RIPPLELAB_CACHE``); podman reads
the configuration that works on these hosts from ``CONTAINERS_CONF``.

The tests run everywhere, in CI (``CI=true``) always; a developer may skip them with
``RIPPLELAB_SKIP_CONTAINERS=1``.
"""

from __future__ import annotations

import base64
import hashlib
import json
import os
import re
import shutil
import socket
import subprocess
import sys
import tarfile
import time
import uuid
from collections.abc import Iterable, Iterator
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[2]
API = "/api/v1"
FINAL = ("succeeded", "failed", "cancelled")
CACHE = Path(os.environ.get("RIPPLELAB_CACHE", "/var/cache/ripplelab"))
BASE_IMAGE = os.environ.get("RIPPLELAB_BASE_IMAGE", "localhost/python:3.11-bookworm")
# the image the tests keep between runs (its layers are the build cache)
CACHED_TAG = "localhost/ripplelab:test"
HOST_CA = Path(os.environ.get("RIPPLELAB_BUILD_CA", "/etc/ssl/certs/ca-certificates.crt"))
SKIP_VAR = "RIPPLELAB_SKIP_CONTAINERS"


def skip_reason() -> str | None:
    """Why the container tests are skipped, or None (always None when ``CI=true``)."""
    if os.environ.get("CI") == "true":
        return None
    if os.environ.get(SKIP_VAR) == "1":
        return f"{SKIP_VAR}=1"
    return None


def podman_env(**extra: str) -> dict[str, str]:
    """The environment of podman / podman-compose: no RIPPLELAB_* of the caller's shell."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("RIPPLELAB_")}
    env["CONTAINERS_CONF"] = str(CACHE / "containers.conf")
    env.update(extra)
    return env


def run(
    args: list[str], *, check: bool = True, timeout: float = 600, env: dict | None = None, **kw
) -> subprocess.CompletedProcess:
    """Run a command; on failure raise with its output."""
    p = subprocess.run(
        args,
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env if env is not None else podman_env(),
        **kw,
    )
    if check and p.returncode != 0:
        raise AssertionError(
            f"{' '.join(args[:6])} ... exited {p.returncode}\n"
            f"--- stdout\n{p.stdout[-4000:]}\n--- stderr\n{p.stderr[-4000:]}"
        )
    return p


def podman(*args: str, **kw) -> subprocess.CompletedProcess:
    return run(["podman", *args], **kw)


def setup_machine() -> None:
    """Install podman & co. and make the local base image (idempotent; cached)."""
    run([str(ROOT / ".ci" / "containers-setup")], timeout=1800, env=dict(os.environ))


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def unique(prefix: str) -> str:
    return f"{prefix}-{os.getpid()}-{uuid.uuid4().hex[:8]}"


# ----------------------------------------------------------------------------------------
# Build


def _ders(text: str) -> list[bytes]:
    blocks = re.findall(
        r"-----BEGIN CERTIFICATE-----(.*?)-----END CERTIFICATE-----", text, flags=re.S
    )
    return [base64.b64decode("".join(b.split())) for b in blocks]


def extra_cas(bundle: Path) -> list[bytes]:
    """DER certificates of ``bundle`` that are in no public set (certifi's, and Debian's
    ca-certificates in /usr/share/ca-certificates).

    On these machines those are the CAs of the TLS-intercepting proxy, added to the host in
    /usr/local/share/ca-certificates: the secret the build may use and must not keep. On an
    ordinary machine the list is empty.
    """
    import certifi

    public = set(_ders(Path(certifi.where()).read_text()))
    for crt in Path("/usr/share/ca-certificates").rglob("*.crt"):
        public.update(_ders(crt.read_text(errors="replace")))
    return [d for d in _ders(bundle.read_text()) if d not in public]


def copy_context(dst: Path) -> Path:
    """The checkout's build context (what .dockerignore lets through is decided by podman)."""
    skip = shutil.ignore_patterns(".git", ".venv", "*.egg-info", ".pytest_cache", "node_modules")
    shutil.copytree(ROOT, dst, ignore=skip, symlinks=True)
    return dst


def build_image(context: Path, tag: str, *, secret: Path | None) -> float:
    """``podman build`` of the Dockerfile from the local base; returns the seconds it took."""
    args = [
        "build",
        "--format",
        "docker",  # OCI images drop HEALTHCHECK
        "--layers",
        "--network",
        "host",
        "--build-arg",
        f"BASE={BASE_IMAGE}",
        "-t",
        tag,
        "-t",
        CACHED_TAG,
        "-f",
        str(context / "Dockerfile"),
    ]
    if secret is not None:
        args += ["--secret", f"id=ca,src={secret}"]
    t0 = time.monotonic()
    podman(*args, str(context), timeout=1800)
    return time.monotonic() - t0


def untag_stale_test_images() -> None:
    """Untag ``localhost/ripplelab:t-<pid>-*`` images of test runs whose process is gone."""
    names = podman("images", "--format", "{{.Repository}}:{{.Tag}}").stdout.split()
    for name in names:
        m = re.fullmatch(r"localhost/ripplelab:t-(\d+)-[0-9a-f]{8}", name)
        if m and not Path(f"/proc/{m.group(1)}").exists():
            podman("untag", name, name, check=False)


def image_inspect(tag: str) -> dict:
    return json.loads(podman("image", "inspect", tag).stdout)[0]


def healthcheck_test(tag: str) -> list[str]:
    """The image's HEALTHCHECK command, ``["CMD", ...]`` (podman lists it beside Config)."""
    info = image_inspect(tag)
    hc = info.get("Healthcheck") or info["Config"].get("Healthcheck")
    assert hc, "the image has no HEALTHCHECK (was it built with --format docker?)"
    return hc["Test"]


def image_files(tag: str, workdir: Path) -> Iterator[tuple[str, str, bytes]]:
    """Every file of every layer of the image, and its configuration: (layer, path, content).

    Files that a later layer deletes are still in an earlier one, so the layers are read one
    by one: from podman's overlay storage (each layer's ``diff`` directory) where podman
    uses overlay, else from ``podman save``.
    """
    info = image_inspect(tag)
    yield "", "config", json.dumps(info).encode()
    driver = info.get("GraphDriver") or {}
    if driver.get("Name") == "overlay":
        data = driver["Data"]
        dirs = [data["UpperDir"], *filter(None, data.get("LowerDir", "").split(":"))]
        for d in map(Path, dirs):
            assert d.is_dir(), d
            for p in d.rglob("*"):
                if p.is_file() and not p.is_symlink():
                    yield d.parent.name, str(p.relative_to(d)), p.read_bytes()
        return
    archive = workdir / "image.tar"
    podman("save", "--format", "docker-archive", "-o", str(archive), tag, timeout=900)
    try:
        with tarfile.open(archive) as outer:
            for member in outer:
                if not member.isfile():
                    continue
                f = outer.extractfile(member)
                if member.name.endswith(".tar"):
                    with tarfile.open(fileobj=f, mode="r|*") as layer:
                        for m in layer:
                            if m.isfile():
                                yield member.name, m.name, layer.extractfile(m).read()
                else:
                    yield "", member.name, f.read()
    finally:
        archive.unlink(missing_ok=True)


def find_needles(files: Iterable[tuple[str, str, bytes]], needles: dict[str, bytes]) -> list:
    """(needle name, layer, path) of every file holding one of ``needles``."""
    hits = []
    n = 0
    for layer, path, data in files:
        n += 1
        for name, needle in needles.items():
            if needle in data:  # bytes.find: a C scan, far faster than a regex alternation
                hits.append((name, layer, path))
    assert n > 1000, f"only {n} files read from the image"  # the reading itself works
    return hits


def ca_needles(ders: list[bytes]) -> dict[str, bytes]:
    """Byte strings that betray a certificate, as DER or as PEM: for each, a slice of its DER
    and the same certificate's first base64 line."""
    out = {}
    for der in ders:
        digest = hashlib.sha256(der).hexdigest()[:12]
        out[f"ca {digest} (DER)"] = der[len(der) // 2 : len(der) // 2 + 48]
        out[f"ca {digest} (PEM)"] = base64.b64encode(der)[:64]
    return out


# ----------------------------------------------------------------------------------------
# Containers


class Api:
    """HTTP calls to a published container port."""

    def __init__(self, port: int, token: str | None = None) -> None:
        self.base = f"http://127.0.0.1:{port}"
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        self.http = httpx.Client(base_url=self.base, timeout=30, headers=headers)

    def close(self) -> None:
        self.http.close()

    def wait_healthy(self, timeout: float = 180, logs=None) -> dict:
        deadline = time.monotonic() + timeout
        last: object = None
        while time.monotonic() < deadline:
            try:
                r = self.http.get(f"{API}/health")
                if r.status_code == 200:
                    return r.json()
                last = r.status_code
            except httpx.HTTPError as e:
                last = e
            time.sleep(0.5)
        raise AssertionError(
            f"{self.base} not healthy after {timeout} s ({last!r})\n" + (logs() if logs else "")
        )

    def submit(self, kind: str, params: dict) -> dict:
        r = self.http.post(f"{API}/jobs", json={"kind": kind, "params": params})
        assert r.status_code == 201, r.text
        return r.json()

    def wait_job(self, job_id: int, timeout: float = 300) -> dict:
        deadline = time.monotonic() + timeout
        while True:
            job = self.http.get(f"{API}/jobs/{job_id}").json()
            if job["state"] in FINAL:
                return job
            if time.monotonic() > deadline:
                raise AssertionError(f"job {job_id} still {job['state']} after {timeout} s")
            time.sleep(0.25)

    def artifacts_of(self, job_id: int) -> dict[str, str]:
        """name -> sha256 of the bytes downloaded, checked against the recorded sha256."""
        res = self.http.get(f"{API}/results/{job_id}")
        assert res.status_code == 200, res.text
        out = {}
        for art in res.json()["artifacts"]:
            raw = self.http.get(art["url"]).content
            digest = hashlib.sha256(raw).hexdigest()
            assert digest == art["sha256"], art["name"]
            out[art["name"]] = digest
        return out


def container_logs(name: str) -> str:
    p = podman("logs", name, check=False)
    return p.stdout + p.stderr


# ----------------------------------------------------------------------------------------
# PostgreSQL 15 for compose's `postgres` profile


POSTGRES_CONTEXT = ROOT / "deploy" / "postgres"


def postgres_image() -> str:
    """The local stand-in for postgres:15 (deploy/postgres, Debian's PostgreSQL 15 on the
    local base), built once per content of its directory and kept between runs."""
    digest = hashlib.sha256()
    for p in sorted(POSTGRES_CONTEXT.iterdir()):
        digest.update(p.name.encode() + b"\0" + p.read_bytes())
    tag = f"localhost/postgres:15-{digest.hexdigest()[:12]}"
    if podman("image", "exists", tag, check=False).returncode != 0:
        podman(
            "build",
            "--format",
            "docker",
            "--network",
            "host",
            "--build-arg",
            f"BASE={BASE_IMAGE}",
            "-t",
            tag,
            str(POSTGRES_CONTEXT),
            timeout=1800,
        )
    return tag


def compose_command() -> list[str]:
    """podman-compose >= 1.1 (profiles), from the environment's Python packages (PyPI's;
    Debian bookworm's 1.0.3 has no profiles)."""
    return [sys.executable, "-m", "podman_compose"]
