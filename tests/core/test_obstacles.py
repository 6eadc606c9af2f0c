"""Lines of sight against the workcell's primitives, checked by sampling the segments."""

import numpy as np
import pytest

from ivs_drake.core.obstacles import Primitive, first_hit
from ivs_drake.core.rotation import rotation_from_thetau


def _pose(rng):
    X = np.eye(4)
    X[:3, :3] = rotation_from_thetau(rng.uniform(-1.5, 1.5, 3))
    X[:3, 3] = rng.uniform(-0.2, 0.2, 3)
    return X


def _primitives(rng):
    return [Primitive.box("box", _pose(rng), rng.uniform(0.05, 0.3, 3)),
            Primitive.cylinder("cyl", _pose(rng), rng.uniform(0.02, 0.15), rng.uniform(0.05, 0.4)),
            Primitive.sphere("ball", _pose(rng), rng.uniform(0.02, 0.15))]


@pytest.mark.parametrize("margin_m", [0.0, 0.03])
def test_entry_matches_dense_sampling_of_the_segment(margin_m):
    """The entry fraction equals the first of 4001 samples inside the (grown) primitive,
    to the sampling step, and 'no hit' exactly where no sample is inside."""
    rng = np.random.default_rng(3)
    lam = np.linspace(0.0, 1.0, 4001)
    hits = misses = 0
    for _ in range(60):
        for primitive in _primitives(rng):
            p_a, p_b = rng.uniform(-0.35, 0.35, (2, 3))
            points = p_a + lam[:, None] * (p_b - p_a)
            inside = primitive.contains(points, margin_m)
            got = float(primitive.entry(p_a, p_b, margin_m))
            if inside.any():
                hits += 1
                assert got == pytest.approx(lam[np.argmax(inside)], abs=2.5e-4)
            else:  # a grazing segment may touch between samples: then barely
                misses += 1
                assert not np.isfinite(got) or primitive.contains(
                    p_a + got * (p_b - p_a), margin_m + 1e-6)
    assert hits >= 10 and misses >= 10  # the draw exercises both outcomes


def test_entry_broadcasts_over_marks_and_names_the_first_hit():
    """A camera behind two spheres on the line of sight to one mark: the nearer one is
    named; the other marks are clear; a camera inside a box enters it at 0."""
    near = Primitive.sphere("near", np.eye(4) @ _translation([0, 0, 1.0]), 0.1)
    far = Primitive.sphere("far", _translation([0, 0, 2.0]), 0.1)
    box = Primitive.box("box", _translation([5, 5, 0]), [1, 1, 1])
    p_FC = np.zeros(3)
    p_FM = np.array([[0, 0, 3.0], [1.0, 0, 3.0], [0, 1.0, 3.0]])
    assert first_hit([far, near, box], p_FC, p_FM).tolist() == [1, -1, -1]
    assert first_hit([], p_FC, p_FM).tolist() == [-1, -1, -1]
    assert float(box.entry([5, 5, 0.2], [9, 9, 9])) == 0.0
    # (S, n, 3) samples at once: the same answers per row
    cams = np.array([[0, 0, 0.0], [0, 0, 2.5]])
    hit = first_hit([far, near], cams[:, None], p_FM[None])
    assert hit.tolist() == [[1, -1, -1], [-1, -1, -1]]


def test_cylinder_axis_and_caps():
    """A cylinder along O's z, 0.2 long: a segment past its cap misses, one through its
    side hits at the radius."""
    cyl = Primitive.cylinder("c", np.eye(4), 0.05, 0.2)
    assert not np.isfinite(cyl.entry([-1, 0, 0.11], [1, 0, 0.11]))
    assert float(cyl.entry([-1, 0, 0.05], [1, 0, 0.05])) == pytest.approx(0.475)
    assert float(cyl.entry([-1, 0, 0.05], [1, 0, 0.05], 0.05)) == pytest.approx(0.45)


def test_margins_per_segment_grow_each_primitive_for_its_own_segments():
    """An array of margins, one per segment, grows each primitive for its own segment only:
    the same segment past a cylinder's cap (1 cm off) hits with a 2 cm margin, misses with 0."""
    cyl = Primitive.cylinder("c", np.eye(4), 0.05, 0.2)
    p_a = np.array([[-1, 0, 0.11], [-1, 0, 0.11]])
    p_b = np.array([[1, 0, 0.11], [1, 0, 0.11]])
    lam = cyl.entry(p_a, p_b, np.array([0.0, 0.02]))
    assert not np.isfinite(lam[0]) and np.isfinite(lam[1])
    assert first_hit([cyl], p_a, p_b, [np.array([0.02, 0.0])]).tolist() == [0, -1]


def test_bad_primitives_are_refused():
    with pytest.raises(ValueError, match="half size"):
        Primitive.box("b", np.eye(4), [0.1, -0.1, 0.1])
    with pytest.raises(ValueError, match="shape"):
        Primitive("b", "cone", np.eye(4), np.ones(3))


def _translation(p):
    X = np.eye(4)
    X[:3, 3] = p
    return X
