#!/usr/bin/env python3
"""Run the benchmark sections, print a table and optionally write JSON.

    python scripts/bench.py [--quick] [--out FILE.json] [--sections policy,control]

Sections are the modules named in ``cpsim.bench.SECTIONS``; missing ones are skipped with a note.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cpsim.bench import SECTIONS  # noqa: E402
from cpsim.bench.report import format_table, run_sections, write_json  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats (a smoke run)")
    ap.add_argument("--out", help="write the rows and machine info to this JSON file")
    ap.add_argument("--sections", help=f"comma-separated subset of {','.join(SECTIONS)}")
    args = ap.parse_args(argv)
    names = list(SECTIONS)
    if args.sections:
        names = [s.strip() for s in args.sections.split(",") if s.strip()]
        unknown = [s for s in names if s not in SECTIONS]
        if unknown:
            print(f"bench: unknown section(s) {unknown}; valid: {', '.join(SECTIONS)}",
                  file=sys.stderr)
            return 2
    rows = run_sections(names, args.quick)
    print(format_table(rows))
    if args.out:
        write_json(args.out, rows, args.quick)
        print(f"\nwrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
