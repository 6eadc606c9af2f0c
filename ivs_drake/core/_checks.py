"""Input validation shared by the numerical core.

Every public function of :mod:`ivs_drake.core` validates its arguments with these
helpers, so that bad input raises a :class:`ValueError` naming the argument and the
problem instead of producing a silent wrong answer.
"""

from __future__ import annotations

import math
import numbers

import numpy as np


def as_finite_array(value, name: str, shape: tuple | None = None) -> np.ndarray:
    """Return ``value`` as a float64 array, checking finiteness and shape.

    ``shape`` may contain ``None`` for a free dimension, e.g. ``(None, 2)``.
    """
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be numeric, got {type(value).__name__}") from error
    if shape is not None and not _has_shape(array.shape, shape):
        wanted = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
        raise ValueError(f"{name} must have shape {wanted}, got {array.shape}")
    if not np.isfinite(array).all():
        raise ValueError(f"{name} contains NaN or inf")
    return array


def _has_shape(got: tuple, shape: tuple) -> bool:
    """Whether the shape ``got`` matches ``shape`` (None: any size)."""
    if len(got) != len(shape):
        return False
    for size, expected in zip(got, shape):
        if expected is not None and size != expected:
            return False
    return True


def as_points(value, name: str, dim: int = 2, min_count: int = 1) -> np.ndarray:
    """Return an (n, dim) finite array of points with n >= ``min_count``."""
    points = as_finite_array(value, name, (None, dim))
    if points.shape[0] < min_count:
        raise ValueError(f"{name} needs at least {min_count} points, got {points.shape[0]}")
    return points


def same_count(name_a: str, a: np.ndarray, name_b: str, b: np.ndarray) -> None:
    """Raise if ``a`` and ``b`` do not hold the same number of rows."""
    if a.shape[0] != b.shape[0]:
        raise ValueError(
            f"{name_a} and {name_b} must hold the same number of points, "
            f"got {a.shape[0]} and {b.shape[0]}"
        )


def in_range(value, low: float = -math.inf, high: float = math.inf, *,
             low_open: bool = False, high_open: bool = False) -> bool:
    """Whether ``value`` is a real number (not a bool), finite, and within [low, high]
    (an open end excluded): the one scalar rule of every validator, the core's
    (:func:`check_scalar`) and the scenario's (which name the field path)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return False
    try:
        value = float(value)
    except OverflowError:  # an int beyond any float
        return False
    return (math.isfinite(value) and (value > low if low_open else value >= low)
            and (value < high if high_open else value <= high))


def interval_text(low: float = -math.inf, high: float = math.inf, *, low_open: bool = False,
                  high_open: bool = False) -> str:
    """The bounds as a message says them: '> 0', '>= 0.01 and <= 10.0', '< 255'."""
    parts = [] if low == -math.inf else [f"{'>' if low_open else '>='} {low}"]
    parts += [] if high == math.inf else [f"{'<' if high_open else '<='} {high}"]
    return " and ".join(parts)


def check_scalar(value, name: str, low: float = -math.inf, high: float = math.inf, *,
                 low_open: bool = False, high_open: bool = False) -> float:
    """Return ``value`` as a float, raising ValueError "NAME must be finite and BOUNDS, got
    VALUE" (:func:`interval_text`) unless it is a finite number within them (anything
    float() takes is a number: a numpy scalar, a numeric string)."""
    try:
        value = float(value)
    except (TypeError, ValueError, OverflowError) as error:
        raise ValueError(f"{name} must be a number, got {value!r}") from error
    if not in_range(value, low, high, low_open=low_open, high_open=high_open):
        bounds = interval_text(low, high, low_open=low_open, high_open=high_open)
        raise ValueError(f"{name} must be finite and {bounds}, got {value}")
    return value


def check_positive_scalar(value, name: str, allow_zero: bool = False) -> float:
    """Return ``value`` as a float, raising if it is not finite and > 0 (>= 0 with
    allow_zero): :func:`check_scalar` with the bound 0."""
    return check_scalar(value, name, 0, low_open=not allow_zero)


def check_positive_depths(Z: np.ndarray, name: str = "Z") -> np.ndarray:
    """Return the depths ``Z`` (an array), raising if any is not > 0 (a point on or
    behind the camera's plane has no image)."""
    if (Z <= 0).any():
        raise ValueError(f"depths {name} must be > 0, got points "
                         f"{np.flatnonzero(Z <= 0).tolist()}")
    return Z


def check_rotation(R, name: str = "R", tol: float = 1e-6) -> np.ndarray:
    """Return ``R`` as a (3, 3) array, checking that it is a proper rotation.

    R^T R must be I within tol off the diagonal and tol + 1e-5 on it (np.allclose's
    tolerances, written out: this check runs at every video frame) and det(R) > 0.
    """
    R = as_finite_array(R, name, (3, 3))
    (a, b, c), (d, e, f), (g, h, i) = R.tolist()
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    gram = (R.T @ R).tolist()
    orthonormal = all(abs(gram[j][k] - 1.0) <= tol + 1e-5 if j == k else abs(gram[j][k]) <= tol
                      for j in range(3) for k in range(3))
    if not orthonormal or det <= 0:
        raise ValueError(f"{name} is not a rotation matrix (R^T R != I or det(R) <= 0)")
    return R


def check_rigid_poses(X: np.ndarray, name: str) -> None:
    """ValueError naming ``name`` (or ``name[k]``, ``name[j, k]``) when a pose of the finite
    X (4, 4), (N, 4, 4) or (K, N, 4, 4) has a rotation block not orthonormal (R^T R = I
    within 1e-6) with det +1, or a last row not [0, 0, 0, 1]."""
    R = X[..., :3, :3]
    gram = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max(axis=(-2, -1))
    bad = (gram > 1e-6) | (np.linalg.det(R) <= 0) | np.any(X[..., 3, :] != [0.0, 0.0, 0.0, 1.0],
                                                           axis=-1)
    if np.any(bad):
        which = name if X.ndim == 2 else f"{name}[{', '.join(map(str, np.argwhere(bad)[0]))}]"
        raise ValueError(f"{which} is not a rigid transform (rotation block not orthonormal "
                         "with det +1, or last row not [0, 0, 0, 1])")
