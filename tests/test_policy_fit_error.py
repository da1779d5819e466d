"""cp2001 says when it cannot represent a demo (issue [I] item 8): Policy.fit_error, FitWarning."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

import cpsim
from cpsim.cli import main
from cpsim.policy import fit, load_policy, min_jerk
from cpsim.policy.demo import bench_demo


def out_and_back_demo():
    """DOF 0 a plain reach; DOF 1 goes 0.5 rad out and comes back, net move 2 % of its range
    (cp2001 accepts it: its refusal threshold is 0.1 %)."""
    t = np.arange(0.0, 2.0 + 1e-9, 0.01)
    u = t / 2.0
    back = 0.5 * np.sin(np.pi * u) ** 2 + 0.01 * (10 * u**3 - 15 * u**4 + 6 * u**5)
    return t, np.column_stack([min_jerk(t, [0.0], [0.8])[:, 0], back])


def _rollout_error(pol, t, y):
    ro = pol.rollout(dt=1e-3, duration=float(t[-1] - t[0]))
    yi = np.column_stack([np.interp(t - t[0], ro.t, ro.y[:, j]) for j in range(y.shape[1])])
    return np.abs(yi - y).max(axis=0), np.sqrt(((yi - y) ** 2).mean(axis=0)) / np.ptp(y, axis=0)


@pytest.mark.parametrize("form", ["smooth", "paper"])
def test_an_out_and_back_dof_warns_and_names_the_dof(form):
    t, y = out_and_back_demo()
    with pytest.warns(cpsim.FitWarning) as rec:
        pol = fit(t, y, form=form)
    worst, nrmse = _rollout_error(pol, t, y)
    assert worst[1] > 0.8  # the 0.87 rad of the issue (paper form) on a 0.5 rad range
    np.testing.assert_allclose(pol.fit_error, nrmse, rtol=1e-3)  # its rollout: 10 ms steps
    assert pol.fit_error[0] < 0.01 and pol.fit_error[1] > 1.0
    msgs = [str(w.message) for w in rec]
    assert len(msgs) == 1 and "DOF 1" in msgs[0] and 'kind = "dmp"' in msgs[0]
    rep = pol.fit_report(["SFE", "EB"])
    json.dumps(rep, allow_nan=False)
    assert rep["fit_error"] == [float(e) for e in pol.fit_error]
    assert len(rep["fit_warnings"]) == 1 and "DOF 1 (EB)" in rep["fit_warnings"][0]
    # dmp represents it, and says nothing
    with warnings.catch_warnings():
        warnings.simplefilter("error", cpsim.FitWarning)
        d = fit(t, y, kind="dmp", form=form)
    assert d.fit_error.max() < 0.01 and d.fit_report()["fit_warnings"] == []


def test_a_good_fit_does_not_warn_and_fit_error_survives_save_and_load(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error", cpsim.FitWarning)
        pol = fit(*bench_demo(4))
    assert pol.fit_error.shape == (4,) and pol.fit_error.max() < 0.005
    pol.save(tmp_path / "p.json")
    np.testing.assert_array_equal(load_policy(tmp_path / "p.json").fit_error, pol.fit_error)
    data = json.loads((tmp_path / "p.json").read_text())
    del data["fit_error"]  # a file written before fit_error existed
    (tmp_path / "old.json").write_text(json.dumps(data))
    old = load_policy(tmp_path / "old.json")
    assert old.fit_error is None and old.fit_report() == {"fit_error": None, "fit_warnings": []}
    assert "FitWarning" in cpsim.__all__


def test_cpsim_fit_prints_the_fit_error_and_the_warning(tmp_path, capsys):
    t, y = out_and_back_demo()
    demo = tmp_path / "demo.csv"
    np.savetxt(demo, np.column_stack([t, y]), delimiter=",", header="t,SFE,EB", comments="")
    assert main(["fit", str(demo), "--out", str(tmp_path / "p.json")]) == 0
    out, err = capsys.readouterr()
    assert out.count("fit error (reproduction, RMS / range)") == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "warning" in lines[0] and "DOF 1 (EB)" in lines[0]
    assert 'kind = "dmp"' in lines[0]
