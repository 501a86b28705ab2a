"""The built wheel works on its own: shipped layouts and schemas come from inside the package.

Builds the wheel offline (hatchling, no build isolation), installs it non-editable (no deps)
into a fresh venv that sees this environment's third-party packages through a ``.pth`` line, and
runs ``snap-behav layouts list`` from an unrelated folder.
"""

from __future__ import annotations

import os
import site
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

pytest.importorskip("hatchling")


def run(cmd, **kw):
    proc = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kw)
    assert proc.returncode == 0, f"{cmd}\n{proc.stdout}\n{proc.stderr}"
    return proc.stdout


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("wheel")
    dist = tmp / "dist"
    run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--no-index",
         "-q", "-w", dist, ROOT])
    wheel = next(dist.glob("snap_behav-*.whl"))
    venv = tmp / "venv"
    run([sys.executable, "-m", "venv", "--without-pip", venv])
    py = venv / "bin" / "python"
    purelib = Path(run([py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"])
                   .strip())
    # third-party packages of this environment, after the venv's own site-packages
    here = {sysconfig.get_paths()["purelib"], *site.getsitepackages()}
    (purelib / "outer_env.pth").write_text("\n".join(sorted(here)) + "\n")
    run([sys.executable, "-m", "pip", "--python", py, "install", "--no-deps", "--no-index", "-q",
         wheel])
    return venv, wheel


def clean_env():
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "VIRTUAL_ENV"))}
    return env


def test_wheel_installs_and_lists_layouts_from_another_folder(installed, tmp_path):
    """One test (one wheel build per run): contents of the wheel, then the installed command."""
    import zipfile

    venv, wheel = installed
    names = set(zipfile.ZipFile(wheel).namelist())
    for layout in ("fourroom", "antmaze", "deepmind", "fep"):
        assert f"snap_behav/_data/layouts/{layout}/layout.txt" in names
        assert f"snap_behav/_data/layouts/{layout}/tasks.yaml" in names
    for schema in ("trajectories", "trials", "ascii-layout", "geojson-layout", "tasks"):
        assert f"snap_behav/_data/schemas/{schema}.schema.json" in names
    where = run([venv / "bin" / "python", "-c",
                 "import snap_behav, snap_behav.resources as r; print(snap_behav.__file__); "
                 "print(r.resource_dir('layouts'))"], cwd=tmp_path, env=clean_env())
    module, layouts = where.split()
    assert Path(module).is_relative_to(venv) and Path(layouts).is_relative_to(venv)
    out = run([venv / "bin" / "snap-behav", "layouts", "list"], cwd=tmp_path, env=clean_env())
    names = {ln.split()[0] for ln in out.splitlines() if ln.strip()}
    assert names >= {"fourroom", "antmaze", "deepmind", "fep"}
