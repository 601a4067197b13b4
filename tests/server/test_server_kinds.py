"""The job-kind registry: one module per kind, every built-in kind registered."""

from __future__ import annotations

import importlib

import pytest

from ripplelab.sim import ptd as sim_ptd
from ripplelab.server.jobs import kinds


def test_every_builtin_kind_is_registered_from_its_own_module():
    names = [k.name for k in kinds.BUILTIN]
    assert names == [
        "selftest",
        "study",
        "rig",
        "calibration",
        "sensitivity",
        "campaign",
        "tolerance",
        "production",
    ]
    assert list(kinds.KINDS) == names
    for k in kinds.BUILTIN:
        module = importlib.import_module(f"ripplelab.server.jobs.kinds.{k.name}")
        assert module.KIND is k and k.run.__module__ == module.__name__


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
