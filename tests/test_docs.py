"""Generated documentation stays in step with the code."""

from pathlib import Path

from cpsim.scenario.doc import render_markdown

ROOT = Path(__file__).resolve().parents[1]


def test_scenario_reference_is_up_to_date():
    assert (ROOT / "scenarios" / "README.md").read_text() == render_markdown(), (
        "scenarios/README.md is stale: run python scripts/gen_scenario_doc.py")


def test_readme_opens_with_the_two_commands():
    head = "\n".join((ROOT / "README.md").read_text().splitlines()[:25])
    assert "make demo" in head and "make test" in head
