#!/usr/bin/env python3
"""Run the benchmark sections, print a table and optionally write JSON.

    python scripts/bench.py [--quick] [--out FILE.json] [--sections policy,control]

The same as ``cpsim bench``. Sections are the modules named in ``cpsim.bench.SECTIONS``; a
missing or failing one becomes a note row.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cpsim.bench.cli import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
