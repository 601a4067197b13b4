"""Alembic migrations of the store (both backends): ``env.py`` and ``versions/``.

Applied by :func:`server.db.upgrade` at server start and by ``ripplelab db upgrade``.
"""
