"""The benchmark plumbing: judging rows, ratios, the table and the JSON document."""

from __future__ import annotations

import json
import math

from cpsim.bench import report


def _rows():
    return [
        {"section": "policy", "name": "a", "value": 2.0, "unit": "us", "target": 3.0,
         "better": "lower"},
        {"section": "policy", "name": "b", "value": 8.0, "unit": "us", "ratio_to": "a"},
        {"section": "policy", "name": "c", "value": 0.4, "unit": "%", "target": 0.5},
        {"section": "policy", "name": "d", "value": 4.0, "unit": "x", "target": 5.0,
         "better": "higher"},
        {"section": "policy", "name": "e", "value": float("nan"), "unit": "-", "note": "not run"},
    ]


def test_judge_and_ratios():
    rows = _rows()
    report.add_ratios(rows)
    assert [report.judge(r) for r in rows] == [True, None, True, False, None]
    assert rows[1]["ratio"] == 4.0
    assert report.judge({"value": float("nan"), "target": 1.0}) is False


def test_table_and_json(tmp_path):
    rows = _rows()
    report.add_ratios(rows)
    for r in rows:
        r["ok"] = report.judge(r)
    table = report.format_table(rows).splitlines()
    assert table[0].split()[:6] == ["section", "name", "value", "unit", "target", "ok?"]
    assert "4x a" in table[3] and "NO" in table[5]
    path = tmp_path / "b.json"
    report.write_json(path, rows, quick=True)
    doc = json.loads(path.read_text())
    assert doc["quick"] is True and len(doc["rows"]) == 5
    assert doc["rows"][4]["value"] is None  # NaN becomes null, the file stays valid JSON
    m = doc["machine"]
    assert m["cpu_count"] >= 1 and {"numpy", "mujoco", "pin", "numba"} <= set(m["packages"])
    assert not any(isinstance(v, float) and math.isnan(v) for r in doc["rows"] for v in r.values())


def test_missing_section_is_a_note():
    rows = report.run_sections(["no_such_section"], quick=True)
    assert rows[0]["name"] == "(skipped)" and "module not available" in rows[0]["note"]
