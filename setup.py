"""The package layout of ripplelab; everything else is in pyproject.toml.

The source folders stay where the product's layout puts them (``sim/``, ``server/`` and
``web/`` at the root, beside ``ripplelab/``), and installed they are one import name:
``ripplelab.sim``, ``ripplelab.server`` and the dashboard's pages as the package data
``ripplelab.server.web``. Nothing else is installed at the top level.
"""

from setuptools import find_namespace_packages, find_packages, setup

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
    if folder != "web"
    for sub in ("", *find_packages(folder))
]
WEB = [
    "ripplelab.server.web",
    *(
        f"ripplelab.server.web.{p}"
        for p in find_namespace_packages("web", exclude=["*__pycache__*"])
    ),
]
"""The dashboard's folders, data only: each listed, so that setuptools ships them as
package data (``web/static/js/pages`` is ``ripplelab.server.web.static.js.pages``)."""

setup(
    packages=packages + WEB,
    package_dir=FOLDERS,
    package_data={
        # the dashboard's pages and static files, served by ripplelab.server.webapp
        **{name: ["*.html", "*.js", "*.css", "*.svg"] for name in WEB},
        # the vendored plotly.js bundle's licence and provenance beside it
        "ripplelab.server.web.static.vendor": ["*.js", "*.LICENSE", "README.md"],
        # the Alembic migrations ship with the server (applied at start and by `ripplelab db`)
        "ripplelab.server": ["migrations/script.py.mako"],
    },
)
