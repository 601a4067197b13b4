"""ripplelab's experiment server: FastAPI, SQLite through SQLModel, a job pool.

Imports flow one way: ``sim`` <- ``server``. Nothing here is imported by ``sim``.
"""

from .. import __version__


def create_app(*args, **kwargs):
    """See :func:`server.main.create_app` (imported lazily: FastAPI is heavy)."""
    from .main import create_app as _create_app

    return _create_app(*args, **kwargs)


__all__ = ["__version__", "create_app"]
