"""The global planning stage: RRT-Connect in Y = [t; theta*u], then shortcuts and smoothing.

Used when the paper's potential field (stage one, :mod:`.planner`) stalls, diverges, times
out, or returns a path that fails a constraint or the arm's joint-path check. Like stage one
it knows only the reconstruction: a configuration is valid when the image predicted there
(eqs. 13-16) meets every :mod:`.path_constraints` constraint, and a straight segment between
two configurations is valid when it does when checked densely (no mark moving more than
check_step_px between two samples).

Algorithm (docs/method.md, "The global stage"):

1. RRT-Connect (Kuffner & LaValle, 2000) between a start tree and a goal tree rooted at
   Y = 0. The start tree has two roots, Y_i and its other form [t_i; (theta - 2 pi) u] (the
   same pose, the rotation taken the other way round), so that a path may turn either way.
   Samples: t uniform in a box around the start and the goal; the rotation, with
   probability look_at_fraction, one that points the optical axis at the target (the
   centroid of the reconstructed marks X_j / d* = rho*_j m*_j) within a cone of
   look_at_tilt_deg, with a uniform roll (the only rotations from which the marks can be
   in view), else a uniformly random rotation; theta*u in either of its two forms. With
   probability goal_bias the sample is the other tree's root. A step that stops short of
   its sample is aimed (aim_steps): the camera turned about its centre so that the
   reconstructed marks' predicted bounding box is centred in the image (pan and tilt: the
   search then spends its steps on the position and the roll, which decide occlusion, the
   arm and the lines of sight).
2. Shortcuts: random pairs of path points joined by a straight segment when it is valid.
3. The path resampled at the step eps of stage one (so the timing law of sec. 4 gives the
   same camera speed), then smoothed: each interior point moved halfway toward the mean of
   its neighbours, a move kept only where the configuration meets the image constraints;
   when the smoothed path leaves the robot's test somewhere, the smoothing is made again
   with that test at every move; the result is checked densely and the unsmoothed path
   kept if the smoothed one fails.

Deterministic for a given seed.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from ._checks import check_positive_scalar
from .path_constraints import PathConstraints
from .path_refinement import refine, resample  # noqa: F401 (resample re-exported)
from .search_samples import Aim, Sampler, other_form, random_thetau  # noqa: F401 (re-exported)

#: How many iterations ahead :func:`rrt_connect` checks its extensions, in one batch; the
#: search does not depend on it, its time does.
LOOKAHEAD = 16


@dataclass(frozen=True)
class GlobalParams:
    """Parameters of the global search (the scenario's planner.global_stage extends them).

    Attributes:
        step: RRT extension step in Y (d*-scaled metres and radians).
        goal_bias: probability of sampling the other tree's root.
        box_margin: the sampled t box is the start's and goal's t grown by this (d* units),
            and by box_back more backwards (-z of D: the camera retreating sees more).
        box_back: see box_margin.
        max_iterations: budget of one RRT-Connect search (the same seed, the same outcome
            on any machine and under any load).
        max_time_s: an optional wall-clock limit of one search as well (None: none, the
            default; with one, the outcome depends on the machine's speed and load).
        shortcut_attempts: random shortcuts tried on the found path.
        smoothing_passes: smoothing passes on the resampled path.
        look_at_fraction, look_at_tilt_deg: the share of samples pointed at the target,
            and their largest tilt from it (degrees).
        aim_steps: whether an extension step short of its target is turned (pan and
            tilt about the camera centre) to centre the marks' predicted image: a step
            that drives a mark off the border is otherwise wasted (module docstring,
            step 1).
    """

    step: float = 0.15
    goal_bias: float = 0.1
    box_margin: float = 0.5
    box_back: float = 0.5
    max_iterations: int = 3000
    max_time_s: float | None = None
    shortcut_attempts: int = 40
    smoothing_passes: int = 30
    look_at_fraction: float = 0.8
    look_at_tilt_deg: float = 12.0
    aim_steps: bool = True

    def __post_init__(self):
        check_positive_scalar(self.step, "step")
        if self.max_time_s is not None:
            check_positive_scalar(self.max_time_s, "max_time_s")
        if not 0 <= self.goal_bias < 1:
            raise ValueError(f"goal_bias must be in [0, 1), got {self.goal_bias}")
        if not 0 <= self.look_at_fraction <= 1:
            raise ValueError(f"look_at_fraction must be in [0, 1], got {self.look_at_fraction}")
        if not 0 <= self.look_at_tilt_deg <= 90:
            raise ValueError(f"look_at_tilt_deg must be in [0, 90], got {self.look_at_tilt_deg}")
        for name in ("box_margin", "box_back"):
            if not (np.isfinite(getattr(self, name)) and getattr(self, name) >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {getattr(self, name)}")
        for name in ("max_iterations", "shortcut_attempts", "smoothing_passes"):
            if int(getattr(self, name)) != getattr(self, name) or getattr(self, name) < 0:
                raise ValueError(f"{name} must be an integer >= 0, got {getattr(self, name)}")


@dataclass(frozen=True)
class GlobalResult:
    """Outcome of one search. Y: (N, 6) the path Y_i (either form) to 0, or None.

    iterations: RRT iterations; nodes: tree sizes; time_s: wall time; message: why it
    failed ('' on success); stats: shortcut and smoothing figures; trees: the search's
    (start, goal) trees when it found no path within its budget, for a next search to grow
    on (:func:`rrt_connect`'s ``grown``).
    """

    Y: np.ndarray | None
    iterations: int
    nodes: int
    time_s: float
    message: str
    stats: dict = field(default_factory=dict)
    trees: tuple | None = field(default=None, repr=False)  # (start, goal) when none found


class _Tree:
    """Nodes (growing array) with parent links, for nearest-neighbour queries."""

    def __init__(self, roots):
        self.Y = np.zeros((1024, 6))
        self.parent = np.zeros(1024, dtype=int)
        self.n, self.roots = 0, len(roots)
        for root in roots:
            self.add(root, -1)

    def add(self, Y, parent: int) -> int:
        if self.n == len(self.Y):
            self.Y = np.concatenate([self.Y, np.zeros_like(self.Y)])
            self.parent = np.concatenate([self.parent, np.zeros_like(self.parent)])
        self.Y[self.n], self.parent[self.n] = Y, parent
        self.n += 1
        return self.n - 1

    def nearest(self, Y) -> int:
        return int(np.argmin(np.sum((self.Y[:self.n] - Y) ** 2, axis=1)))

    def branch(self, index: int) -> list:
        """Configurations from the root to node ``index``."""
        out = []
        while index >= 0:
            out.append(self.Y[index])
            index = self.parent[index]
        return out[::-1]


def rrt_connect(constraints: PathConstraints, Y_start, params: GlobalParams, *, eps: float,
                seed: int, grown: tuple | None = None) -> GlobalResult:
    """Search a valid path from Y_start (either form of its rotation) to Y = 0.

    Returns a GlobalResult whose Y (N, 6), when found, goes from a start root to 0 with
    consecutive configurations at most eps apart (a shortcut, resampled and smoothed path);
    seed: of the random generator (the same seed, the same path). grown: the trees of an
    earlier search of the same task that ran out of budget (GlobalResult.trees), grown on
    here rather than new ones planted: its progress is kept.
    """
    t0 = time.perf_counter()
    p = params
    check_positive_scalar(eps, "eps")
    rng = np.random.default_rng(seed)
    Y_start = np.asarray(Y_start, dtype=float)
    roots = [Y_start] + ([other_form(Y_start)] if np.linalg.norm(Y_start[3:]) > 1e-6 else [])
    ok = constraints.feasible(np.array(roots + [np.zeros(6)]))
    if not ok[-1]:
        return GlobalResult(None, 0, 0, time.perf_counter() - t0,
                            "the goal configuration violates a constraint")
    if not ok[0]:
        return GlobalResult(None, 0, 0, time.perf_counter() - t0,
                            "the start configuration violates a constraint")
    lo = np.minimum(Y_start[:3], 0.0) - p.box_margin
    hi = np.maximum(Y_start[:3], 0.0) + p.box_margin
    lo[2] -= p.box_back
    sampler = Sampler(rng, lo, hi, constraints.target_centroid(), p.look_at_fraction,
                      p.look_at_tilt_deg)
    aim = Aim(constraints) if p.aim_steps else None
    start, goal = grown if grown is not None else (_Tree(roots), _Tree([np.zeros(6)]))
    trees = [start, goal]
    iteration = 0
    while iteration < p.max_iterations:
        # the next LOOKAHEAD iterations' targets, their extensions and the first steps of
        # their connections checked in two batches; an iteration whose tree has grown a
        # nearer node since is checked anew (_extend): the search is the same
        draws = [_draw(rng, sampler, trees[(j + 1) % 2], p.goal_bias)
                 for j in range(min(LOOKAHEAD, p.max_iterations - iteration))]
        extensions = _check_ahead([(trees[j % 2], target) for j, (target, _) in
                                   enumerate(draws)], constraints, p.step, aim)
        extended = [j for j, checked in enumerate(extensions) if checked.ok]
        connections = dict(zip(extended, _check_ahead(
            [(trees[(j + 1) % 2], extensions[j].new) for j in extended], constraints,
            p.step, aim), strict=True))
        for j, (target, rng_state) in enumerate(draws):
            iteration += 1
            if p.max_time_s is not None and time.perf_counter() - t0 > p.max_time_s:
                return GlobalResult(None, iteration, start.n + goal.n,
                                    time.perf_counter() - t0, f"no path within "
                                    f"{p.max_time_s:g} s ({iteration} iterations)",
                                    trees=(start, goal))
            a, b = trees
            new = _extend(a, target, constraints, p.step, aim, extensions[j])
            if new is not None:
                reached = _connect(b, a.Y[new], constraints, p.step, aim, connections.get(j))
                if reached is not None:
                    rng.bit_generator.state = rng_state  # as after this iteration's draws
                    path_a, path_b = a.branch(new), b.branch(reached)
                    path = path_a + path_b[::-1] if a is start else path_b + path_a[::-1]
                    Y, stats = refine(np.array(path), constraints, rng, eps,
                                      shortcut_attempts=p.shortcut_attempts,
                                      smoothing_passes=p.smoothing_passes)
                    return GlobalResult(Y, iteration, start.n + goal.n,
                                        time.perf_counter() - t0, "", stats)
            trees.reverse()
    return GlobalResult(None, p.max_iterations, start.n + goal.n, time.perf_counter() - t0,
                        f"no path in {p.max_iterations} iterations", trees=(start, goal))


class _Checked(NamedTuple):
    """An extension checked ahead (:func:`_check_ahead`): from the node ``near`` toward
    ``target``, the step ``new`` (None: the target is on the node) and whether it is valid."""

    near: int
    target: np.ndarray
    new: np.ndarray | None
    ok: bool


def _draw(rng, sampler: Sampler, other: _Tree, goal_bias: float):
    """(target, the generator's state after drawing it) of one iteration: the other
    tree's root with probability goal_bias, else a sample."""
    target = other.Y[rng.integers(other.roots)] if rng.random() < goal_bias else sampler()
    return target, rng.bit_generator.state


def _toward(Y_near, target, step):
    """(the configuration at most ``step`` from Y_near (6,) toward target, whether it stops
    short of the target) or (None, False) when the target is on Y_near."""
    delta = target - Y_near
    dist = np.linalg.norm(delta)
    if dist < 1e-12:
        return None, False
    return Y_near + delta * min(1.0, step / dist), dist > step


def _step(origin, target, step, aim=None):
    """The step from the configuration origin toward target (:func:`_toward`); one short of
    the target is aimed (``aim``, an :class:`.search_samples.Aim`, when given). None when
    the target is on origin."""
    new, short = _toward(origin, target, step)
    return aim(new) if aim is not None and short else new


def _check_ahead(asks, constraints, step, aim=None) -> list[_Checked]:
    """The extensions asked, (tree, target) each, from each tree's nearest node now,
    made and checked in one batch as :func:`_extend` makes and checks one: the steps (those
    short of their targets aimed together), the new nodes, then the segments to them (the
    nodes judged alone, the segments each on its own samples)."""
    nears = [tree.nearest(target) for tree, target in asks]
    origins = [tree.Y[near] for (tree, _), near in zip(asks, nears, strict=True)]
    steps = [_toward(origin, target, step) for origin, (_, target) in zip(origins, asks,
                                                                          strict=True)]
    rows = [k for k, (new, _) in enumerate(steps) if new is not None]
    new = np.array([steps[k][0] for k in rows]).reshape(-1, 6)
    short = np.array([steps[k][1] for k in rows], dtype=bool)
    if aim is not None and short.any():
        new[short] = aim.many(new[short])
    ok = np.zeros(len(asks), dtype=bool)
    if rows:
        ok[rows] = _valid_steps(constraints, np.array([origins[k] for k in rows]), new)
    made = dict(zip(rows, new, strict=True))
    return [_Checked(near, target, made.get(k), bool(ok[k]))
            for k, (near, (_, target)) in enumerate(zip(nears, asks, strict=True))]


def _valid_steps(constraints, origin, new) -> np.ndarray:
    """(M,) bool: the steps origin[m] -> new[m] ((M, 6) each) the search may take: the new
    configuration valid alone, then the segment to it on its own dense samples."""
    ok = constraints.feasible(new, alone=True)
    if ok.any():
        ok[ok] = constraints.segments_ok(origin[ok], new[ok])
    return ok


def _extend(tree: _Tree, target, constraints, step, aim=None, checked: _Checked | None = None):
    """One step from the nearest node toward target (:func:`_step`); the new node's index
    or None. ``checked``: this extension checked ahead, used when the tree's nearest node
    and the target are still its own."""
    near = tree.nearest(target)
    if checked is not None and checked.near == near and np.array_equal(checked.target, target):
        new, ok = checked.new, checked.ok
    else:
        new = _step(tree.Y[near], target, step, aim)
        ok = new is not None and bool(_valid_steps(constraints, tree.Y[near][None],
                                                   new[None])[0])
    return tree.add(new, near) if ok else None


def _connect(tree: _Tree, target, constraints, step, aim=None, checked: _Checked | None = None):
    """Extend tree toward target until it is reached (its index) or blocked (None);
    ``checked``: its first extension checked ahead (:func:`_extend`). The steps after one
    that succeeds are made and checked a chain at a time (:func:`_chain_ahead`, 2 steps,
    then twice as many each time up to LOOKAHEAD), each used while the step before it was
    and its origin is the tree's nearest node to target: the steps and nodes of checking
    each when it is made."""
    last, ahead, size = None, [] if checked is None else [checked], min(2, LOOKAHEAD)
    while True:
        near = tree.nearest(target)
        if np.linalg.norm(target - tree.Y[near]) < 1e-9:
            return near
        if not ahead and last is not None:
            ahead = _chain_ahead(tree, near, target, constraints, step, aim, size)
            size = min(2 * size, LOOKAHEAD)
        known = ahead.pop(0) if ahead else None
        if known is not None and known.near != near:  # not the chain's origin: anew
            known, ahead = None, []
        new = _extend(tree, target, constraints, step, aim, known)
        if new is not None and last is not None and \
                np.linalg.norm(tree.Y[new] - target) >= np.linalg.norm(tree.Y[last] - target):
            return None  # aiming turned the step back: no nearer
        last = new
        if new is None:
            return None
        if np.linalg.norm(tree.Y[new] - target) < 1e-9:
            return new


def _chain_ahead(tree: _Tree, near: int, target, constraints, step, aim, size: int
                 ) -> list[_Checked]:
    """Up to ``size`` steps of a connection toward target, the first from node ``near``,
    each next from the one before (the node it would be: index tree.n, tree.n + 1, ...),
    made as :func:`_extend` makes them and checked in one batch (the nodes judged alone,
    the segments each on its own samples). The chain ends at a step that reaches the
    target or comes no nearer to it."""
    origins, steps = [tree.Y[near]], []
    for _ in range(size):
        new = _step(origins[-1], target, step, aim)
        if new is None:
            break
        steps.append(new)
        to_go = np.linalg.norm(new - target)
        if to_go < 1e-9 or to_go >= np.linalg.norm(origins[-1] - target):
            break
        origins.append(new)
    if not steps:
        return []
    new = np.array(steps)
    ok = _valid_steps(constraints, np.array(origins[:len(steps)]), new)
    return [_Checked(near if k == 0 else tree.n + k - 1, target, new[k], bool(ok[k]))
            for k in range(len(steps))]
