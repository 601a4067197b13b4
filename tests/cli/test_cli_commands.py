"""The commands of ``ripplelab``: found as the modules of ``ripplelab.commands``, listed by
their ORDER, built without heavy imports; what ``serve`` prints when it starts."""

from __future__ import annotations

import json
import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest

import ripplelab.commands
from ripplelab.cli import build_parser, command_modules, main

ROOT = Path(__file__).resolve().parents[2]


def test_serve_prints_the_dashboards_address_first(monkeypatch, capsys, tmp_path):
    """The line ``serve`` prints when it starts leads with the dashboard (the pages at /),
    then the API docs; uvicorn is replaced here."""
    import uvicorn

    started = {}
    monkeypatch.setattr(uvicorn, "run", lambda app, **kw: started.update(kw))
    for k in ("RIPPLELAB_TOKEN", "RIPPLELAB_HOST", "RIPPLELAB_PORT"):
        monkeypatch.delenv(k, raising=False)
    monkeypatch.chdir(tmp_path)  # no .env of the checkout
    assert main(["serve", "--port", "8123", "--data", str(tmp_path / "d")]) == 0
    assert started["port"] == 8123
    line = capsys.readouterr().out.strip()
    assert line.startswith("ripplelab serve: dashboard http://127.0.0.1:8123/ "), line
    assert line.index("http://127.0.0.1:8123/ ") < line.index("http://127.0.0.1:8123/docs")


def test_the_addresses_of_an_ipv6_host_are_bracketed():
    from ripplelab.commands.serve import urls

    assert urls("::1", 8000) == ("http://[::1]:8000/", "http://[::1]:8000/docs")
    assert urls("0.0.0.0", 80) == ("http://0.0.0.0:80/", "http://0.0.0.0:80/docs")


def _listed(parser) -> list[str]:
    (sub,) = [a for a in parser._actions if a.dest == "command"]
    return list(sub.choices)


def test_the_commands_are_the_public_modules_of_ripplelab_commands_in_their_order():
    """Every module of ripplelab.commands without a leading underscore is a command with
    register(); the helpers (_plot, _units, ...) are not; --help lists them by ORDER."""
    public = {m.name for m in pkgutil.iter_modules(ripplelab.commands.__path__)}
    helpers = {n for n in public if n.startswith("_")}
    assert {"_plot", "_units"} <= helpers
    found = command_modules()
    assert {m.rsplit(".", 1)[1] for m in found} == public - helpers
    orders = [sys.modules[m].ORDER for m in found]
    assert orders == sorted(orders)
    assert _listed(build_parser())[:4] == ["waveform", "motor", "study", "rig"]
    assert _listed(build_parser())[-2:] == ["serve", "db"]


def test_a_new_command_is_its_module_alone(monkeypatch, tmp_path, capsys):
    """A module dropped into ripplelab.commands is a command: listed (after the ordered ones
    when it has no ORDER), parsed and run."""
    (tmp_path / "hello.py").write_text(
        "def register(sub):\n"
        "    p = sub.add_parser('hello', help='say hello')\n"
        "    p.add_argument('--name', default='rig')\n"
        "    p.set_defaults(handler=lambda a: print(f'hello {a.name}'))\n"
    )
    (tmp_path / "_helper.py").write_text("raise ImportError('a helper is not imported')\n")
    monkeypatch.setattr(
        ripplelab.commands, "__path__", [*ripplelab.commands.__path__, str(tmp_path)]
    )
    monkeypatch.delitem(sys.modules, "ripplelab.commands.hello", raising=False)
    assert _listed(build_parser())[-1] == "hello"
    assert main(["hello", "--name", "motor"]) == 0
    assert capsys.readouterr().out == "hello motor\n"
    sys.modules.pop("ripplelab.commands.hello", None)


def test_the_help_imports_no_numerical_or_web_library():
    """``ripplelab --help`` and each command's parser are built without numpy, scipy,
    numba, FastAPI or ripplelab.sim (the handlers import them)."""
    code = (
        "import sys, json; from ripplelab.cli import build_parser; build_parser().format_help(); "
        "print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] in "
        "('numpy', 'scipy', 'numba', 'fastapi', 'pydantic') or m.startswith('ripplelab.sim'))))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True
    ).stdout
    assert json.loads(out) == []


@pytest.mark.parametrize(
    ("argv", "listed"),
    [
        (["study", "--help"], "table-4.2"),
        (["export", "--help"], "ax8000-startup"),
    ],
)
def test_choices_loaded_when_asked_for_are_listed_in_the_help(capsys, argv, listed):
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 0 and listed in capsys.readouterr().out
