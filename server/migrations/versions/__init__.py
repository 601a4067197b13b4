"""Alembic revisions of the store, oldest first (0001 = ripplelab 0.1.0)."""
