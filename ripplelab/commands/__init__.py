"""The ``ripplelab`` subcommands, one module each, each with ``register(subparsers)``.

A module whose name starts with an underscore is a helper of the commands, not a command.
A command module may set ``ORDER``, an int: ``ripplelab --help`` lists the commands by it
(a module without one after those with one), then by name (see ``ripplelab.cli``).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Sequence


def plain(doc: str | None) -> str:
    """A module docstring as plain help text, without reStructuredText double backquotes."""
    return (doc or "").replace("``", "").strip()


class LazyChoices(Sequence):
    """An argparse ``choices`` list computed on first use.

    ``load`` is called (once) only when the command's options are parsed, its help is
    printed or a wrong value is reported, so that building the parser imports nothing
    heavy: ``ripplelab --help`` stays fast. An argument without a metavar gets them after
    ``add_argument`` (``action.choices = LazyChoices(...)``), which formats its choices.
    """

    def __init__(self, load: Callable[[], Iterable[str]]) -> None:
        self._load = load
        self._items: tuple[str, ...] | None = None

    @property
    def items(self) -> tuple[str, ...]:
        if self._items is None:
            self._items = tuple(self._load())
        return self._items

    def __getitem__(self, k):
        return self.items[k]

    def __len__(self) -> int:
        return len(self.items)

    def __iter__(self) -> Iterator[str]:
        return iter(self.items)

    def __contains__(self, value: object) -> bool:
        return value in self.items


def as_options(e: ValueError, owner: str, options: dict[str, str]) -> ValueError:
    """A settings object's refusal with its fields named as the command's options
    (``CampaignSettings.speeds_hz`` -> ``--speeds``)."""
    message = str(e)
    for field, option in options.items():
        message = message.replace(f"{owner}.{field}", option)
    return ValueError(message)
