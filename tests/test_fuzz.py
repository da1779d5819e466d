"""A fuzzer at every door: mutated scenarios, sweep files, demos, policy JSON, logs, results.

Hypothesis mutates real files (the shipped scenarios and sweep, a fitted policy, a demo, a
saved log, a recorded results.csv): random bytes, truncation, type swaps, NaN/inf, huge and
negative numbers, deleted and duplicated keys. Whatever it makes, the command must end with
exit code 0, 1 or 2 and never a traceback; a refusal (2) is one ``cpsim: error:`` line, and
leaves no output behind.

No full simulation runs here: ``cpsim run`` is cut after the scenario is loaded and the
Simulation is built (the policy file or demo read, the robot compiled), and the other
commands are validation paths (``sweep --plan``, ``fit`` of a small demo, ``render`` of a
0.05 s log at 16 x 16 pixels). Budget: the ``ci`` profile (tests/conftest.py) runs 40 cases
per door; ``--hypothesis-profile long`` runs 1000.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import event, given
from hypothesis import strategies as st
from hypothesis.control import currently_in_test_context

from cpsim.cli import main
from cpsim.errors import CpsimError
from cpsim.scenario import scenarios_dir

SHIPPED = sorted(scenarios_dir().glob("*.toml"))
SWEEP = scenarios_dir() / "sweeps" / "push_robustness.toml"


# -- mutations ----------------------------------------------------------------------------------

#: Values a leaf is swapped for: other types, NaN/inf, huge and negative numbers.
LEAVES = st.one_of(
    st.booleans(), st.integers(-(2**70), 2**70), st.sampled_from([0, -1, -(10**9), 10**18]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 1e-320]),
    st.text(max_size=12), st.sampled_from(["..", "/abs", "../../x", "", "nan"]),
    st.lists(st.floats(allow_nan=True), max_size=4), st.just({}), st.just([]),
)


def _paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    out = [prefix] if prefix else []
    items = node.items() if isinstance(node, dict) else enumerate(node) \
        if isinstance(node, list) else ()
    for k, v in items:
        out += _paths(v, (*prefix, k))
    return out


@st.composite
def mutated_tree(draw: Any, doc: dict) -> tuple[Any, set[int]]:
    """A deep copy of ``doc`` with 1-3 edits; and the ids of dicts whose first key to repeat."""
    doc = json.loads(json.dumps(doc))
    dup: set[int] = set()
    for _ in range(draw(st.integers(1, 3))):
        paths = _paths(doc)
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = doc
        for k in path[:-1]:
            parent = parent[k]
        op = draw(st.sampled_from(["swap", "swap", "delete", "duplicate"]))
        if op == "swap":
            parent[path[-1]] = draw(LEAVES)
        elif op == "delete":
            del parent[path[-1]]
        elif isinstance(parent, dict):
            dup.add(id(parent))
        else:
            parent.append(parent[path[-1]])
    return doc, dup


def to_toml(doc: dict, dup: set[int]) -> str:
    """TOML of a tree, every table inline (valid at the root); ``dup`` dicts repeat a key."""
    def v(x: Any) -> str:
        if isinstance(x, bool):
            return "true" if x else "false"
        if isinstance(x, int):
            return str(x)
        if isinstance(x, float):
            return "nan" if x != x else ("inf" if x > 0 else "-inf") if math.isinf(x) else repr(x)
        if isinstance(x, str):
            return json.dumps(x)
        if isinstance(x, list):
            return "[" + ", ".join(v(i) for i in x) + "]"
        return "{" + ", ".join(pairs(x)) + "}"

    def pairs(d: dict) -> list[str]:
        out = [f"{json.dumps(k)} = {v(x)}" for k, x in d.items()]
        return out + out[:1] if id(d) in dup else out

    return "\n".join(pairs(doc)) + "\n"


def to_json(doc: Any, dup: set[int]) -> str:
    """JSON of a tree (NaN and Infinity as Python writes them); ``dup`` dicts repeat a key."""
    if isinstance(doc, dict):
        out = [f"{json.dumps(k)}: {to_json(x, dup)}" for k, x in doc.items()]
        return "{" + ", ".join(out + out[:1] if id(doc) in dup else out) + "}"
    if isinstance(doc, list):
        return "[" + ", ".join(to_json(x, dup) for x in doc) + "]"
    return json.dumps(doc)


@st.composite
def mutated_bytes(draw: Any, data: bytes) -> bytes:
    """``data`` with 1-3 byte edits: overwrite, truncate, insert, delete, duplicate a span."""
    b = bytearray(data)
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.sampled_from(["overwrite", "truncate", "insert", "delete", "duplicate"]))
        i = draw(st.integers(0, max(len(b) - 1, 0)))
        n = draw(st.integers(1, 16))
        if op == "overwrite":
            b[i:i + n] = draw(st.binary(min_size=n, max_size=n))
        elif op == "truncate":
            del b[i:]
        elif op == "insert":
            b[i:i] = draw(st.binary(min_size=1, max_size=n))
        elif op == "delete":
            del b[i:i + n]
        else:
            b[i:i] = b[i:i + n]
    return bytes(b)


def text_or_bytes(tree: Any, data: bytes, serialise: Any) -> Any:
    """Half the cases mutate the parsed tree (structure), half the raw bytes."""
    return st.one_of(mutated_tree(tree).map(lambda td: serialise(*td).encode()),
                     mutated_bytes(data))


# -- running a command on a hostile file --------------------------------------------------------

class _Accepted(Exception):
    """Raised instead of simulating: the scenario passed every door."""


def _build_only(scenario: Any, **_: Any) -> Any:
    from cpsim.sim import Simulation

    Simulation(scenario).prepare()  # reads the policy file or demo, compiles the robot
    raise _Accepted


def cli(argv: list[Any]) -> tuple[int, str]:
    """Run the CLI in this process; (exit code, stderr). A traceback fails the test."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            rc = main([str(a) for a in argv])
        except _Accepted:
            rc = 0
    text = err.getvalue()
    if currently_in_test_context():  # --hypothesis-show-statistics: cases per outcome
        event(f"exit {rc}")
    assert rc in (0, 1, 2), text
    assert "Traceback" not in text, text
    if rc == 2:
        lines = [ln for ln in text.splitlines() if ln.strip()]
        assert lines and lines[-1].startswith("cpsim: error: "), text
        assert sum(ln.startswith("cpsim: error") for ln in lines) == 1, text
    return rc, text


@contextlib.contextmanager
def build_only():
    """``cpsim run`` builds the Simulation but does not run its loop."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr("cpsim.sim.run", _build_only)
        yield


def _toml(path: Path) -> dict:
    import tomllib

    return tomllib.loads(path.read_text())


# -- the doors ----------------------------------------------------------------------------------

@given(data=st.data())
def test_fuzz_scenarios(data):
    src = data.draw(st.sampled_from(SHIPPED))
    blob = data.draw(text_or_bytes(_toml(src), src.read_bytes(), to_toml))
    with tempfile.TemporaryDirectory() as d:
        f, out = Path(d) / src.name, Path(d) / "out"
        f.write_bytes(blob)
        with build_only():
            rc, _ = cli(["run", f, "--out", out])
        assert not out.exists()  # refused, or stopped before the loop: nothing written


@given(data=st.data())
def test_fuzz_sweep_files(data):
    blob = data.draw(text_or_bytes(_toml(SWEEP), SWEEP.read_bytes(), to_toml))
    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "sweep.toml"
        f.write_bytes(blob)
        cli(["sweep", f, "--plan"])
        assert [p.name for p in Path(d).iterdir()] == ["sweep.toml"]


def _demo() -> tuple[np.ndarray, np.ndarray]:
    from cpsim.policy import min_jerk

    t = np.linspace(0.0, 1.0, 41)
    return t, min_jerk(t, np.array([0.1, -0.2]), np.array([0.6, 0.3]))


def _demo_csv() -> bytes:
    t, y = _demo()
    rows = ["t,R_SFE,R_EB"] + [f"{a},{b},{c}" for a, b, c in zip(t, *y.T, strict=True)]
    return ("\n".join(rows) + "\n").encode()


CELLS = st.sampled_from(["nan", "inf", "-inf", "1e308", "-1e308", "", "abc", "#", "1e6",
                         "-5", "0", " ", "\"1\"", "1,2", "0x10"])


@st.composite
def mutated_csv(draw: Any, data: bytes) -> bytes:
    """Cell and row edits (a value swapped, a row deleted, duplicated or blanked), or bytes."""
    if draw(st.booleans()):
        return draw(mutated_bytes(data))
    rows = [r.split(",") for r in data.decode().splitlines()]
    for _ in range(draw(st.integers(1, 3))):
        i = draw(st.integers(0, len(rows) - 1)) if rows else 0
        op = draw(st.sampled_from(["cell", "cell", "delete", "duplicate", "blank", "short"]))
        if not rows:
            break
        if op == "cell":
            j = draw(st.integers(0, len(rows[i]) - 1)) if rows[i] else 0
            if rows[i]:
                rows[i][j] = draw(CELLS)
        elif op == "delete":
            del rows[i]
        elif op == "duplicate":
            rows.insert(i, list(rows[i]))
        elif op == "blank":
            rows.insert(i, [""])
        else:
            rows[i] = rows[i][:-1]
    return ("\n".join(",".join(r) for r in rows) + "\n").encode()


@given(blob=mutated_csv(_demo_csv()))
def test_fuzz_demo_csv(blob):
    with tempfile.TemporaryDirectory() as d:
        f, out = Path(d) / "demo.csv", Path(d) / "policy.json"
        f.write_bytes(blob)
        rc, _ = cli(["fit", f, "--out", out, "--n-basis", "10"])
        assert out.exists() == (rc == 0)


ARRAY_EDITS = ["delete", "dtype_str", "dtype_bool", "transpose", "slice", "ravel", "nan",
               "huge", "negative", "empty", "scalar", "extra"]


@st.composite
def mutated_arrays(draw: Any, arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """1-3 edits of an NPZ's arrays: deleted, another dtype or shape, NaN, huge, an extra."""
    arrays = dict(arrays)
    for _ in range(draw(st.integers(1, 3))):
        if not arrays:
            break
        k = draw(st.sampled_from(sorted(arrays)))
        a = arrays[k]
        op = draw(st.sampled_from(ARRAY_EDITS))
        if op == "delete":
            del arrays[k]
        elif op == "dtype_str":
            arrays[k] = a.astype(str)
        elif op == "dtype_bool":
            arrays[k] = a.astype(bool) if a.dtype.kind in "biuf" else a
        elif op == "transpose":
            arrays[k] = a.T
        elif op == "slice":
            arrays[k] = a[: draw(st.integers(0, 3))] if a.ndim else a
        elif op == "ravel":
            arrays[k] = a.ravel()
        elif op in ("nan", "huge", "negative") and a.dtype.kind == "f" and a.size:
            a = a.copy()
            a.flat[draw(st.integers(0, a.size - 1))] = {"nan": np.nan, "huge": 1e308,
                                                        "negative": -1e9}[op]
            arrays[k] = a
        elif op == "empty":
            arrays[k] = np.zeros((0,) + a.shape[1:], a.dtype)
        elif op == "scalar":
            arrays[k] = np.array(draw(st.floats(allow_nan=True)))
        else:
            arrays[draw(st.sampled_from(["x", "extra", "meta2"]))] = np.arange(3)
    return arrays


def _npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


@given(data=st.data())
def test_fuzz_demo_npz(data):
    t, y = _demo()
    base = {"t": t, "y": y, "joints": np.array(["R_SFE", "R_EB"])}
    if data.draw(st.booleans()):
        blob = _npz_bytes(data.draw(mutated_arrays(base)))
    else:
        blob = data.draw(mutated_bytes(_npz_bytes(base)))
    with tempfile.TemporaryDirectory() as d:
        f, out = Path(d) / "demo.npz", Path(d) / "policy.json"
        f.write_bytes(blob)
        rc, _ = cli(["fit", f, "--out", out, "--n-basis", "10"])
        assert out.exists() == (rc == 0)


@pytest.fixture(scope="module")
def policy_doc():
    from cpsim.policy import fit

    t, y = _demo()
    with tempfile.TemporaryDirectory() as d:
        fit(t, y, n_basis=10).save(Path(d) / "p.json")
        return (Path(d) / "p.json").read_bytes()


USES_POLICY = ('[run]\nduration_s = 0.1\n[policy]\nsource = "file"\nfile = "p.json"\n'
               'joints = ["R_SFE", "R_EB"]\n')


@given(data=st.data())
def test_fuzz_policy_json(policy_doc, data):
    blob = data.draw(text_or_bytes(json.loads(policy_doc), policy_doc, to_json))
    with tempfile.TemporaryDirectory() as d:
        (Path(d) / "p.json").write_bytes(blob)
        (Path(d) / "uses.toml").write_text(USES_POLICY)
        out = Path(d) / "out"
        with build_only():
            rc, err = cli(["run", Path(d) / "uses.toml", "--out", out])
        assert not out.exists()
        if rc == 2 and "uses.toml" not in err:
            assert "p.json" in err, err  # a defect of the policy names the policy file


@pytest.fixture(scope="module")
def small_log():
    """The arrays and meta of a saved 0.05 s reach."""
    from cpsim.scenario import load_scenario
    from cpsim.sim import run, save_log

    with tempfile.TemporaryDirectory() as d:
        save_log(run(load_scenario("reach", {"run.duration_s": 0.05})), Path(d) / "log.npz")
        data = (Path(d) / "log.npz").read_bytes()
        with np.load(Path(d) / "log.npz") as z:
            arrays = {k: z[k] for k in z.files}
    return data, arrays


@given(data=st.data())
def test_fuzz_logs(small_log, data):
    raw, arrays = small_log
    how = data.draw(st.sampled_from(["arrays", "meta", "bytes"]))
    if how == "arrays":
        blob = _npz_bytes(data.draw(mutated_arrays({k: v for k, v in arrays.items()
                                                    if k != "meta"}))
                          | {"meta": arrays["meta"]})
    elif how == "meta":
        meta, dup = data.draw(mutated_tree(json.loads(str(arrays["meta"]))))
        blob = _npz_bytes({**arrays, "meta": np.array(to_json(meta, dup))})
    else:
        blob = data.draw(mutated_bytes(raw))
    with tempfile.TemporaryDirectory() as d:
        f, out = Path(d) / "log.npz", Path(d) / "v.gif"
        f.write_bytes(blob)
        rc, _ = cli(["render", f, "--out", out, "--width", "16", "--height", "16", "--fps",
                     "5", "--gif"])
        assert out.exists() == (rc == 0)


@pytest.fixture(scope="module")
def results_csv():
    """A recorded results.csv of two runs (made by the real runner, serially)."""
    from cpsim.sweep.results import RESULTS_CSV, columns, read_results

    with tempfile.TemporaryDirectory() as d:
        (Path(d) / "short.toml").write_text('[run]\nduration_s = 0.1\n[policy]\n'
                                            'source = "reach"\n')
        (Path(d) / "s.toml").write_text('[sweep]\nscenario = "short.toml"\n[[vary]]\n'
                                        'key = "coupling.alpha_py"\nvalues = [5.0, 10.0]\n')
        assert cli(["sweep", Path(d) / "s.toml", "--out", Path(d) / "o", "--serial"])[0] == 0
        path = Path(d) / "o" / RESULTS_CSV
        assert len(read_results(path)) == 2
        return path.read_bytes(), columns(["coupling.alpha_py"])


@given(data=st.data())
def test_fuzz_results_csv_on_resume(results_csv, data):
    from cpsim.sweep.results import RESULTS_CSV, ResultsTable, row_problem

    raw, cols = results_csv
    blob = data.draw(mutated_csv(raw))
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / RESULTS_CSV
        path.write_bytes(blob)
        try:
            table = ResultsTable(path, cols, resume=True)
        except CpsimError as e:
            assert "\n" not in str(e) and str(path) in str(e)
            assert path.read_bytes() == blob  # a refused table is left as it was
            return
        for row in table.recorded.values():
            assert row_problem(row, len(cols), len(cols)) is None
        table.start()  # drops what is rerun; the table reopens clean, with the same rows
        again = ResultsTable(path, cols, resume=True)
        assert again.rerun == [] and again.recorded.keys() == table.recorded.keys()
