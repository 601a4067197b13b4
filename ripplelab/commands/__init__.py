"""The ``ripplelab`` subcommands, one module each, each with ``register(subparsers)``."""


def plain(doc: str | None) -> str:
    """A module docstring as plain help text, without reStructuredText double backquotes."""
    return (doc or "").replace("``", "").strip()
