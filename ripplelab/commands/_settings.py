"""The server's settings for ``serve`` and ``db``: the options given on the command line
over the environment, a refused value named by its option or environment variable."""

from __future__ import annotations

from typing import Any


def load_settings(**given: tuple[str, Any]):
    """``ripplelab.server.config.Settings`` with ``field=(option, value)`` overrides (a value
    of None is not given); ValueError naming the option, or the environment variable when
    the value came from there, of each refused value."""
    from pydantic import ValidationError

    from ripplelab.server.config import Settings

    options = {field: option for field, (option, value) in given.items() if value is not None}
    try:
        return Settings(
            **{field: value for field, (_, value) in given.items() if value is not None}
        )
    except ValidationError as e:
        raise ValueError(settings_message(e, options)) from None


def settings_message(error, options: dict[str, str]) -> str:
    """One line for a ``Settings`` ValidationError: ``NAME: reason (got VALUE)`` per error."""
    parts = []
    for err in error.errors():
        field = str(err["loc"][0]) if err.get("loc") else ""
        name = options.get(field) or _env_name(field)
        msg = str(err.get("msg", "invalid")).removeprefix("Value error, ")
        got = f" (got {err['input']!r})" if field and "input" in err else ""
        parts.append(f"{name}: {msg}{got}" if name else msg)
    return "; ".join(parts)


def _env_name(field: str) -> str:
    """The environment variable a ``Settings`` field is read from ('' for none)."""
    from ripplelab.server.config import ENV_PREFIX, Settings

    info = Settings.model_fields.get(field)
    if info is None:
        return ""
    alias = info.validation_alias
    for choice in getattr(alias, "choices", ()):
        if isinstance(choice, str) and choice.startswith(ENV_PREFIX):
            return choice
    return f"{ENV_PREFIX}{field.upper()}"
