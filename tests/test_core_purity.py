"""The numerical core must never import pydrake (checked in a fresh interpreter)."""

import subprocess
import sys


def test_core_does_not_import_pydrake():
    code = (
        "import sys, importlib, pkgutil, ivs_drake.core as core\n"
        "for m in pkgutil.walk_packages(core.__path__, 'ivs_drake.core.'):\n"
        "    importlib.import_module(m.name)\n"
        "import ivs_drake.scenario\n"
        "bad = [m for m in sys.modules if m.split('.')[0] == 'pydrake']\n"
        "assert not bad, bad\n"
        "print(len([m for m in sys.modules if m.startswith('ivs_drake.core')]))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stderr
    assert int(out.stdout.strip()) >= 5  # the core's modules were really imported
