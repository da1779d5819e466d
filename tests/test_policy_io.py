"""Persistence, similarity and classification."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cpsim.errors import PolicyFileError
from cpsim.policy import FORMAT_VERSION, classify, fit, load_policy, min_jerk, similarity
from cpsim.policy.demo import bench_demo


@pytest.mark.parametrize("kind", ["cp2001", "dmp"])
def test_save_load_roundtrip_is_exact(tmp_path, kind):
    pol = fit(*bench_demo(4), kind=kind, alpha_py=7.0, alpha_pr=500.0)
    pol.time_scale = 1.3 * pol.time_scale
    path = tmp_path / "p.json"
    pol.save(path)
    data = json.loads(path.read_text())
    assert data["format_version"] == FORMAT_VERSION and data["kind"] == kind
    back = load_policy(path)
    assert back.kind == kind and back.n_dof == 4 and back.n_basis == 25
    np.testing.assert_array_equal(back.weights, pol.weights)
    for name in ("start", "goal", "centers", "widths"):
        np.testing.assert_array_equal(getattr(back, name), getattr(pol, name))
    assert (back.time_scale, back.alpha_py, back.alpha_pr, back.duration) == (
        pol.time_scale, pol.alpha_py, pol.alpha_pr, pol.duration)
    a, b = pol.rollout(), back.rollout()
    np.testing.assert_array_equal(a.y, b.y)
    np.testing.assert_array_equal(a.ydd, b.ydd)


def _demo(shape: str, scale: float = 1.0):
    t = np.arange(201) / 100.0
    u = t / t[-1]


    def mj(x):
        x = np.clip(x, 0, 1)
        return 10 * x**3 - 15 * x**4 + 6 * x**5

    prof = {
        "mj": mj(u),  # plain reach
        "plateau": 0.5 * mj(2.2 * u) + 0.5 * mj(2.2 * u - 1.2),  # two strokes with a pause
        "overshoot": mj(u) + 0.5 * np.sin(np.pi * mj(u)) ** 2,  # beyond the goal and back
    }[shape]
    g = scale * np.array([0.8, -0.5, 0.4])
    return t, g * prof[:, None] + np.array([0.1, 0.2, -0.3])


def test_similarity_values():
    a = fit(*_demo("plateau"))
    assert similarity(a, a) == pytest.approx(1.0, abs=1e-15)
    b = fit(*_demo("plateau", 1.5))  # other amplitude: same weights (spatial invariance)
    assert similarity(a, b) == pytest.approx(1.0, abs=1e-9)
    c = fit(*_demo("overshoot"))
    assert similarity(a, c) < 0.9
    neg = fit(*_demo("plateau"))
    neg.weights = -a.weights
    assert similarity(a, neg) == pytest.approx(-1.0, abs=1e-15)


def test_classify_by_highest_correlation():
    library = {name: fit(*_demo(name)) for name in ("mj", "plateau", "overshoot")}
    rng = np.random.default_rng(0)
    for name in library:
        t, y = _demo(name, scale=rng.uniform(0.6, 1.4))
        y = y + rng.normal(0, 1e-3, y.shape)
        label, corr = classify(fit(t, y), library)
        assert label == name
        assert corr > 0.95


def test_min_jerk_profile():
    t = np.linspace(0, 2, 201)
    y = min_jerk(t, [0.0, 1.0], [1.0, -1.0])
    assert y.shape == (201, 2)
    np.testing.assert_allclose(y[0], [0, 1]) and np.testing.assert_allclose(y[-1], [1, -1])
    np.testing.assert_allclose(y[100], [0.5, 0.0], atol=1e-15)  # symmetric about mid-time
    yd = np.gradient(y[:, 0], t)
    assert yd.max() == pytest.approx(1.875 / 2.0, rel=1e-3)  # peak speed 15/8 |g - y0| / T


def test_load_rejects_tampered_values(tmp_path):
    pol = fit(*bench_demo(2))
    path = tmp_path / "p.json"
    pol.save(path)
    data = json.loads(path.read_text())
    data["weights"][0][3] = "x"
    path.write_text(json.dumps(data))
    with pytest.raises(PolicyFileError, match="weights is not a numeric array"):
        load_policy(path)
