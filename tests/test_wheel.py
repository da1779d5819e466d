"""cpsim installs as a package that carries its models and scenarios (no repository needed).

A wheel is built from this checkout and installed non-editable into a fresh virtual
environment; the dependencies come from the test environment through a path file (installing
them again would download hundreds of MB). From an empty directory, `cpsim list` and
`cpsim run hold` must work with the installed copy alone.
"""

from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    root = tmp_path_factory.mktemp("wheel")
    dist = root / "dist"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps",
                    "-w", str(dist), str(REPO)], check=True, capture_output=True)
    wheel = next(dist.glob("cpsim-*.whl"))
    env_dir = root / "venv"
    venv.EnvBuilder(with_pip=False).create(env_dir)
    py = env_dir / "bin" / "python"
    site = Path(subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()"
                                "['purelib'])"], check=True, capture_output=True, text=True)
                .stdout.strip())
    subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "-q",
                    "--no-deps", str(wheel)], check=True, capture_output=True)
    # The test environment's packages (with their own .pth files: pinocchio lives under
    # cmeel.prefix). Its editable cpsim finder goes to the end of sys.meta_path, after the
    # path finder, which finds the installed copy first (asserted below).
    (site / "deps.pth").write_text(
        f"import site; site.addsitedir({sysconfig.get_paths()['purelib']!r})\n")
    return env_dir, site, wheel


def _run(env_dir, cwd, *args):
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH",)}
    return subprocess.run([str(env_dir / "bin" / "cpsim"), *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=600)


def test_the_wheel_carries_models_scenarios_and_goldens(installed):
    import zipfile

    names = set(zipfile.ZipFile(installed[2]).namelist())
    for need in ("cpsim/data/models/db/db.xml", "cpsim/data/models/db/scene.xml",
                 "cpsim/data/scenarios/hold.toml", "cpsim/data/scenarios/golden/hold.json",
                 "cpsim/data/scenarios/sweeps/push_robustness.toml",
                 "cpsim/data/models/db/robot.toml", "cpsim/data/models/g1/robot.toml",
                 "cpsim/data/models/g1/scene.xml", "cpsim/data/scenarios/golden/g1/hold.json",
                 "cpsim/robots/scene_template.xml"):
        assert need in names, need


def test_installed_cpsim_lists_and_runs_from_an_empty_directory(installed, tmp_path):
    env_dir, site, _ = installed
    where = subprocess.run([str(env_dir / "bin" / "python"), "-c",
                            "import cpsim; print(cpsim.__file__)"], cwd=tmp_path,
                           capture_output=True, text=True, check=True).stdout.strip()
    assert where.startswith(str(site)), where  # the installed copy, not this checkout
    listed = _run(env_dir, tmp_path, "list")
    assert listed.returncode == 0, listed.stderr
    assert "hold " in listed.stdout and "reach " in listed.stdout
    ran = _run(env_dir, tmp_path, "run", "hold", "--out", "X")
    assert ran.returncode == 0, ran.stderr[-2000:]
    assert {"log.npz", "metrics.json", "plot.png"} <= {p.name for p in (tmp_path / "X").iterdir()}
    assert str(REPO) not in (tmp_path / "X" / "metrics.json").read_text()
