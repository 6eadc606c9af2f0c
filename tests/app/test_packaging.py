"""The built wheel carries everything a run needs (the arm model, the scenarios), and runs
from outside the checkout. .ci/run does the same in a fresh venv with
every dependency installed from the wheel's metadata."""

import json
import os
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def test_the_listed_packages_are_the_tree_and_models():
    setuptools = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    in_tree = {".".join(init.parent.relative_to(ROOT).parts)
               for init in (ROOT / "ivs_drake").rglob("__init__.py")}
    assert set(setuptools["packages"]) == in_tree | {"ivs_drake.models"}
    assert setuptools["package-dir"] == {"ivs_drake.models": "models"}
    assert (ROOT / "models" / "ur5e.urdf").is_file()  # the model stays at the top level


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    """The wheel, built from a copy of the sources (no build/ written into the checkout)."""
    src = tmp_path_factory.mktemp("src")
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info")
    for name in ("ivs_drake", "models"):
        shutil.copytree(ROOT / name, src / name, ignore=ignore)
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, src / name)
    dist = tmp_path_factory.mktemp("dist")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", str(src), "-w",
                    str(dist)], check=True, capture_output=True, timeout=300)
    (path,) = dist.glob("ivs_drake-*.whl")
    return path


def test_the_wheel_holds_the_arm_and_the_scenarios(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    assert "ivs_drake/models/ur5e.urdf" in names
    assert {"ivs_drake/scenario/builtin/paper.yaml", "ivs_drake/drake/arm.py"} <= names
    assert not any(name.startswith("models/") for name in names)  # no top-level "models"


def test_the_installed_wheel_runs_from_outside_the_checkout(wheel, tmp_path):
    site = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target",
                    str(site), str(wheel)], check=True, capture_output=True, timeout=300)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {**os.environ, "PYTHONPATH": str(site)}  # ahead of the editable install
    code = "import ivs_drake.drake.arm as a; print(a.__file__); print(a.UR5E_URDF)"
    where = subprocess.run([sys.executable, "-c", code], cwd=elsewhere, env=env,
                           capture_output=True, text=True, check=True, timeout=120).stdout.split()
    assert all(Path(p).is_relative_to(site) for p in where), where
    out = subprocess.run([sys.executable, "-m", "ivs_drake", "run", "paper", "--mode", "ideal",
                          "--out", str(tmp_path / "run")], cwd=elsewhere, env=env,
                         capture_output=True, text=True, timeout=300, check=False)
    assert out.returncode == 0, out.stderr[-2000:]
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["run"]["status"] == "converged"
