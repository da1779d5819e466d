"""``cpsim bench``: run the benchmark sections, print the table, write JSON.

The same as ``scripts/bench.py`` (``make bench``), which calls :func:`main`.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from cpsim.bench import SECTIONS
from cpsim.bench.report import format_markdown, format_table, run_sections, write_json


def parse_sections(text: str | None) -> list[str]:
    """Section names from a comma-separated list (all when None); ValueError names the bad
    ones and lists the valid names."""
    if not text:
        return list(SECTIONS)
    names = [s.strip() for s in text.split(",") if s.strip()]
    unknown = [s for s in names if s not in SECTIONS]
    if unknown or not names:
        raise ValueError(f"unknown section(s) {unknown or [text]}; valid: {', '.join(SECTIONS)}")
    return names


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--quick", action="store_true",
                   help="fewer repeats and shorter runs: a smoke run (under a minute)")
    p.add_argument("--out", help="write the rows, date and machine info to this JSON file")
    p.add_argument("--sections", help=f"comma-separated subset of {','.join(SECTIONS)}")
    p.add_argument("--markdown", metavar="JSON", help="print the Markdown table of a bench "
                   "JSON file written earlier (as in docs/bench.md) and run nothing")


def cmd_bench(args: argparse.Namespace) -> int:
    if args.markdown:
        import json
        from pathlib import Path

        print(format_markdown(json.loads(Path(args.markdown).read_text())), end="")
        return 0
    try:
        names = parse_sections(args.sections)
    except ValueError as exc:
        print(f"bench: {exc}", file=sys.stderr)
        return 2
    rows = run_sections(names, args.quick)
    print(format_table(rows))
    if args.out:
        write_json(args.out, rows, args.quick)
        print(f"\nwrote {args.out}")
    return 0


def add_parser(sub: Any, name: str, help: str) -> argparse.ArgumentParser:  # noqa: A002
    """Register the ``bench`` subcommand on the ``cpsim`` parser's subparsers."""
    p = sub.add_parser(name, help=help, description=__doc__.splitlines()[0])
    add_arguments(p)
    p.set_defaults(func=cmd_bench)
    return p


def main(argv: list[str] | None = None) -> int:
    """Stand-alone entry point (scripts/bench.py)."""
    ap = argparse.ArgumentParser(description="Run the cpsim benchmark sections, print a table "
                                 "and optionally write JSON.")
    add_arguments(ap)
    return cmd_bench(ap.parse_args(argv))
