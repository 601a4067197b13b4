"""Figure builders: pure functions of results (the documents and arrays the API returns)
that give plotly figures and tables, one module per page subject. Below both the server
and the CLI: neither the builders nor their adapters know a request, a row or a file.

- :mod:`.motor` — back EMF and cogging of a motor's tables, and their spectra.
- :mod:`.explorer` — a waveform's currents and torque (figs 4.1, 4.2, 4.6), metrics.
- :mod:`.studies` — chapter 4's tables and figures with the thesis's numbers.
- :mod:`.run` — a rig run against encoder position (figs 7.8, 7.9).
- :mod:`.campaign` — the chapter 7 campaign (figs 7.23–7.25, C.2–C.11, Table 7.1), with
  :mod:`.campaign_currents` (fig. 7.26, 7.27, Table 7.2) and :mod:`.cogging` (figs 7.21,
  7.22, shared with the calibration).
- :mod:`.tolerance` — the tolerance study's distributions (§7.4.1).
- :mod:`.calibration` — alpha, beta, epsilon, the cogging estimate, H1 (figs 7.17–7.22);
  :mod:`.calibration_arrays` the arrays a calibration stores for them.
- :mod:`.sensitivity` — the ripple against calibration errors (figs 7.28–7.31, C.1).
- :mod:`.production` — the production line's before and after (§8.2.2).
- :mod:`.peers` — the drives' own calibrations beside PTD (``sim.peers``).
- :mod:`.online` — on-line PTD with an observer (``sim.online``, §9.1.3).
- :mod:`.compare` — several jobs or calibrations overlaid, metrics side by side.

Every builder returns a :class:`FigureSet`; the API serves ``FigureSet.to_dict()`` and the
CLI's ``--plot FILE.html`` writes :func:`write_html` of the same set. A stored job reaches
them through its kind's adapter, ``job_figures(job)`` (and ``compare_item(job)``) in the
kind's module, which reads the job as a :class:`.stored.StoredJob`.

The package imports plotly only when a builder is used (the names below are loaded on
first access): a job worker that imports :mod:`.calibration_arrays` stays without it.
"""

import importlib

_LAZY = {
    **dict.fromkeys(("Chart", "FigureSet", "Table", "figure_dict", "values"), "._common"),
    **dict.fromkeys(("to_html", "write_html"), ".html"),
}
"""Each public name and the module that defines it."""


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["Chart", "FigureSet", "Table", "figure_dict", "to_html", "values", "write_html"]
