"""``ripplelab study NAME [--json]``: the chapter 4 studies."""

from __future__ import annotations

import json


def register(sub) -> None:
    from ripplelab.sim.studies import STUDIES

    p = sub.add_parser(
        "study",
        help="reproduce a table or figure of chapter 4",
        description="Reproduce a study of chapter 4 of the thesis and print its table.",
    )
    p.add_argument("name", choices=sorted(STUDIES), help="the study")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(handler=run)


def run(args) -> int:
    from ripplelab.sim.studies import run_study

    res = run_study(args.name)
    print(json.dumps(res.to_dict()) if args.json else res.to_text())
    return 0
