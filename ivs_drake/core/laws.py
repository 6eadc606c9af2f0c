"""The control laws' registry: the one place where a law's name meets its code.

A law is registered under a name with :func:`register_law`; the ideal loop, the Drake
controller system, the scenario files (``control.law``) and the command line
(``--controller``) then know it. Registering is one line next to the law's code::

    register_law("my-law", MyLaw, caption="my law")

``MyLaw(params)`` is called once per run with the run's
:class:`~ivs_drake.core.servo_law.ServoLaw` (``params.K`` (3, 3) the model intrinsics in
pixels, ``params.lambda_per_s`` the gain (1/s), ``params.d_star_est_m`` the estimate of d*
(m), ``params.s_goal`` (n, 2) the desired image s* (px), ``params.Z_goal`` (n,) its true
depths (m), ``params.reference_indices`` the marks on the reference plane Pi) and returns
an object with

- ``twist(s, reference, Z, X_DC_prior) -> T_c``: the camera twist (6,) = [v; w] in the
  camera frame C (m/s, rad/s) of a frame whose marks were all found: ``s`` (n, 2) the
  features (px); ``reference`` a :class:`~ivs_drake.core.servo_law.Reference` (s*(t),
  ds*/dt, rho*(t) of the planned trajectory when the law ``tracks_plan``, else the goal
  image held); ``Z`` (n,) the frame's TRUE depths (m) when the law ``uses_depths``, else
  None; ``X_DC_prior`` (4, 4) the displacement C in D the arm measures when the law
  ``uses_pose_prior`` and the run has an arm, else None. It raises :class:`LawFailure`
  when it cannot give a twist this frame (the run then stops with the status
  "reconstruction_failed" and the failure's message);
- optionally ``prepare(references)``: called once before the run with every reference
  the run will ask for (a law's models computed in one batch).

A frame with a mark missing never reaches the law: the twist is zero (the safe stop).
The built-in laws are registered by :func:`ivs_drake.core.builtin_laws.register` (one line
each), before any other; a law outside the package is a Python file that calls
:func:`register_law`, loaded with :func:`load_plugin` (``ivs-drake run --plugin FILE``);
docs/extending.md walks through one.
"""

from __future__ import annotations

import importlib.util
import re
import reprlib
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

#: A law's name: lower-case letters, digits, ".", "_" and "-", starting with a letter or
#: a digit (it names results folders and columns of a campaign's trials.csv).
NAME_PATTERN = re.compile(r"[a-z0-9][a-z0-9._-]{0,63}")


class LawFailure(Exception):
    """A law could not give a twist for this frame; the message says why (the run stops
    with the status "reconstruction_failed")."""


@dataclass(frozen=True)
class LawSpec:
    """A registered law.

    name: its name (the ``controller`` of a run). factory: ``factory(params) -> law`` (module
    docstring). tracks_plan: the run plans first (the paper's planner) and the law is given
    the planned trajectory s*(t); a run whose plan fails does not move. uses_depths: the
    law is given the frame's true depths Z (the classic IBVS baselines' most favourable
    case). uses_pose_prior: the law is given the displacement X_DC the arm measures.
    caption: how figure captions name it (e.g. "classic IBVS (current)"). description:
    one line for listings.
    """

    name: str
    factory: Callable
    tracks_plan: bool = False
    uses_depths: bool = False
    uses_pose_prior: bool = False
    caption: str = ""
    description: str = ""


_LAWS: dict[str, LawSpec] = {}
_BUILTIN: list[str] = []
_loading: list[bool] = []  # non-empty while the built-in laws register
_PLUGINS: dict[str, tuple[str, ...]] = {}  # a plugin file's resolved path -> its laws


def register_law(name: str, factory: Callable, *, tracks_plan: bool = False,
                 uses_depths: bool = False, uses_pose_prior: bool = False,
                 caption: str | None = None, description: str = "",
                 replace: bool = False) -> LawSpec:
    """Register the law ``factory`` under ``name`` (see the module docstring) and return its
    :class:`LawSpec`. ValueError for a name that is not a :data:`NAME_PATTERN` or a name
    already registered (unless ``replace``: a built-in law is never replaced); TypeError
    for a factory that is not callable."""
    if not (isinstance(name, str) and NAME_PATTERN.fullmatch(name)):
        raise ValueError(f"a law's name must be lower-case letters, digits, '.', '_' or '-' "
                         f"(at most 64), got {reprlib.repr(name)}")
    if not callable(factory):
        raise TypeError(f"law {name!r}: factory must be callable, got "
                         f"{type(factory).__name__}")
    _ensure_builtins()
    if name in _LAWS and (not replace or name in _BUILTIN):
        raise ValueError(f"law {name!r} is already registered")
    spec = LawSpec(name, factory, bool(tracks_plan), bool(uses_depths), bool(uses_pose_prior),
                   caption if caption is not None else f"the law {name!r}", str(description))
    _LAWS[name] = spec
    return spec


def unregister_law(name: str) -> None:
    """Forget the law ``name`` (one registered after the built-in laws, which stay);
    ValueError for a built-in law or an unknown name."""
    law_spec(name, "law")
    if name in _BUILTIN:
        raise ValueError(f"law {name!r} is built in: it cannot be unregistered")
    del _LAWS[name]
    for path, names in list(_PLUGINS.items()):
        left = tuple(other for other in names if other != name)
        if left:
            _PLUGINS[path] = left
        else:  # load_plugin imports the file again
            del _PLUGINS[path]


def _ensure_builtins() -> None:
    """Register the built-in laws, once, before any other (on the registry's first use)."""
    if _BUILTIN or _loading:
        return
    from .builtin_laws import register

    _loading.append(True)
    try:
        register(register_law)
    finally:
        _loading.clear()
    _BUILTIN.extend(_LAWS)


def law_names() -> tuple[str, ...]:
    """Every registered law's name: the built-in ones, then the others in the order they
    were registered."""
    _ensure_builtins()
    return tuple(_LAWS)


def builtin_law_names() -> tuple[str, ...]:
    """The names of the laws of :mod:`ivs_drake.core.builtin_laws`."""
    _ensure_builtins()
    return tuple(_BUILTIN)


def law_spec(name: str, what: str = "controller") -> LawSpec:
    """The :class:`LawSpec` of the law ``name``; ValueError "WHAT must be one of 'planned',
    ..., got NAME" when no law of that name is registered."""
    _ensure_builtins()
    if isinstance(name, str) and name in _LAWS:
        return _LAWS[name]
    choices = ", ".join(repr(option) for option in _LAWS)
    raise ValueError(f"{what} must be one of {choices}, got {reprlib.repr(name)}")


def load_plugin(path) -> tuple[str, ...]:
    """Import the Python file ``path`` (which registers laws with :func:`register_law`)
    and return the names of the laws it registered. ValueError, one line naming the file,
    when it is missing, cannot be imported (its error's type and message) or registers no
    law. A file already loaded is not imported again (the laws it registered then)."""
    _ensure_builtins()
    path = Path(path).expanduser()
    key = str(path.resolve()) if path.exists() else str(path)
    if key in _PLUGINS:
        return _PLUGINS[key]
    if not path.is_file():
        raise ValueError(f"{path}: no such plugin file")
    before = set(_LAWS)
    module_name = f"ivs_drake_plugin_{len(_PLUGINS)}_{re.sub(r'[^0-9A-Za-z_]', '_', path.stem)}"
    spec = importlib.util.spec_from_file_location(module_name, path)
    if spec is None or spec.loader is None:
        raise ValueError(f"{path}: not a Python file")
    module = importlib.util.module_from_spec(spec)
    sys.modules[module_name] = module
    try:
        spec.loader.exec_module(module)
    except Exception as error:  # noqa: BLE001 (any error of a user's file: one line)
        sys.modules.pop(module_name, None)
        for name in set(_LAWS) - before:  # a half-imported file registers nothing
            del _LAWS[name]
        why = " ".join(str(error).split()) or "(no message)"
        raise ValueError(f"{path}: the plugin failed to load: {type(error).__name__}: "
                         f"{why}") from None
    added = tuple(name for name in _LAWS if name not in before)
    if not added:
        raise ValueError(f"{path}: registers no law (call ivs_drake.core.laws.register_law)")
    _PLUGINS[key] = added
    return added

