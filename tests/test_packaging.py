"""The distribution adds one import name to a user's environment: ``ripplelab``.

The source folders ``sim/``, ``server/`` and ``web/`` install as ``ripplelab.sim``,
``ripplelab.server`` and the package data ``ripplelab.server.web``; a user's own
``sim.py`` or ``server/`` beside a notebook is never shadowed by ours, nor ours by it.
"""

from __future__ import annotations

import importlib.metadata
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """The wheel ``pip wheel .`` builds from this tree (without its dependencies)."""
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps"]
        + ["--wheel-dir", str(out), str(ROOT)],
        check=True,
        capture_output=True,
    )
    (path,) = out.glob("ripplelab-*.whl")
    return path


def test_the_wheel_holds_one_top_level_name_with_the_pages_and_migrations(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    tops = {n.split("/")[0] for n in names}
    assert {t for t in tops if not t.endswith(".dist-info")} == {"ripplelab"}
    for f in (
        "ripplelab/sim/rig/__init__.py",
        "ripplelab/server/main.py",
        "ripplelab/figures/__init__.py",
        "ripplelab/server/web/index.html",
        "ripplelab/server/web/static/favicon.svg",
        "ripplelab/server/web/static/css/app.css",
        "ripplelab/server/web/static/vendor/plotly-cartesian.min.js",
        "ripplelab/server/web/static/vendor/plotly-cartesian.LICENSE",
        "ripplelab/server/web/static/vendor/README.md",
        "ripplelab/server/migrations/script.py.mako",
    ):
        assert f in names, f
    js = {n for n in names if n.startswith("ripplelab/server/web/static/js/")}
    assert {
        f"ripplelab/server/web/{p.relative_to(ROOT / 'web')}"
        for p in (ROOT / "web" / "static" / "js").rglob("*.js")
    } == js
    meta = next(n for n in names if n.endswith(".dist-info/METADATA"))
    version = importlib.import_module("ripplelab").__version__
    assert f"Version: {version}" in zipfile.ZipFile(wheel).read(meta).decode()


def test_the_installed_distribution_provides_only_ripplelab():
    """This environment's install (editable under ``make``): one top-level name."""
    tops = importlib.metadata.packages_distributions()
    assert sorted(k for k, v in tops.items() if "ripplelab" in v) == ["ripplelab"]


@pytest.mark.parametrize("name", ["sim", "server", "web"])
def test_the_bare_folder_names_do_not_import(name, tmp_path):
    """Outside the source tree, ``import sim`` finds nothing of ours."""
    r = subprocess.run(
        [sys.executable, "-c", f"import {name}"], cwd=tmp_path, capture_output=True, text=True
    )
    assert r.returncode != 0 and "ModuleNotFoundError" in r.stderr


def test_the_dashboard_is_served_from_the_package_data():
    from ripplelab.server.webapp import WEB_DIR

    assert (WEB_DIR / "index.html").is_file() and (WEB_DIR / "static" / "favicon.svg").is_file()
    assert WEB_DIR.parent.name == "server" or WEB_DIR.samefile(ROOT / "web")  # wheel, editable
