"""ripplelab: smooth-torque control of PMAC motors (Heins 2008) as one package.

- :mod:`ripplelab.sim`: the science (motor, methods, simulated rig, PTD, campaigns);
  numpy, scipy and numba only.
- :mod:`ripplelab.server`: the experiment server (FastAPI, SQLModel, the job pool).
- :mod:`ripplelab.cli`: the ``ripplelab`` command line.

Imports flow one way: ``sim`` <- ``server``; nothing in ``sim`` imports the others.
"""

__version__ = "0.1.0"
"""The distribution's version, written here once (pyproject.toml reads it)."""
