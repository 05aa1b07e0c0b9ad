"""The built wheel carries the bundled sites: installed into a fresh venv, outside the
repository, ``v2i2v simulate --site tokushima`` runs.

The wheel is built from a copy of the sources without build isolation (no network) and
installed with ``--no-deps``; the venv sees the project venv's dependencies (SUMO, numpy, ...)
through a ``.pth`` line, so nothing is downloaded.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
SOURCES = ("pyproject.toml", "setup.py", "MANIFEST.in", "README.md", "v2i2v", "networks")


def sh(*cmd, cwd: Path) -> subprocess.CompletedProcess:
    res = subprocess.run([str(c) for c in cmd], cwd=cwd, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, f"{' '.join(map(str, cmd))}\n{res.stdout}\n{res.stderr}"
    return res


def test_wheel_installed_outside_the_repository_runs_a_bundled_site(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    for name in SOURCES:
        path = ROOT / name
        if path.is_dir():
            shutil.copytree(path, src / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        else:
            shutil.copy2(path, src / name)
    sh(sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation", "-w", tmp_path / "dist", src,
       cwd=tmp_path)
    wheel = next((tmp_path / "dist").glob("v2i2v-*.whl"))

    venv = tmp_path / "venv"
    sh(sys.executable, "-m", "venv", "--without-pip", venv, cwd=tmp_path)
    python = venv / "bin" / "python"
    sh(sys.executable, "-m", "pip", "--python", python, "install", "-q", "--no-deps", "--no-index", wheel, cwd=tmp_path)
    purelib = Path(sh(python, "-c", "import sysconfig; print(sysconfig.get_path('purelib'))", cwd=tmp_path).stdout.strip())
    (purelib / "project_dependencies.pth").write_text(sysconfig.get_path("purelib") + "\n")

    work = tmp_path / "elsewhere"
    work.mkdir()
    where = sh(python, "-c", "import v2i2v, v2i2v.sites.site as s; print(v2i2v.__file__); print(s.NETWORKS_DIR)",
               cwd=work).stdout.split()
    assert all(Path(p).is_relative_to(venv) for p in where), where  # the installed copy, sites included
    assert "tokushima" in sh(venv / "bin" / "v2i2v", "sites", cwd=work).stdout
    sh(python, "-m", "v2i2v", "--version", cwd=work)
    sh(venv / "bin" / "v2i2v", "simulate", "--site", "tokushima", "--controller", "rule", "--passages", "1",
       "--out", "run", cwd=work)
    assert len(pd.read_parquet(work / "run" / "passages.parquet")) == 1
