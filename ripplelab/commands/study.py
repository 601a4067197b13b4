"""``ripplelab study NAME [--json]``: the chapter 4 studies."""

from __future__ import annotations

import json

from . import LazyChoices

ORDER = 30
"""Place in the list of ``ripplelab --help`` (``ripplelab.cli``)."""


def _studies() -> list[str]:
    from ripplelab.sim.studies import STUDIES

    return sorted(STUDIES)


def register(sub) -> None:
    p = sub.add_parser(
        "study",
        help="reproduce a table or figure of chapter 4",
        description="Reproduce a study of chapter 4 of the thesis and print its table.",
    )
    name = p.add_argument("name", help="the study")
    name.choices = LazyChoices(_studies)  # after add_argument, which would list them at once
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(handler=run)


def run(args) -> int:
    from ripplelab.sim.studies import run_study

    res = run_study(args.name)
    print(json.dumps(res.to_dict()) if args.json else res.to_text())
    return 0
