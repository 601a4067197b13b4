"""The package layout of ripplelab; everything else is in pyproject.toml.

The source folders stay where the product's layout puts them (``sim/``, ``server/`` and
``web/`` at the root, beside ``ripplelab/``), and installed they are one import name:
``ripplelab.sim``, ``ripplelab.server`` and the dashboard's pages as the package data
``ripplelab.server.web``. Nothing else is installed at the top level.
"""

from setuptools import find_packages, setup

FOLDERS = {
    "ripplelab": "ripplelab",
    "ripplelab.sim": "sim",
    "ripplelab.server": "server",
    "ripplelab.server.web": "web",
}
"""Import name -> source folder of each root package (its subpackages follow it)."""

packages = [
    f"{name}.{sub}" if sub else name
    for name, folder in FOLDERS.items()
    for sub in ("", *find_packages(folder))
]

setup(
    packages=packages,
    package_dir=FOLDERS,
    package_data={
        # the dashboard's pages and static files, served by ripplelab.server.webapp
        "ripplelab.server.web": ["*.html", "static/*", "static/**/*"],
        # the Alembic migrations ship with the server (applied at start and by `ripplelab db`)
        "ripplelab.server": ["migrations/script.py.mako"],
    },
)
