"""The README and docs/ hold together: their links resolve and their commands exist.

- Every relative link (``[text](target)``, ``![alt](image)``, ``<img src=...>``) in
  README.md and docs/*.md points at a file of the repository, and every ``#anchor`` at
  a heading of the file it names (GitHub's heading slugs).
- Every command shown in a fenced code block of the README that starts with
  ``ripplelab`` names a sub-command listed by ``ripplelab --help`` (and a second-level
  one, ``ripplelab rig run``, listed by ``ripplelab rig --help``), and every ``--option``
  on the line appears in that sub-command's own ``--help``.
"""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from ripplelab.cli import main

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = sorted((ROOT / "docs").glob("*.md"))
PAGES = [README, *DOCS]

_FENCE = re.compile(r"^(```|~~~)")
_MD_LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
_REF_DEF = re.compile(r"^\s{0,3}\[[^\]]+\]:\s*<?(\S+?)>?(?:\s+\"[^\"]*\")?\s*$", re.M)
_HTML_SRC = re.compile(r"<(?:img|a|source)\b[^>]*?\b(?:src|href)\s*=\s*\"([^\"]+)\"", re.I)
_INLINE_CODE = re.compile(r"`+[^`]*`+")
_HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$")


def _prose(text: str, *, inline_code: bool = False) -> str:
    """The text outside fenced code blocks, and outside inline code spans unless kept."""
    out, fenced = [], False
    for line in text.splitlines():
        if _FENCE.match(line.lstrip()):
            fenced = not fenced
            out.append("")
            continue
        out.append("" if fenced else line if inline_code else _INLINE_CODE.sub("", line))
    return "\n".join(out)


def code_blocks(text: str) -> list[str]:
    """The lines of every fenced code block, in order."""
    lines, fenced = [], False
    for line in text.splitlines():
        if _FENCE.match(line.lstrip()):
            fenced = not fenced
            continue
        if fenced:
            lines.append(line)
    return lines


def slug(heading: str) -> str:
    """GitHub's anchor for a heading: lower case, punctuation dropped, spaces to '-'."""
    h = re.sub(r"<[^>]+>", "", heading)
    h = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", h)  # a link's text only
    h = h.replace("`", "").strip().lower()
    h = re.sub(r"[^\w\- ]", "", h, flags=re.UNICODE)
    return h.replace(" ", "-")


def anchors(path: Path) -> set[str]:
    """The anchors GitHub gives the headings of a Markdown file (duplicates get -1, -2...)."""
    seen: dict[str, int] = {}
    out = set()
    for line in _prose(path.read_text(encoding="utf-8"), inline_code=True).splitlines():
        m = _HEADING.match(line)
        if not m:
            continue
        s = slug(m.group(2))
        n = seen.get(s, 0)
        seen[s] = n + 1
        out.add(s if n == 0 else f"{s}-{n}")
    return out


def links(path: Path) -> list[str]:
    """Every link target in the prose of a Markdown file."""
    text = _prose(path.read_text(encoding="utf-8"))
    found = _MD_LINK.findall(text) + _REF_DEF.findall(text) + _HTML_SRC.findall(text)
    return found


def broken_links(path: Path, root: Path = ROOT) -> list[str]:
    """The relative links of ``path`` that do not resolve, each with the reason."""
    bad = []
    for target in links(path):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I):  # http:, https:, mailto:
            continue
        file_part, _, anchor = target.partition("#")
        dest = path if not file_part else (path.parent / file_part).resolve()
        if not dest.exists():
            bad.append(f"{target}: no file {dest}")
            continue
        try:
            dest.relative_to(root)
        except ValueError:
            bad.append(f"{target}: outside the repository")
            continue
        if anchor:
            if dest.suffix != ".md":
                bad.append(f"{target}: anchor into a file that is not Markdown")
            elif anchor not in anchors(dest):
                bad.append(f"{target}: no heading #{anchor} in {dest.name}")
    return bad


def test_docs_folder_has_the_reference_pages():
    """The README's links lead to these pages; each is there and not empty."""
    for name in ("validation", "motor-files", "rig", "calibration", "server", "benchmarks"):
        page = ROOT / "docs" / f"{name}.md"
        assert page.exists(), f"docs/{name}.md is missing"
        assert len(page.read_text(encoding="utf-8").splitlines()) > 20


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_resolves(page):
    """A link to a file or heading that is not there is a dead end for the reader."""
    assert links(page), f"{page.name} links to nothing"
    assert broken_links(page) == []


def test_the_link_checker_finds_a_dead_link(tmp_path):
    """The checker itself: a missing file and a missing anchor are reported, a good one not."""
    (tmp_path / "b.md").write_text("# Part one\n\n## Part `two`: more\n")
    a = tmp_path / "a.md"
    a.write_text(
        "[ok](b.md) [ok](b.md#part-one) [ok](b.md#part-two-more) [web](https://x.org/y)\n"
        "[gone](c.md) [no anchor](b.md#part-three) ![img](img/none.png)\n"
        "`[in code](d.md)`\n```\n[in a block](e.md)\n```\n"
    )
    bad = broken_links(a, root=tmp_path)
    assert len(bad) == 3, bad
    assert any("c.md" in b for b in bad) and any("part-three" in b for b in bad)
    assert any("none.png" in b for b in bad)


def help_text(args: list[str], capsys) -> str:
    """What ``ripplelab ARGS --help`` prints."""
    with pytest.raises(SystemExit) as e:
        main([*args, "--help"])
    assert e.value.code == 0
    return capsys.readouterr().out


def subcommands(text: str) -> set[str]:
    """The sub-command names listed under 'positional arguments' of an argparse help."""
    names, inside = set(), False
    for line in text.splitlines():
        if line.startswith("positional arguments"):
            inside = True
            continue
        if inside and line and not line.startswith(" "):
            break
        m = re.match(r"^    (\S+)", line) if inside else None
        if m and not m.group(1).isupper():  # the metavar line (COMMAND, EXPERIMENT)
            names.add(m.group(1))
    return names


def commands_in(text: str) -> list[list[str]]:
    """The ``ripplelab ...`` command lines of a Markdown text's code blocks, split into words."""
    cmds = []
    for raw in code_blocks(text):
        line = raw.strip().removeprefix("$ ").strip()
        line = re.sub(r"^(\./)?\.venv/bin/", "", line)
        if not line.startswith("ripplelab ") and line != "ripplelab":
            continue
        line = line.split(" #", 1)[0].split(" | ", 1)[0].split(" > ", 1)[0].rstrip(" \\")
        cmds.append(shlex.split(line))
    return cmds


def command_problems(commands: list[list[str]], capsys) -> list[str]:
    """What in each command ``ripplelab --help`` (and the sub-command's help) does not offer."""
    top = subcommands(help_text([], capsys))
    nested = {name: subcommands(help_text([name], capsys)) for name in top}
    problems = []
    for words in commands:
        shown = " ".join(words)
        if len(words) < 2:
            problems.append(f"`{shown}`: no sub-command")
            continue
        sub = words[1]
        if sub not in top:
            problems.append(f"`{shown}`: `{sub}` is not a command of `ripplelab --help`")
            continue
        path = [sub]
        if nested[sub]:
            choices = [w for w in words[2:] if not w.startswith("-")]
            if not choices or choices[0] not in nested[sub]:
                problems.append(f"`{shown}`: not a sub-command listed by `ripplelab {sub} --help`")
                continue
            path.append(choices[0])
        text = help_text(path, capsys)
        usage = text.split("\n\n", 1)[0]
        for before, group in re.findall(r"(\S+)\s+\{([^{}]+)\}", usage):
            if before.lstrip("[").startswith("-") and not before.endswith("]"):
                continue  # an option's choices ([--full-scale {a,b}]), not a positional's
            values = group.split(",")
            given = [w for w in words[len(path) + 1 :] if not w.startswith("-")]
            if not given or given[0] not in values:
                problems.append(f"`{shown}`: `ripplelab {' '.join(path)}` takes one of {values}")
        options = set(re.findall(r"--[A-Za-z][\w-]*", text))
        for w in words[2:]:
            opt = w.split("=", 1)[0]
            if opt.startswith("--") and opt not in options:
                problems.append(f"`{shown}`: `ripplelab {' '.join(path)}` has no option {opt}")
    return problems


def test_readme_shows_commands():
    """The tour shows the command line; the check below would be empty without it."""
    first = {c[1] for c in commands_in(README.read_text(encoding="utf-8")) if len(c) > 1}
    assert {"waveform", "rig", "campaign", "calibrate", "export", "serve"} <= first


def test_every_readme_command_exists_in_the_help(capsys):
    """Each README command's sub-command and options are what ``ripplelab --help`` offers."""
    top = subcommands(help_text([], capsys))
    assert {"waveform", "study", "rig", "campaign", "calibrate", "export", "serve"} <= top
    assert command_problems(commands_in(README.read_text(encoding="utf-8")), capsys) == []


def test_the_command_checker_finds_what_the_help_lacks(capsys):
    """The checker itself: an unknown command, sub-command, choice and option are reported."""
    text = (
        "```sh\n"
        "$ ripplelab rig run --method tdm --speed-hz 1 --torque 3   # fine\n"
        "ripplelab study table-4.2 --json\n"
        "ripplelab simulate --fast\n"
        "ripplelab rig spin --seed 1\n"
        "ripplelab study table-9.9\n"
        "ripplelab campaign --revs 2 --turbo\n"
        "```\n"
        "`ripplelab inline --is-not-checked`\n"
    )
    cmds = commands_in(text)
    assert len(cmds) == 6
    problems = command_problems(cmds, capsys)
    assert len(problems) == 4, problems
    for bad in ("simulate", "spin", "table-9.9", "--turbo"):
        assert any(bad in p for p in problems), (bad, problems)


def _python_blocks(page: Path) -> list[str]:
    """The ``python`` fenced code blocks of a page."""
    return re.findall(r"^```python\n(.*?)^```", page.read_text(), re.M | re.S)


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_python_example_imports_names_that_exist(page):
    """The Python examples import through ``ripplelab.`` and every name they import is
    there (a moved or renamed function fails here, not in a reader's notebook)."""
    import ast
    import importlib

    for block in _python_blocks(page):
        for node in ast.walk(ast.parse(block)):
            if isinstance(node, ast.ImportFrom) and node.module:
                assert node.module.split(".")[0] == "ripplelab", node.module
                module = importlib.import_module(node.module)
                for alias in node.names:
                    assert hasattr(module, alias.name), f"{node.module}.{alias.name}"


def test_the_readme_python_example_runs():
    """The README's example runs as shown: TDM* is flat on the ideal motor and ripples
    by a few % of full scale on the simulated rig."""
    (block,) = _python_blocks(README)
    env: dict = {}
    exec(compile(block.replace("print(", "_shown = ("), "README", "exec"), env)
    ideal, rig = env["_shown"]
    assert ideal < 1e-9 and 0.5 < rig < 10


_HISTORY = re.compile(
    r"this session|last session|previous machine|previous preset|earlier reading|"
    r"the day before|(was|were) reworked|than before|flat-kernel",
    re.I,
)


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_the_pages_describe_the_software_as_it_is(page):
    """No page tells how the software came to be (the git history does): no "previous
    machine", "than before", "were reworked", nor a tag the repository does not have."""
    hits = [
        f"{n}: {line.strip()}"
        for n, line in enumerate(page.read_text().splitlines(), 1)
        if _HISTORY.search(line)
    ]
    assert not hits, "\n".join(hits)


def test_the_server_page_lists_every_registered_kind_in_each_kind_table():
    """docs/server.md's tables of job kinds (what each does; what each needs on disk) name
    exactly the registered kinds: a kind added to the registry is documented there."""
    from ripplelab.server.jobs.kinds import BUILTIN

    text = (ROOT / "docs" / "server.md").read_text()
    names = {k.name for k in BUILTIN}
    tables, current = [], []
    for line in text.splitlines() + [""]:
        m = re.match(r"^\| `([a-z_-]+)` \|", line)
        if m:
            current.append(m.group(1))
        elif current:
            tables.append(current)
            current = []
    kind_tables = [set(t) for t in tables if set(t) & names and len(t) >= 3]
    assert len(kind_tables) >= 2
    for t in kind_tables:
        assert t == names
