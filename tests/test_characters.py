"""Drawn characters (after the seed's ref. [8]) on a reduced set: 6 letters x 4 samples.

The full set (26 letters x 10) is what ``cpsim characters --out DIR`` reports.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cpsim.characters import dataset as D
from cpsim.characters import experiment as E
from cpsim.characters.cli import classify_samples, read_library
from cpsim.characters.glyphs import GLYPHS, parse
from cpsim.cli import main
from cpsim.errors import InputError

#: Reduced set: round (C, O), sharp (L, V, Z) and a letter that returns in x (K).
LETTERS = "CKLOVZ"
N = 4


@pytest.fixture(scope="module")
def cs():
    return D.make_dataset(0, LETTERS, N)


@pytest.fixture(scope="module")
def res(cs):
    return E.run_experiment(cs)


# ---------------------------------------------------------------- dataset
def test_table_has_enough_single_stroke_letters():
    assert len(GLYPHS) >= 20
    for letter, sk in GLYPHS.items():
        pieces = parse(sk)
        for a, b in zip(pieces[:-1], pieces[1:], strict=False):
            assert np.array_equal(a[-1], b[0]), letter  # one connected stroke
    with pytest.raises(InputError, match="expected x,y"):
        parse("0,0 1")


def test_samples_are_seeded_and_independent_of_the_set(cs):
    again = D.make_dataset(0, LETTERS, N)
    for a, b in zip(cs.samples, again.samples, strict=True):
        assert np.array_equal(a.y, b.y) and np.array_equal(a.t, b.t)
    alone = D.make_sample("O", 2, seed=0)
    assert np.array_equal(alone.y, cs.samples[LETTERS.index("O") * N + 2].y)
    other = D.make_sample("O", 2, seed=1)
    assert other.y.shape != alone.y.shape or not np.allclose(other.y, alone.y)


def test_samples_look_drawn(cs):
    heights, durations = [], []
    for s in cs.samples:
        assert np.allclose(np.diff(s.t), 1.0 / D.RATE_HZ)
        speed = np.linalg.norm(np.gradient(s.y, s.t, axis=0), axis=1)
        peak = speed.max()
        assert speed[:3].max() < 0.05 * peak and speed[-3:].max() < 0.05 * peak  # at rest
        heights.append(np.ptp(s.y[:, 1]))
        durations.append(s.t[-1])
        if s.letter == "V":  # the pen nearly stops at the corner at the bottom
            y = s.y[:, 1]
            k = int(np.argmin(y))
            assert speed[k - 3:k + 4].min() < 0.15 * peak
        steps = np.abs(np.diff(s.y, axis=0))
        assert np.allclose(steps / D.RESOLUTION_MM, np.round(steps / D.RESOLUTION_MM))
    # variability in size and timing between samples
    assert np.std(np.log(heights)) > 0.05 and np.std(np.log(durations)) > 0.05
    assert 0.4 < min(durations) and max(durations) < 4.0


def test_prepare_trims_the_rest_and_keeps_the_stroke(cs):
    s = cs.samples[0]
    t, y = E.prepare(s.t, s.y)
    assert t[0] == 0.0 and len(t) < len(s.t)
    assert np.abs(y[0] - s.y[:5].mean(axis=0)).max() < 0.3  # the first rest position [mm]
    assert np.ptp(y[:, 1]) == pytest.approx(np.ptp(s.y[:, 1]), rel=0.03)


# ---------------------------------------------------------------- experiment
def test_loo_classifies_the_letters_with_both_kinds(cs, res):
    lab = cs.labels()
    dmp = res.kinds["dmp"].predicted["forcing"]
    cp = res.kinds["cp2001"].predicted["forcing"]
    assert (dmp == lab).mean() >= 0.95
    assert (cp == lab).mean() >= 0.75
    # the raw weights (per unit of goal and of phase) do much worse: the normalisation matters
    assert (res.kinds["dmp"].predicted["raw"] == lab).mean() <= 0.8
    # the same rule with labels shuffled, or with a correlation that ignores the weights,
    # is near chance (1/6)
    rng = np.random.default_rng(0)
    F = [E.shape_weights(p) for p in res.kinds["dmp"].policies]
    shuffled = rng.permutation(lab)
    assert (E.loo(E.correlations(F), shuffled) == shuffled).mean() < 0.5
    noise = E.correlations([rng.normal(size=f.shape) for f in F])
    assert (E.loo(noise, lab) == lab).mean() < 0.5


def test_loo_and_confusion_bookkeeping(res, cs):
    C = np.eye(4)
    C[0, 1] = C[1, 0] = 0.9
    assert list(E.loo(C, np.array([0, 0, 1, 1]))) == [0, 0, 0, 0]  # 2, 3: no other of class 1
    kr = res.kinds["dmp"]
    M = kr.confusion
    assert M.shape == (len(LETTERS), len(LETTERS) + 1) and M.sum() == len(cs.samples)
    assert np.trace(M) == int((kr.predicted["forcing"] == cs.labels()).sum())


def test_shape_weights_undo_the_goal_scaling(cs):
    s = cs.samples[LETTERS.index("L") * N]
    t, y = E.prepare(s.t, s.y)
    for kind in E.KINDS:
        a = E.fit_sample(t, y, kind)
        b = E.fit_sample(t, 2.5 * y, kind)
        assert np.allclose(a.weights, b.weights, rtol=1e-6, atol=1e-9)  # raw: per unit goal
        fa, fb = E.shape_weights(a), E.shape_weights(b)
        assert np.allclose(fb, 2.5 * fa, rtol=1e-6, atol=1e-9)  # forcing scales with size
        assert E.correlations([fa, fb])[0, 1] == pytest.approx(1.0)
    with pytest.raises(InputError, match="unknown weight variant"):
        E.shape_weights(a, "nope")


def test_fit_errors_measure_each_kind_honestly(cs, res):
    lab = np.array([s.letter for s in cs.samples])
    dmp, cp = res.kinds["dmp"], res.kinds["cp2001"]
    assert np.nanmean(dmp.nrmse) < 0.01 and np.nanmax(dmp.nrmse) < 0.03
    # cp2001 follows monotone strokes (L) but not the return in y of V (footnote 1)
    assert np.nanmax(cp.nrmse[lab == "L"]) < 0.03
    v_worst = np.nanmax(cp.nrmse[lab == "V"], axis=1)
    assert (v_worst > E.WEAK_FIT_NRMSE).mean() >= 0.5 and v_worst.max() > 0.2
    # the error is a real rollout error: a perturbed policy scores worse
    k = int(np.flatnonzero(lab == "C")[0])
    t, y = res.prepared[k]
    pol = E.fit_sample(t, y, "dmp")
    e0 = E.reproduction_error(pol, t, y)
    pol.weights = pol.weights * 1.2
    assert (E.reproduction_error(pol, t, y) > 3 * e0).all()


# ---------------------------------------------------------------- CLI
def test_cli_characters_writes_the_report(tmp_path, capsys):
    out = tmp_path / "c"
    assert main(["characters", "--out", str(out), "--letters", "LVO", "--samples", "3"]) == 0
    rep = json.loads((out / "report.json").read_text())
    for kind in ("cp2001", "dmp"):
        k = rep["kinds"][kind]
        assert 0.0 <= k["loo_accuracy"] <= 1.0 and k["nrmse_mean"] > 0
    assert len(rep["confusion"]["dmp"]) == 3 and len(rep["confusion"]["dmp"][0]) == 4
    assert any(w["letter"] == "V" for w in rep["kinds"]["cp2001"]["weak_fits"])
    for name in ("confusion.png", "letters_dmp.png", "letters_cp2001.png", "report.md"):
        assert (out / name).stat().st_size > 1000
    assert len(list((out / "dataset" / "V").glob("*.csv"))) == 3
    assert "dmp: leave-one-out accuracy" in capsys.readouterr().out
    assert main(["characters", "--out", str(tmp_path / "d"), "--samples", "1"]) == 2
    assert main(["characters", "--out", str(tmp_path / "d"), "--letters", "A1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 2 and "--letters" in err
    assert not (tmp_path / "d").exists()


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    root = tmp_path_factory.mktemp("lib")
    D.save_dataset(D.make_dataset(0, "LOVZ", 3), root / "lib")
    D.save_dataset(D.make_dataset(7, "LOVZ", 1), root / "new")
    return root


def test_classify_recognises_new_samples(library, capsys):
    samples = sorted((library / "new").glob("*/*.csv"))
    assert len(samples) == 4
    for s, best, c in classify_samples(library / "lib", samples):
        assert best == Path(s).parent.name and 0.5 < c <= 1.0
    assert main(["classify", str(library / "lib"), *map(str, samples[:2])]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 2 and lines[0].startswith(str(samples[0])) and "correlation" in lines[0]
    assert set(read_library(library / "lib")) == set("LOVZ")


def test_classify_bad_input_is_one_line_and_exit_2(library, tmp_path, capsys):
    good = str(next((library / "new").glob("L/*.csv")))
    (tmp_path / "empty_class" / "A").mkdir(parents=True)
    bad3 = tmp_path / "three.csv"
    bad3.write_text("t,a,b,c\n0,0,0,0\n0.01,1,1,1\n")
    cases = [
        ([str(tmp_path / "missing"), good], "not a directory"),
        ([str(tmp_path / "empty_class"), good], "class folder without demo files"),
        ([str(tmp_path), good], "class folder without demo files"),
        ([str(library / "lib"), str(bad3)], "3 coordinate columns"),
        ([str(library / "lib"), str(tmp_path / "x.txt")], "unknown demonstration format"),
        ([str(library / "lib"), str(tmp_path / "none.csv")], "no such demonstration file"),
    ]
    # a class whose only demo returns to its start in x: cp2001 cannot fit it
    bump = tmp_path / "lib2" / "bump"
    bump.mkdir(parents=True)
    tt = np.linspace(0.0, 1.0, 101)
    u = 10 * tt**3 - 15 * tt**4 + 6 * tt**5
    np.savez(bump / "b.npz", t=tt, y=np.column_stack([np.sin(np.pi * u) * 10, 10 * u]))
    cases.append(([str(tmp_path / "lib2"), good, "--kind", "cp2001"],
                  "no demo of this class can be fitted"))
    for argv, msg in cases:
        assert main(["classify", *argv]) == 2, argv
        cap = capsys.readouterr()
        assert cap.err.count("\n") == 1 and msg in cap.err and "Traceback" not in cap.err
        assert cap.out == ""
