"""The job-kind registry: one module per kind, every built-in kind registered."""

from __future__ import annotations

import importlib
import pkgutil

import pytest

from ripplelab.server.jobs import kinds
from ripplelab.server.webapp import PAGES, WEB_DIR, navigation, site_js
from ripplelab.sim import ptd as sim_ptd


def _kind_modules() -> list[str]:
    """The modules of the kinds package that declare a kind (``KIND``)."""
    names = []
    for info in pkgutil.iter_modules(kinds.__path__):
        module = importlib.import_module(f"{kinds.__name__}.{info.name}")
        if hasattr(module, "KIND"):
            names.append(module.__name__)
    return names


def test_every_kind_module_is_registered_once_and_the_registry_is_the_list():
    modules = _kind_modules()
    assert len(modules) == len(kinds.BUILTIN) >= 8
    assert list(kinds.KINDS) == [k.name for k in kinds.BUILTIN]
    for k in kinds.BUILTIN:
        module = importlib.import_module(f"ripplelab.server.jobs.kinds.{k.name}")
        assert module.KIND is k and k.run.__module__ == module.__name__


def test_each_kind_declares_figures_compare_and_page_that_exist():
    """What a kind names (its figures and compare functions, its page) is really there:
    the functions import and are callable, the page is a file of the dashboard."""
    for k in kinds.BUILTIN:
        for attr in ("figures", "compare"):
            ref = getattr(k, attr)
            if ref is not None:
                assert callable(k.resolve(attr)), f"{k.name}.{attr} = {ref!r}"
        if k.page is not None:
            assert (WEB_DIR / f"{k.page.name}.html").is_file(), k.page
            assert k.page.name in PAGES
        assert k.replay in (None, "run", "runs")


def test_navigation_and_result_pages_follow_the_registry():
    nav = dict(navigation())
    for p in kinds.result_pages():
        assert nav[p.name] == p.title
    site = site_js()
    for k in kinds.BUILTIN:
        if k.page is not None:
            assert f'"{k.name}": "{k.page.name}"' in site  # RESULT_PAGE


def test_a_renamed_sim_function_fails_the_import_loudly(monkeypatch):
    """No probe hides a missing function: the kind's module does not import."""
    module = importlib.import_module("ripplelab.server.jobs.kinds.calibration")
    saved = dict(vars(module))
    monkeypatch.delattr(sim_ptd, "calibrate_log")
    try:
        with pytest.raises(ImportError, match="calibrate_log"):
            importlib.reload(module)
    finally:
        vars(module).clear()
        vars(module).update(saved)


def test_a_worker_loads_no_plotly():
    """The kinds name their figures functions instead of importing them: a worker process
    (the kinds and the worker's entry point) imports neither plotly nor the server's app."""
    import subprocess
    import sys

    code = (
        "import sys, ripplelab.server.jobs.worker, ripplelab.server.jobs.kinds; "
        "print(sorted(m for m in ('plotly', 'fastapi', 'ripplelab.server.main') "
        "if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout
