"""The scenario's ``run`` section, and the run options that override a scenario.

A run is made from its scenario alone: how the camera is simulated (``run.mode``), the
control law (``control.law``), the planner's potentials and stages (``planner.potentials``,
``planner.method``) and the true camera's render engine and label image
(``truth.renderer``, ``truth.label_image``) are scenario fields. The command line's options
and the Python API's keyword arguments (``run_drake(scenario, mode=..., controller=...)``,
``preview_task(scenario, potentials=...)``) are overrides of those fields, applied once by
:func:`apply_run_options`, which validates them; the layers below read the scenario.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from ..core.laws import law_spec
from .choices import MODES, PLANNERS, POTENTIALS, RENDERERS, Mode, check_option
from .typed_yaml import FieldError, short


@dataclass(frozen=True)
class RunConfig:
    """How a Drake run simulates the camera.

    mode: "rendered" (the default: the true camera's images rendered by Drake's RgbdSensor,
    the marks found in them by the OpenCV feature extractor) or "ideal" (the IdealCamera:
    exact projections, ray-cast occlusion; no renderer). The run's record (metrics.json's
    and timeseries' ``mode``) says the same word.
    """

    mode: Mode = "rendered"

    def __post_init__(self):
        if self.mode not in MODES:
            raise FieldError("mode", f"must be one of {', '.join(map(repr, MODES))}, got "
                             f"{short(self.mode)}")


#: The run options and the scenario field each one overrides.
RUN_OPTIONS = {"mode": ("run", "mode"), "controller": ("control", "law"),
               "potentials": ("planner", "potentials"), "planner": ("planner", "method"),
               "renderer": ("truth", "renderer"), "label_image": ("truth", "label_image")}


def apply_run_options(scenario, *, prefix: str = "", **options):
    """The scenario with the run options given (None: the scenario's own) written into
    their fields (:data:`RUN_OPTIONS`): mode -> run.mode, controller -> control.law,
    potentials -> planner.potentials, planner -> planner.method, renderer ->
    truth.renderer, label_image -> truth.label_image. The same scenario when no option
    changes a field. ValueError for an unknown value (:func:`check_run_options`)."""
    given = check_run_options(prefix=prefix, **options)
    sections = {}
    for option, value in given.items():
        section, field = RUN_OPTIONS[option]
        if value is not None and getattr(getattr(scenario, section), field) != value:
            sections.setdefault(section, {})[field] = value
    if not sections:
        return scenario
    return replace(scenario, **{section: replace(getattr(scenario, section), **fields)
                                for section, fields in sections.items()})


def check_run_options(*, mode: str | None = None, controller: str | None = None,
                      potentials: str | None = None, planner: str | None = None,
                      renderer: str | None = None, label_image: bool | None = None,
                      prefix: str = "") -> dict:
    """{option: value} of the run options (:func:`apply_run_options`), each None or a
    known value; else ValueError "PREFIX+OPTION must be one of ..., got VALUE" (``prefix``
    "--" on the command line). A controller is any registered law
    (:func:`ivs_drake.core.laws.law_spec`, plugins' included)."""

    def name(option: str) -> str:
        return prefix + option

    check_option(name("mode"), mode, (None, *MODES))
    if controller is not None:
        law_spec(controller, name("controller"))
    check_option(name("potentials"), potentials, (None, *POTENTIALS))
    check_option(name("planner"), planner, (None, *PLANNERS))
    check_option(name("renderer"), renderer, (None, *RENDERERS))
    if label_image is not None and not isinstance(label_image, bool):
        raise ValueError(f"{name('label_image')} must be a bool, got {short(label_image)}")
    return {"mode": mode, "controller": controller, "potentials": potentials,
            "planner": planner, "renderer": renderer, "label_image": label_image}
