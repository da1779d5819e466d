"""Regenerate scenarios/README.md from the scenario schema."""

from pathlib import Path

from cpsim.scenario.doc import render_markdown

if __name__ == "__main__":
    path = Path(__file__).resolve().parents[1] / "scenarios" / "README.md"
    path.write_text(render_markdown())
    print(f"wrote {path}")
