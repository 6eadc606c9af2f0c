"""The numerical core must never import pydrake (checked in a fresh interpreter)."""

import subprocess
import sys
from pathlib import Path

NO_PYDRAKE = ("bad = [m for m in sys.modules if m.split('.')[0] == 'pydrake']\n"
              "assert not bad, bad\n")


def _fresh(code: str) -> list[str]:
    """Run ``code`` then the no-pydrake assertion in a new interpreter; its printed lines."""
    out = subprocess.run([sys.executable, "-c", code + NO_PYDRAKE], capture_output=True,
                         text=True, check=False)
    assert out.returncode == 0, out.stderr
    return out.stdout.split()


def test_core_does_not_import_pydrake():
    printed = _fresh(
        "import sys, importlib, pkgutil, ivs_drake.core as core\n"
        "for m in pkgutil.walk_packages(core.__path__, 'ivs_drake.core.'):\n"
        "    importlib.import_module(m.name)\n"
        "import ivs_drake.scenario\n"
        "print(len([m for m in sys.modules if m.startswith('ivs_drake.core')]))\n")
    assert int(printed[0]) >= 5  # the core's modules were really imported


def test_the_core_tests_run_without_pydrake():
    """The core's own tests (this folder) run where Drake is not installed: importing them,
    and the fixtures they share, imports no pydrake module."""
    folder = Path(__file__).parent
    printed = _fresh(
        "import importlib.util, pathlib, sys\n"
        f"sys.path[:0] = [{str(folder)!r}, {str(folder.parent)!r}]\n"
        "import conftest\n"
        f"for path in sorted(pathlib.Path({str(folder)!r}).glob('test_*.py')):\n"
        "    spec = importlib.util.spec_from_file_location(path.stem, path)\n"
        "    spec.loader.exec_module(importlib.util.module_from_spec(spec))\n"
        "    print(path.stem)\n")
    assert len(printed) == len(list(folder.glob("test_*.py")))  # each one imported
