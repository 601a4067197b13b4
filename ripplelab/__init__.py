"""The ``ripplelab`` command line: glue between ``sim`` (science) and ``server`` (web)."""
