"""The compiled loop's disk cache follows every source it is made of: numba keys a
cached function on its own file only, so an edited helper (another module of the
kernel, or the Gray code) must drop the loop's cached code."""

from __future__ import annotations

import ripplelab.sim.rig.kernel as kernel


def test_an_edited_helper_drops_the_cached_loop_and_an_unchanged_tree_keeps_it(
    tmp_path, monkeypatch
):
    helper, loop = tmp_path / "phase.py", tmp_path / "lanes.py"
    helper.write_text("x = 1\n")
    loop.write_text("y = 2\n")
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    monkeypatch.setattr(kernel, "_HERE", tmp_path)
    monkeypatch.setattr(kernel, "_SOURCES", (helper, loop))

    def cached():
        f = cache / "lanes._run_lanes-1.py311.nbi"
        f.write_bytes(b"index")
        return f

    f = cached()
    kernel._drop_stale_cache()  # no digest yet: compiled from unknown sources
    assert not f.exists()
    f = cached()
    kernel._drop_stale_cache()  # same sources: the cache is kept
    assert f.exists()
    helper.write_text("x = 3\n")
    kernel._drop_stale_cache()  # a helper changed: the loop is compiled again
    assert not f.exists()
    other = cache / "noise._seed-16.py311.nbi"  # a function keyed on its own file
    other.write_bytes(b"index")
    helper.write_text("x = 4\n")
    kernel._drop_stale_cache()
    assert other.exists()
