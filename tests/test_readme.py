"""Every code block of README.md runs as written.

- ```python blocks are executed, in order, each in a fresh namespace;
- the error example (a ``$ cpsim ...`` line followed by its output) is run through the real
  CLI and must print exactly that line, with exit code 2;
- each line of a ```sh block is a command of this project: ``make`` targets must exist in the
  Makefile, and ``cpsim`` lines must parse with the real argument parser, name shipped
  scenarios or existing files, and the cheap ones (``cpsim list``) are run. (Running them all
  would take tens of minutes and ``make test`` would run this test again.)
"""

from __future__ import annotations

import os
import re
import shlex
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import pytest  # noqa: E402

from cpsim.cli import build_parser, main  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
#: Commands cheap enough to run for real.
RUN_FOR_REAL = ("cpsim list",)


def _blocks() -> list[tuple[str, str, int]]:
    """(language, text, line number) of each fenced block."""
    out, lang, buf, start = [], None, [], 0
    for i, line in enumerate(README.read_text().splitlines(), 1):
        m = re.match(r"^```(\w*)\s*$", line)
        if m and lang is None:
            lang, buf, start = m.group(1), [], i
        elif m and lang is not None:
            out.append((lang, "\n".join(buf), start))
            lang = None
        elif lang is not None:
            buf.append(line)
    assert lang is None, "an unclosed code block in README.md"
    return out


BLOCKS = _blocks()


def _ids(kind: str) -> list:
    return [pytest.param(text, id=f"line{n}") for lang, text, n in BLOCKS if lang == kind]


def test_readme_has_the_blocks_this_test_knows():
    assert {lang for lang, _, _ in BLOCKS} <= {"python", "sh", ""}
    assert _ids("python") and _ids("sh")


@pytest.mark.parametrize("code", _ids("python"))
def test_python_block_runs(code, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    ns: dict = {"__name__": "__readme__"}
    exec(compile(code, str(README), "exec"), ns)
    # it ran to its end: the names the block defines exist
    assert [k for k in ns if not k.startswith("__")]


def _commands(text: str) -> list[str]:
    lines = [ln.split("  #")[0].split(" #")[0].strip() for ln in text.splitlines()]
    return [ln for ln in lines if ln and not ln.startswith("#")]


@pytest.mark.parametrize("text", _ids("sh"))
def test_shell_block_commands_exist_and_parse(text, capsys):
    targets = set(re.findall(r"^([\w-]+):", (ROOT / "Makefile").read_text(), re.M))
    from cpsim.scenario import scenarios_dir

    shipped = {f.stem for f in scenarios_dir().glob("*.toml")}
    for cmd in _commands(text):
        argv = shlex.split(cmd)
        if argv[0] == "make":
            assert all(t in targets for t in argv[1:]), cmd
            continue
        assert argv[0] == "cpsim", f"README command {cmd!r} is not a cpsim or make command"
        args = build_parser().parse_args(argv[1:])
        if getattr(args, "scenario", None):
            assert args.scenario in shipped or (ROOT / args.scenario).is_file(), cmd
        sweep = getattr(args, "sweep", None)
        if sweep and not Path(sweep).stem.isupper():  # SWEEP.toml is a placeholder
            assert (ROOT / sweep).is_file(), cmd
        if cmd in RUN_FOR_REAL:
            assert main(argv[1:]) == 0
            assert capsys.readouterr().out.strip()


def test_error_example_prints_what_the_readme_shows(capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    examples = [t for lang, t, _ in BLOCKS if lang == "" and t.startswith("$ cpsim")]
    assert examples
    for text in examples:
        cmd, *expected = text.splitlines()
        assert main(shlex.split(cmd[2:])[1:]) == 2
        assert capsys.readouterr().err.strip().splitlines() == expected
