"""What a ``cpsim run`` process loads: no heavy module it does not need (peak RSS, issue 18).

The bench row ``peak RSS, hold 10 s with its log`` measures the memory; these tests pin what
would silently bring 5-12 MB each back: the imports (a run's IK is cpsim.trf, its hand path
deviation needs no k-d tree, its plot is a matplotlib Figure without pyplot), the log written
without a copy of each array, and the plot's lines thinned to what its pixels show.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

_SNIPPET = """
import json, sys, tempfile
from cpsim.cli import main
with tempfile.TemporaryDirectory() as d:
    code = main(["run", "hold", "--set", "run.duration_s=2.0", "--out", d])
print(json.dumps({"code": code, "modules": sorted(sys.modules)}))
"""

#: Modules a `cpsim run hold` must not import (scipy.linalg comes with numba, which asks it
#: for BLAS).
FORBIDDEN = ("scipy.optimize", "scipy.spatial", "matplotlib.pyplot")


def test_a_hold_run_imports_no_scipy_optimize_spatial_nor_pyplot():
    out = subprocess.run([sys.executable, "-c", _SNIPPET], check=True, capture_output=True,
                         text=True, timeout=300)
    res = json.loads(out.stdout.strip().splitlines()[-1])
    assert res["code"] == 0
    mods = set(res["modules"])
    assert {"cpsim.ik", "cpsim.trf", "matplotlib.figure"} <= mods  # the IK and plot ran
    assert not [m for m in FORBIDDEN if m in mods]


#: `cpsim run` as its own process (main() with the process's own argv), then its modules.
_OWN_PROCESS = """
import json, sys
from cpsim.cli import main
sys.argv = ["cpsim", *sys.argv[1:]]
code = main()
print(json.dumps({"code": code, "modules": sorted(sys.modules)}))
"""


@pytest.mark.parametrize("extra, opengl", [([], False), (["--video", "--width", "64",
                                                             "--height", "48"], True)])
def test_a_run_that_draws_no_frame_loads_no_opengl(tmp_path, extra, opengl):
    """With MUJOCO_GL=egl a `cpsim run` that renders nothing does not load EGL and PyOpenGL
    (~7 MB); with --video it does, and writes the video."""
    import os

    out = subprocess.run([sys.executable, "-c", _OWN_PROCESS, "run", "reach", "--set",
                          "run.duration_s=0.3", "--out", str(tmp_path / "r"), *extra],
                         check=True, capture_output=True, text=True, timeout=300,
                         env={**os.environ, "MUJOCO_GL": "egl"})
    res = json.loads(out.stdout.strip().splitlines()[-1])
    assert res["code"] == 0
    assert ("OpenGL" in res["modules"]) is opengl
    assert (tmp_path / "r" / "video.mp4").exists() is opengl


#: The same, then a frame's GL context in that process (a script that calls main() and goes on).
_THEN_RENDER = _OWN_PROCESS.replace("print(", """import os
from cpsim.render.backend import gl_context_class
backend = gl_context_class()[0]
print(json.dumps({"gl": os.environ.get("MUJOCO_GL"), "backend": backend}))
print(""")


def test_a_run_without_frames_leaves_mujoco_gl_as_it_found_it(tmp_path):
    """MUJOCO_GL=disable is for MuJoCo's import only: afterwards the variable is the user's
    again, so the process (or a child it starts) can still render."""
    import os

    out = subprocess.run([sys.executable, "-c", _THEN_RENDER, "run", "reach", "--set",
                          "run.duration_s=0.3", "--out", str(tmp_path / "r")],
                         check=True, capture_output=True, text=True, timeout=300,
                         env={**os.environ, "MUJOCO_GL": "egl"})
    gl = json.loads(out.stdout.strip().splitlines()[-2])
    assert gl == {"gl": "egl", "backend": "egl"}
    assert json.loads(out.stdout.strip().splitlines()[-1])["code"] == 0


def test_log_members_are_written_as_numpy_writes_them(tmp_path):
    """log.npz members are written from views of the arrays in slices (no whole-array copy);
    the bytes are np.lib.format.write_array's for every layout a log can hold, and load."""
    import io
    import zipfile

    import numpy as np

    from cpsim.sim.logfile import _WRITE_CHUNK, _write_npy

    rng = np.random.default_rng(0)
    arrays = {"c": rng.random((3 * _WRITE_CHUNK // 8 // 30 + 7, 30)),
              "fortran": np.asfortranarray(rng.random((300, 7))),
              "bool": rng.random((999, 30)) > 0.9, "empty": np.zeros((0, 3)),
              "scalar": np.float64(3.0), "ints": np.arange(5), "meta": np.array("x" * 30000),
              "strided": rng.random((50, 6))[:, ::2], "mocap": rng.random((20, 2, 3))}

    def member(write, arr):
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
            info = zipfile.ZipInfo("a.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            with zf.open(info, "w", force_zip64=True) as f:
                write(f, np.asanyarray(arr))
        return buf.getvalue()

    for name, arr in arrays.items():
        ours = member(_write_npy, arr)
        assert ours == member(lambda f, a: np.lib.format.write_array(f, a, allow_pickle=False),
                              arr), name
        (tmp_path / f"{name}.npz").write_bytes(ours)
        with np.load(tmp_path / f"{name}.npz") as z:
            np.testing.assert_array_equal(z["a"], arr)
            assert z["a"].dtype == np.asanyarray(arr).dtype


def test_plot_traces_keep_each_pixel_columns_extremes():
    """plot.png draws, per pixel column, a series' first, lowest, highest and last samples
    (matplotlib copied every sample of every line ~4 times): the column extremes and the ends
    survive, in time order; short or non-finite series are drawn whole."""
    import numpy as np

    from cpsim.plots import _shown

    rng = np.random.default_rng(1)
    columns = 50
    for n in (10001, 4 * columns + 1, 999_983):
        y = np.cumsum(rng.normal(size=n))
        y[rng.integers(n)] = 1e3  # a spike must show
        keep = _shown(y, columns)
        assert np.all(np.diff(keep) > 0) and keep[0] == 0 and keep[-1] == n - 1
        assert len(keep) <= 4 * columns < n
        size = -(-n // columns)
        for c in range(-(-n // size)):
            run = y[c * size:(c + 1) * size]
            kept = y[keep[(keep >= c * size) & (keep < (c + 1) * size)]]
            assert kept.min() == run.min() and kept.max() == run.max()
    assert _shown(np.arange(4.0 * columns), columns) == slice(None)
    assert _shown(np.r_[np.zeros(10000), np.nan], columns) == slice(None)


def test_path_deviation_without_a_kd_tree_is_exact():
    """hand_path_deviation_m orders and bounds the points by a near vertex found without
    scipy.spatial (cpsim.sim.metrics.near_vertices); the answer stays the brute-force one on
    paths longer than its chunks, with a held posture (a cluster of samples), a time lag and
    points far away."""
    import numpy as np

    from cpsim.sim.metrics import near_vertices, path_deviation

    def brute(path, ref):
        a, ab = ref[:-1], ref[1:] - ref[:-1]
        u = np.clip(np.einsum("pij,ij->pi", path[:, None] - a, ab)
                    / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0.0, 1.0)
        return float(np.sqrt(((a + u[..., None] * ab - path[:, None]) ** 2).sum(2))
                     .min(axis=1).max())

    rng = np.random.default_rng(2)
    t = np.linspace(0.0, 1.0, 700)[:, None]
    reach = np.hstack([np.sin(3 * t), np.cos(2 * t), t]) * np.minimum(t * 4, 1.0)  # then holds
    cases = [(reach + rng.normal(scale=0.01, size=reach.shape), reach),
             (np.roll(reach, 90, axis=0), reach),  # the same path, late
             (rng.random((300, 3)), reach), (reach[:1] + 0.1, reach), (reach, reach[:2])]
    for path, ref in cases:
        assert path_deviation(path, ref) == pytest.approx(brute(path, ref), rel=1e-12, abs=1e-15)
        v = near_vertices(path, ref)
        assert v.shape == (len(path),) and v.min() >= 0 and v.max() < len(ref)
