"""Loading scenarios: the built-in ones by name, YAML files by path, plain data, overrides.

Loading validates everything and raises ValueError naming the file and the dotted field
path, e.g. ``paper.yaml: planner.gamma: must be > 0, got -1.0``; :func:`with_overrides`
goes through the loader too::

    s = load_scenario("paper")
    s2 = with_overrides(s, **{"planner.gamma": 3e3, "control.law": "ibvs-mean"})
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np

from .scenario import Scenario
from .typed_yaml import from_data, printable, read_yaml


def builtin_scenarios() -> list[str]:
    """Names of the scenarios shipped in ivs_drake/scenario/builtin/*.yaml."""
    folder = resources.files("ivs_drake.scenario") / "builtin"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".yaml"))


def scenario_from_dict(data, source: str = "<dict>") -> Scenario:
    """Build and validate a Scenario from plain data; ValueError names source and field.
    numpy's floating-point warnings are off while it checks: a huge value that overflows
    there (a norm, a difference) is refused by the check, not reported twice."""
    with np.errstate(all="ignore"):
        return from_data(Scenario, data, source)


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a YAML file by path, or a built-in scenario by name (see builtin_scenarios()).
    A name that is both (a file ``paper`` in the current folder) reads the file
    (:func:`shadows_builtin` tells)."""
    if isinstance(name_or_path, str) and name_or_path in builtin_scenarios() \
            and not shadows_builtin(name_or_path):
        source = f"{name_or_path}.yaml"
        path = resources.files("ivs_drake.scenario") / "builtin" / source
    else:
        source = str(name_or_path)
        source = source if len(source) <= 200 else f"{source[:97]}...{source[-100:]}"
        path = Path(name_or_path)
        if not _exists(path) and path.suffix not in (".yaml", ".yml"):
            raise ValueError(f"{printable(source)}: neither a built-in scenario "
                             f"({', '.join(builtin_scenarios())}) nor a file")
    return scenario_from_dict(read_yaml(path, source), source)


def shadows_builtin(name: str) -> bool:
    """True when ``name`` is a built-in scenario's name and a file (anything but a folder)
    there too: :func:`load_scenario` reads the file."""
    return name in builtin_scenarios() and _exists(Path(name)) and not Path(name).is_dir()


def _exists(path: Path) -> bool:
    try:
        return path.exists() or path.is_symlink()
    except (OSError, ValueError):  # a name too long for the file system, a NUL byte
        return False


def with_overrides(scenario: Scenario, **dotted) -> Scenario:
    """A copy with fields replaced by dotted path ("planner.gamma", "target.parts.0.name").

    Goes through the typed loader, so values are type-checked and validated.
    """
    data = scenario.to_dict()
    for key, value in dotted.items():
        *head, last = key.split(".")
        node = data
        try:
            for part in head:
                node = node[int(part)] if isinstance(node, list) else node[part]
            if isinstance(node, list):
                node[int(last)] = value
            elif last in node:
                node[last] = value
            else:
                raise KeyError(last)
        except (KeyError, IndexError, ValueError, TypeError):
            raise ValueError(f"with_overrides: no field {key!r}") from None
    return scenario_from_dict(data, f"{scenario.name} (overrides)")
