"""Random initial camera poses around a scenario's initial pose.

The distribution of a candidate pose X_TC (frame T: the target; C: the camera, +z its
optical axis), every range a field of PoseRanges (CLI: --radius-m, --tilt-deg, --roll-deg,
--max-attempts), recorded in campaign.json:

1. Position: p_TC = p_TC_initial + radius_m * u, u uniform in the unit ball (uniform in
   volume), p_TC_initial the scenario's initial camera position.
2. Optical axis: the unit direction from p_TC to the centroid of the marks, tilted by an
   angle tilt uniform on the spherical cap of half-angle tilt_deg (cos(tilt) uniform in
   [cos(tilt_deg), 1]), i.e. a rotation about an axis perpendicular to the look-at
   direction whose azimuth is uniform in [0, 2 pi).
3. Roll: the camera frame of ivs_drake.core.pose.look_at along that axis (image "down",
   +y, as close as possible to T's +y; in paper.yaml, where R_TD = I, the desired
   camera's), then rotated about its optical axis by roll uniform in [-roll_deg, roll_deg].
   With ``stratify_roll`` (CLI: --stratify-roll), |roll| is cut into bins of
   :data:`ROLL_BIN_DEG` up to roll_deg (:func:`roll_bins`: 0-45, 45-90, 90-135, 135-170 by
   default); trial i draws in bin i mod (number of bins), its |roll| uniform in the bin
   and its sign + or - with probability 1/2 (:func:`trial_roll_bin`), and its redraws stay
   in that bin: a campaign has the same number of valid trials in every bin (within one).

A candidate is redrawn, up to max_attempts candidates per trial, when the scenario loader
refuses it (a mark behind the model camera or outside its image, a plate seen from its
back), or when a TRUE camera it is judged with does not show every mark whole in its first
image (a mark hidden by the target, or its disk cut by the image border:
:func:`ivs_drake.servo.true_camera.seen_whole`, without pixel noise). A trial is an experiment a
lab could start: no method can start from such an image, and a rendered camera does not
find the cut mark. The true cameras judged with (``truths``, :class:`TruthConfig`: focal
scale, principal point, mount) are the scenario's own (scenario.truth) without a sweep, and
with a sweep those of EVERY level of the sweep (:func:`.sweeps.judging_truths`): a sweep's
levels then replay the same poses, each one a pose every level's camera can start from.
Accepted poses follow the distribution above conditioned on validity: since refusals are
more frequent at some rolls (large rolls put marks near the image corners), the accepted
rolls are not uniform (summary.md compares their bins with the uniform draw's). The
number of redraws and the kind of each refusal (:data:`REDRAW_REASONS`) are reported per
trial.

Seeding (the same pose and noise whatever process runs trial i, in any order): the
candidates of trial i of a campaign of seed S come from ``numpy.random.default_rng([S, i,
0])``; the scenario's pixel-noise seed (``noise_seed``) of that trial is the first 32-bit
word of ``SeedSequence([S, i, 1])``. Every controller of a trial starts from the same pose
with the same noise.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from typing import NamedTuple

import numpy as np

from ..core.pose import look_at
from ..core.rotation import rotation_from_thetau, thetau_from_rotation
from ..scenario import Scenario, TruthConfig, with_overrides
from ..servo.true_camera import TrueCamera, seen_whole

#: The most obstacles a trial may draw (PoseRanges.obstacles).
MAX_OBSTACLES = 10
#: Width of the |roll| bins (deg) of --stratify-roll and of summary.md's tables.
ROLL_BIN_DEG = 45.0

#: Why a candidate pose was refused, by kind (the keys are the names recorded in
#: trials.csv's redraw_reasons): the scenario loader's refusals (the model camera, in the
#: order the loader checks them), then the true camera's (seen_whole).
REDRAW_REASONS = {
    "behind_camera": "loader: a mark behind the model camera",
    "outside_image": "loader: a mark's centre projected outside the model camera's image",
    "back_of_plate": "loader: the camera sees the back of a plate",
    "loader_other": "loader: another refusal (e.g. a rotation that does not round-trip)",
    "hidden": "true camera: a mark hidden by the target (or behind the true camera)",
    "cut_by_border": "true camera: a mark's disk not whole inside the image",
}
#: The loader's message of each loader refusal kind (ivs_drake.scenario's validation).
_LOADER_MESSAGES = (("behind_camera", "behind the camera"),
                    ("outside_image", "project outside the image"),
                    ("back_of_plate", "sees the back of"))


class NoValidPose(ValueError):
    """Every candidate of a trial was refused; ``refusals``: their kinds, in order."""

    def __init__(self, message: str, refusals: tuple[str, ...]):
        super().__init__(message)
        self.refusals = refusals


@dataclass(frozen=True)
class PoseRanges:
    """The ranges of the initial-pose distribution (see the module docstring).

    radius_m: radius of the ball of camera positions around p_TC_initial (metres, >= 0).
    tilt_deg: largest angle of the optical axis to the look-at direction ([0, 90)).
    roll_deg: largest rotation about the optical axis ([0, 180]).
    max_attempts: candidates drawn per trial before giving up (>= 1).
    stratify_roll: draw every trial's |roll| in its bin (:func:`trial_roll_bin`) instead
    of uniform in [-roll_deg, roll_deg].
    obstacles: obstacles drawn into each trial's workcell where they matter (0 to
    MAX_OBSTACLES; CLI: --obstacles; :mod:`ivs_drake.drake.obstacle_draws`).
    """

    radius_m: float = 0.05
    tilt_deg: float = 5.0
    roll_deg: float = 170.0
    max_attempts: int = 100
    stratify_roll: bool = False
    obstacles: int = 0

    def __post_init__(self):
        for name, low, high in (("radius_m", 0.0, math.inf), ("tilt_deg", 0.0, 90.0),
                                ("roll_deg", 0.0, 180.0)):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value)
                    and low <= value <= high) or (name == "tilt_deg" and value == high):
                bound = " and < 90" if name == "tilt_deg" else \
                    f" and <= {high}" if math.isfinite(high) else ""
                raise ValueError(f"{name} must be finite, >= {low}{bound}, got {value!r}")
        if not (isinstance(self.max_attempts, int) and self.max_attempts >= 1):
            raise ValueError(f"max_attempts must be an int >= 1, got {self.max_attempts!r}")
        if not (isinstance(self.obstacles, int) and not isinstance(self.obstacles, bool)
                and 0 <= self.obstacles <= MAX_OBSTACLES):
            raise ValueError(f"obstacles must be an int in [0, {MAX_OBSTACLES}], got "
                             f"{self.obstacles!r}")
        if not isinstance(self.stratify_roll, bool):
            raise ValueError(  # noqa: TRY004 (bad input is a ValueError here)
                f"stratify_roll must be a bool, got {self.stratify_roll!r}")

    def to_dict(self) -> dict:
        return asdict(self)


class DrawnPose(NamedTuple):
    """An accepted initial pose: X_TC (4, 4) in T; the drawn offset_m = |p_TC -
    p_TC_initial|, tilt_deg and roll_deg; redraws: candidates refused before it;
    refusals: the kind (a key of :data:`REDRAW_REASONS`) of each, in order; obstacles: the
    placement ("sight" or "arm") of each obstacle drawn for the trial."""

    X_TC: np.ndarray
    offset_m: float
    tilt_deg: float
    roll_deg: float
    redraws: int
    refusals: tuple[str, ...] = ()
    obstacles: tuple[str, ...] = ()


def roll_bins(roll_deg: float, width_deg: float = ROLL_BIN_DEG) -> list[tuple[float, float]]:
    """The |roll| bins (lo_deg, hi_deg) of [0, roll_deg], ``width_deg`` wide (the last one
    cut at roll_deg; [(0, 0)] when roll_deg is 0)."""
    if roll_deg <= 0:
        return [(0.0, 0.0)]
    count = math.ceil(roll_deg / width_deg - 1e-12)
    return [(k * width_deg, min((k + 1) * width_deg, roll_deg)) for k in range(count)]


def trial_roll_bin(trial: int, ranges: PoseRanges) -> tuple[float, float] | None:
    """The |roll| bin (lo_deg, hi_deg) trial ``trial`` draws in with ``stratify_roll``
    (bin trial mod the number of :func:`roll_bins`), None without."""
    if not ranges.stratify_roll:
        return None
    bins = roll_bins(ranges.roll_deg)
    return bins[_seed_word(trial, "trial") % len(bins)]


def trial_rng(seed: int, trial: int) -> np.random.Generator:
    """The generator of trial ``trial``'s candidate poses in a campaign of seed ``seed``."""
    return np.random.default_rng([_seed_word(seed, "seed"), _seed_word(trial, "trial"), 0])


def trial_noise_seed(seed: int, trial: int) -> int:
    """The scenario ``noise_seed`` of trial ``trial`` (pixel noise, when noise_px > 0)."""
    words = np.random.SeedSequence([_seed_word(seed, "seed"), _seed_word(trial, "trial"), 1])
    return int(words.generate_state(1)[0])


def draw_candidate(rng: np.random.Generator, p_TC0, p_T_aim, ranges: PoseRanges,
                   roll_bin: tuple[float, float] | None = None):
    """One candidate of the distribution, unchecked: (X_TC (4, 4), offset_m, tilt_deg,
    roll_deg). p_TC0 (3,): the centre of the positions; p_T_aim (3,): the look-at point;
    roll_bin: (lo_deg, hi_deg) of |roll| (None: roll uniform in +-ranges.roll_deg)."""
    direction = rng.normal(size=3)
    direction /= np.linalg.norm(direction)
    offset_m = ranges.radius_m * rng.random() ** (1.0 / 3.0)
    p_TC = np.asarray(p_TC0, dtype=float) + offset_m * direction
    axis = np.asarray(p_T_aim, dtype=float) - p_TC
    axis /= np.linalg.norm(axis)
    cos_tilt = 1.0 - rng.random() * (1.0 - math.cos(math.radians(ranges.tilt_deg)))
    azimuth = rng.uniform(0.0, 2.0 * math.pi)
    e1, e2 = _perpendicular_basis(axis)
    sin_tilt = math.sqrt(max(0.0, 1.0 - cos_tilt**2))
    z_C = cos_tilt * axis + sin_tilt * (math.cos(azimuth) * e1 + math.sin(azimuth) * e2)
    if roll_bin is None:
        roll_deg = rng.uniform(-ranges.roll_deg, ranges.roll_deg)
    else:  # |u| uniform in [0, 1), its sign + or - with probability 1/2
        u = rng.uniform(-1.0, 1.0)
        roll_deg = math.copysign(roll_bin[0] + abs(u) * (roll_bin[1] - roll_bin[0]), u)
    X_TC = look_at(p_TC, p_TC + z_C, roll_rad=math.radians(roll_deg))
    return X_TC, offset_m, math.degrees(math.acos(min(1.0, cos_tilt))), roll_deg


def draw_initial_pose(scenario: Scenario, rng: np.random.Generator, ranges: PoseRanges,
                      truths=None, roll_bin=None) -> tuple[Scenario, DrawnPose]:
    """The scenario with a random initial pose the loader accepts and whose first image
    every true camera of ``truths`` (TruthConfig's; None: (scenario.truth,)) shows whole,
    and that pose (see the module docstring); roll_bin: as :func:`draw_candidate`'s.

    Raises NoValidPose (a ValueError) when max_attempts candidates were all refused (with
    the last reason, and the kinds of the refusals).
    """
    p_TC0 = scenario.X_TC_initial()[:3, 3]
    aim = scenario.p_TM().mean(axis=0)
    cameras = _judging_cameras(scenario, truths)
    reason, refusals = "", []
    for attempt in range(ranges.max_attempts):
        try:
            X_TC, offset_m, tilt_deg, roll_deg = draw_candidate(rng, p_TC0, aim, ranges,
                                                                roll_bin)
            drawn = with_pose(scenario, X_TC)
        except ValueError as error:
            reason = str(error).splitlines()[0]
            refusals.append(loader_refusal_kind(reason))
            continue
        kind, reason = _first_image_refusal(cameras, scenario.mark_ids(),
                                            drawn.X_TC_initial())
        if reason:
            refusals.append(kind)
            continue
        return drawn, DrawnPose(drawn.X_TC_initial(), offset_m, tilt_deg, roll_deg, attempt,
                                tuple(refusals))
    raise NoValidPose(f"no valid initial pose in {ranges.max_attempts} attempts "
                      f"(last refusal: {reason})", tuple(refusals))


def loader_refusal_kind(message: str) -> str:
    """The kind (a key of :data:`REDRAW_REASONS`) of the loader's refusal ``message``."""
    return next((kind for kind, text in _LOADER_MESSAGES if text in message), "loader_other")


def reason_counts(refusals) -> dict[str, int]:
    """{kind: count} of refusal kinds, in :data:`REDRAW_REASONS` order (unknown kinds
    after them), only the kinds that occur."""
    order = list(REDRAW_REASONS)
    counts: dict[str, int] = {}
    for kind in refusals:
        counts[kind] = counts.get(kind, 0) + 1
    return dict(sorted(counts.items(), key=lambda item: (
        order.index(item[0]) if item[0] in order else len(order), item[0])))


def reasons_text(refusals) -> str | None:
    """The redraw_reasons cell of refusal kinds, e.g. "outside_image:3;hidden:1" (None:
    no refusal); :func:`reasons_of` reads it back."""
    counts = reason_counts(refusals)
    return ";".join(f"{kind}:{count}" for kind, count in counts.items()) or None


def reasons_of(text: str | None) -> dict[str, int]:
    """{kind: count} of a redraw_reasons cell (None or '': {})."""
    pairs = (item.rsplit(":", 1) for item in (text or "").split(";") if item)
    return {kind: int(count) for kind, count in pairs}


def trial_scenario(scenario: Scenario, seed: int, trial: int, ranges: PoseRanges,
                   truths=None) -> tuple[Scenario, DrawnPose]:
    """Trial ``trial``'s scenario (drawn initial pose, its noise_seed and, with
    ranges.obstacles, its drawn obstacles) and the pose;
    ``truths``: the true cameras its first image is judged with (:func:`draw_initial_pose`)."""
    drawn, pose = draw_initial_pose(scenario, trial_rng(seed, trial), ranges, truths,
                                    trial_roll_bin(trial, ranges))
    if ranges.obstacles:
        from ..drake.obstacle_draws import with_drawn_obstacles

        drawn, placements = with_drawn_obstacles(drawn, seed, trial, ranges.obstacles)
        pose = pose._replace(obstacles=tuple(placements))
    return with_overrides(drawn, noise_seed=trial_noise_seed(seed, trial)), pose


def with_pose(scenario: Scenario, X_TC) -> Scenario:
    """The scenario with X_TC_initial = X_TC (4, 4), validated by the loader."""
    thetau = thetau_from_rotation(X_TC[:3, :3])
    if not np.allclose(rotation_from_thetau(thetau), X_TC[:3, :3], atol=1e-9):
        raise ValueError("with_pose: X_TC's rotation does not round-trip through theta*u")
    return with_overrides(scenario, **{
        "poses.X_TC_initial.translation_m": [float(x) for x in X_TC[:3, 3]],
        "poses.X_TC_initial.thetau_rad": [float(x) for x in thetau]})


def _judging_cameras(scenario: Scenario, truths) -> list[tuple[TruthConfig, TrueCamera]]:
    """(truth, its TrueCamera) per true camera of ``truths`` (None: the
    scenario's own); ValueError when ``truths`` is empty or holds something else."""
    truths = (scenario.truth,) if truths is None else tuple(truths)
    if not truths or not all(isinstance(truth, TruthConfig) for truth in truths):
        raise ValueError(f"truths: a non-empty sequence of TruthConfig, got {truths!r}")
    return [(truth, TrueCamera(replace(scenario, truth=truth)))
            for truth in truths]


def _first_image_refusal(cameras, mark_ids, X_TC) -> tuple[str, str]:
    """('', '') when every camera of ``cameras`` (:func:`_judging_cameras`) shows every
    mark whole from the nominal camera pose X_TC (4, 4), else (kind, why not) of the first
    that does not: kind "hidden" when a mark it cuts is hidden or behind it, else
    "cut_by_border" (:data:`REDRAW_REASONS`)."""
    for truth, camera in cameras:
        view = camera.view(X_TC)
        cut = ~seen_whole(view)
        if cut.any():
            hidden = np.any(cut & (view.hidden | (view.depth <= 0)))
            why = (f"marks {[mark_ids[j] for j in np.flatnonzero(cut)]} not seen whole by "
                   f"the true camera {_truth_label(truth)}")
            return "hidden" if hidden else "cut_by_border", why
    return "", ""


def _truth_label(truth: TruthConfig) -> str:
    """The fields of a TruthConfig by which the true camera differs from the model, e.g.
    'focal_scale 1.1', or 'of the model' for none (label_image is not the camera's)."""
    changed = [f"{name} {value}" for name, value in asdict(truth).items()
               if value != asdict(TruthConfig())[name] and name != "label_image"]
    return ", ".join(changed) or "of the model"


def _perpendicular_basis(axis) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors (3,) completing the unit ``axis`` to a right-handed basis."""
    helper = np.eye(3)[int(np.argmin(np.abs(axis)))]
    e1 = np.cross(axis, helper)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(axis, e1)


def _seed_word(value, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise ValueError(f"{name} must be an int >= 0, got {value!r}")
    return int(value)
