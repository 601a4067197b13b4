"""Figure builders: pure functions of results (the documents and arrays the API returns)
that give plotly figures and tables, one module per page subject.

- :mod:`.motor` — back EMF and cogging of a motor's tables, and their spectra.
- :mod:`.explorer` — a waveform's currents and torque (figs 4.1, 4.2, 4.6), metrics.
- :mod:`.studies` — chapter 4's tables and figures with the thesis's numbers.
- :mod:`.run` — a rig run against encoder position (figs 7.8, 7.9).
- :mod:`.campaign` — the chapter 7 campaign (figs 7.23–7.27, C.2–C.11, Tables 7.1, 7.2)
  and the tolerance study's distributions.
- :mod:`.calibration` — alpha, beta, epsilon, the cogging estimate, H1 (figs 7.17–7.22).
- :mod:`.sensitivity` — the ripple against calibration errors (figs 7.28–7.31, C.1).
- :mod:`.compare` — several jobs or calibrations overlaid, metrics side by side.

Every builder returns a :class:`FigureSet`; the API serves ``FigureSet.to_dict()`` and the
CLI's ``--plot FILE.html`` writes :func:`write_html` of the same set.
"""

from ._common import Chart, FigureSet, Table, figure_dict, to_html, values, write_html

__all__ = ["Chart", "FigureSet", "Table", "figure_dict", "to_html", "values", "write_html"]
