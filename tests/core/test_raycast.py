"""Ray casting of marks against plates: constructed cases, brute force, the paper's case."""

import numpy as np
import pytest

from ivs_drake.core.camera import project
from ivs_drake.core.polygon import signed_distance_to_hull
from ivs_drake.core.raycast import Plate, RayCaster, hidden_marks, plate_around_points

# the prototype case (docs/method.md sec. 8), in the desired camera frame D, metres.
P_DM = 1e-3 * np.array([
    (-78.9, -48.2, 484.1), (18.9, -51.1, 504.7), (18.9, 28.2, 515.9), (-78.9, 31.1, 495.3),
    (-199.4, -134.3, 689.5), (184.8, 124.3, 594.1), (72.8, 5.0, 626.6), (-189.5, 129.3, 659.6),
    (-78.2, 111.1, 558.6), (6.4, 96.4, 587.4), (-40.6, 143.9, 610.7),
])
PARTS = [[0, 1, 2, 3], [4, 5, 6, 7], [8, 9, 10]]
MARK_PLATE = np.array([0] * 4 + [1] * 4 + [2] * 3)
P_DC_INITIAL = np.array([-0.30, 0.53, 0.07])


def square(z, half=0.5, center=(0.0, 0.0), name="S"):
    """Square plate in the plane z, front face toward -z (toward a camera at the origin)."""
    cx, cy = center
    corners = [(cx - half, cy - half), (cx + half, cy - half), (cx + half, cy + half),
               (cx - half, cy + half)]
    return Plate(name, [(x, y, z) for x, y in corners], [0.0, 0.0, -1.0])


def test_plate_between_camera_and_mark():
    plates = [square(1.0), square(2.0, half=5.0)]
    marks = [[0.0, 0.0, 2.0], [0.2, 0.1, 1.0], [3.0, 0.0, 2.0]]
    hidden, hidden_by = hidden_marks(np.zeros(3), marks, [1, 0, 1], plates)
    assert hidden.tolist() == [True, False, False]
    assert hidden_by.tolist() == [0, -1, -1]


def test_nearest_occluder_is_reported():
    plates = [square(2.0, name="far"), square(1.0, name="near"), square(3.0, half=5.0)]
    hidden, hidden_by = hidden_marks(np.zeros(3), [[0.0, 0.0, 3.0]], [2], plates)
    assert hidden[0] and hidden_by[0] == 1


@pytest.mark.parametrize(("offset", "expected"), [(1e-4, False), (-1e-4, True)])
def test_ray_grazing_an_edge(offset, expected):
    # The ray from the origin to (2 x, 0, 2) crosses z = 1 at u = x: just past or on the plate.
    x = 0.5 + offset
    hidden, _ = hidden_marks(np.zeros(3), [[2 * x, 0.0, 2.0]], [-1], [square(1.0)])
    assert hidden[0] == expected


def test_back_face_and_end_point_tolerance():
    back = square(2.0, half=5.0)
    hidden, hidden_by = hidden_marks([0.0, 0.0, 3.0], [[0.0, 0.0, 2.0]], [0], [back])
    assert hidden[0] and hidden_by[0] == 0  # camera behind the mark's own plate
    hidden, _ = hidden_marks([0.0, 0.0, 2.0], [[1.0, 0.0, 2.0]], [0], [back])
    assert hidden[0]  # camera in the plate's plane: seen edge-on
    # A mark on the edge of another plate, and a camera touching a plate: no crossing.
    hidden, _ = hidden_marks(np.zeros(3), [[0.5, 0.0, 1.0]], [-1], [square(1.0)])
    assert not hidden[0]
    hidden, _ = hidden_marks([0.0, 0.0, 1.0], [[0.0, 0.0, 3.0]], [-1], [square(1.0)])
    assert not hidden[0]


@pytest.mark.parametrize(("gap_m", "expected"), [(5e-7, False), (2e-6, True)])
def test_end_point_tolerance_near_a_plane(gap_m, expected):
    """A crossing within eps_m (1e-6) of the mark, or of the camera, does not count; one
    farther does (a mark, or the camera, gap_m beyond the plate at z = 1)."""
    hidden, _ = hidden_marks(np.zeros(3), [[0.0, 0.0, 1.0 + gap_m]], [-1], [square(1.0)])
    assert hidden[0] == expected
    hidden, _ = hidden_marks([0.0, 0.0, 1.0 + gap_m], [[0.0, 0.0, 0.0]], [-1], [square(1.0)])
    assert hidden[0] == expected
    caster = RayCaster([[0.0, 0.0, 3.0]], [-1], [square(1.0)])  # the marks far from it
    assert caster.hidden(np.array([0.0, 0.0, 1.0 - gap_m]))[0][0] == expected


def segment_crosses_fan(p_C, p_M, vertices, eps):
    """Brute force: Moller-Trumbore against the fan triangles (v0, vi, vi+1) of a polygon."""
    direction = p_M - p_C
    for i in range(1, len(vertices) - 1):
        v0, e1, e2 = vertices[0], vertices[i] - vertices[0], vertices[i + 1] - vertices[0]
        pvec = np.cross(direction, e2)
        det = e1 @ pvec
        if abs(det) < 1e-15:
            continue
        tvec = p_C - v0
        u = (tvec @ pvec) / det
        qvec = np.cross(tvec, e1)
        v = (direction @ qvec) / det
        t = (e2 @ qvec) / det
        length = np.linalg.norm(direction)
        if u >= 0 and v >= 0 and u + v <= 1 and eps < t * length < length - eps:
            return True
    return False


def random_plate(rng, name):
    center = rng.uniform(-1, 1, size=3) + [0, 0, 3]
    normal = rng.normal(size=3)
    normal /= np.linalg.norm(normal)
    a = np.cross(normal, rng.normal(size=3))
    a /= np.linalg.norm(a)
    b = np.cross(normal, a)
    angles = np.sort(rng.uniform(0, 2 * np.pi, size=rng.integers(3, 7)))
    radius = rng.uniform(0.5, 1.5)
    vertices = center + radius * (np.cos(angles)[:, None] * a + np.sin(angles)[:, None] * b)
    return Plate(name, rng.permutation(vertices), normal)


def test_random_cases_against_brute_force():
    rng = np.random.default_rng(0)
    compared = occluded = 0
    for _ in range(40):
        plates = [random_plate(rng, f"R{k}") for k in range(3)]
        p_C = rng.uniform([-1, -1, -2], [1, 1, 0])
        marks = rng.uniform([-2, -2, 1], [2, 2, 6], size=(30, 3))
        hidden, hidden_by = hidden_marks(p_C, marks, np.full(30, -1), plates)
        for i, p_M in enumerate(marks):
            crossed = [k for k, plate in enumerate(plates)
                       if segment_crosses_fan(p_C, p_M, plate.vertices, 1e-6)]
            assert hidden[i] == bool(crossed)
            if crossed:
                assert hidden_by[i] in crossed
            compared += 1
        occluded += hidden.sum()
    assert compared == 1200 and occluded > 80  # 117 hidden marks with this seed


def hidden_by_plate_loop(p_C, marks, mark_plate, plates, eps):
    """Reference: one plate at a time, the nearest crossing kept, then the back faces."""
    segment = marks - p_C
    length = np.linalg.norm(segment, axis=1)
    hidden_by, nearest = np.full(len(marks), -1), np.full(len(marks), np.inf)
    for k, plate in enumerate(plates):
        s_C, s_M = plate.normal @ p_C - plate.offset, marks @ plate.normal - plate.offset
        for i in range(len(marks)):
            if not s_C * s_M[i] < 0 or mark_plate[i] == k:
                continue
            lam = s_C / (s_C - s_M[i])
            if not (lam * length[i] > eps and (1 - lam) * length[i] > eps and lam < nearest[i]):
                continue
            X = p_C + lam * segment[i]
            if np.all(np.einsum("mj,mj->m", X - plate.vertices, plate.inward_edge_normals) >= 0):
                hidden_by[i], nearest[i] = k, lam
    for i, k in enumerate(mark_plate):
        if k >= 0 and plates[k].normal @ (p_C - marks[i]) <= 0:
            hidden_by[i] = k
    return hidden_by


def test_ray_caster_matches_a_loop_over_the_plates():
    """All marks against all plates at once (plates of 3 to 6 corners, marks on plates or
    not, many camera positions of one RayCaster): the same hidden_by as a plain loop."""
    rng = np.random.default_rng(3)
    occluded = back = 0
    for _ in range(20):
        plates = [random_plate(rng, f"R{k}") for k in range(4)]
        marks = rng.uniform([-2, -2, 1], [2, 2, 6], size=(25, 3))
        mark_plate = rng.integers(-1, len(plates), size=25)
        caster = RayCaster(marks, mark_plate, plates)
        for p_C in rng.uniform([-2, -2, -3], [2, 2, 1], size=(10, 3)):
            hidden, hidden_by = caster.hidden(p_C)
            expected = hidden_by_plate_loop(p_C, marks, mark_plate, plates, 1e-6)
            np.testing.assert_array_equal(hidden_by, expected)
            np.testing.assert_array_equal(hidden, expected >= 0)
            occluded += np.sum((expected >= 0) & (expected != mark_plate))
            back += np.sum((expected >= 0) & (expected == mark_plate))
    assert occluded > 100 and back > 100


def test_ray_caster_on_the_prototype_target_matches_a_loop_over_the_plates():
    """The prototype's marks and plates, cameras all around them and some within eps_m of
    a plate's plane (where the crossing points are computed, not the shadow planes): the
    same hidden_by as a plain loop."""
    plates = [plate_around_points(f"P{k + 1}", P_DM[idx], -P_DM[idx].mean(axis=0), 0.012)
              for k, idx in enumerate(PARTS)]
    caster = RayCaster(P_DM, MARK_PLATE, plates)
    rng = np.random.default_rng(5)
    around = P_DM.mean(axis=0) + rng.uniform(-0.8, 0.8, size=(1000, 3))
    on_planes = [plate.vertices.mean(axis=0) + rng.uniform(-0.3, 0.3, 3) @ (
        np.eye(3) - np.outer(plate.normal, plate.normal)) + rng.uniform(-1e-6, 1e-6)
        * plate.normal for plate in plates for _ in range(50)]
    hidden_count = 0
    for p_C in np.concatenate([around, on_planes]):
        hidden, hidden_by = caster.hidden(p_C)
        expected = hidden_by_plate_loop(p_C, P_DM, MARK_PLATE, plates, 1e-6)
        np.testing.assert_array_equal(hidden_by, expected)
        np.testing.assert_array_equal(hidden, expected >= 0)
        hidden_count += np.sum((expected >= 0) & (expected != MARK_PLATE))
    assert hidden_count > 150  # marks hidden by another plate, not only back faces


def test_random_cases_against_image_projection():
    """Seen from the camera, a hidden mark projects inside the plate's image, behind it."""
    rng = np.random.default_rng(1)
    plate = square(1.0, half=0.3, center=(0.1, -0.05))
    marks = rng.uniform([-1.5, -1.5, 1.2], [1.5, 1.5, 4.0], size=(2000, 3))
    hidden, _ = hidden_marks(np.zeros(3), marks, np.full(2000, -1), [plate])
    K = np.array([[800.0, 0, 320], [0, 800, 240], [0, 0, 1]])
    plate_uv = project(plate.vertices, K)
    inside = np.array([signed_distance_to_hull(uv, plate_uv)[0] < 0 for uv in project(marks, K)])
    np.testing.assert_array_equal(hidden, inside)
    assert 50 < hidden.sum() < 1950


def test_paper_case_nothing_hidden_at_desired_and_initial_poses():
    # P1 as the hull of its 4 marks grown by 12 mm; P2, P3 likewise. Fronts face the camera.
    plates = [plate_around_points(f"P{k + 1}", P_DM[idx], -P_DM[idx].mean(axis=0), 0.012)
              for k, idx in enumerate(PARTS)]
    for idx, plate in zip(PARTS, plates):
        depth = np.einsum("kmj,mj->km", P_DM[idx][:, None, :] - plate.vertices,
                          plate.inward_edge_normals)
        assert depth.min() >= 0.012 - 1e-6  # every mark 12 mm inside its plate
        assert np.abs(P_DM[idx] @ plate.normal - plate.offset).max() < 1e-6
    for p_DC in (np.zeros(3), P_DC_INITIAL):
        hidden, hidden_by = hidden_marks(p_DC, P_DM, MARK_PLATE, plates)
        assert not hidden.any(), hidden_by
    # Behind P1 on the line from mark 7 through P1's centre, mark 7 is hidden by P1.
    centre = P_DM[:4].mean(axis=0)
    p_DC = centre + 0.5 * (centre - P_DM[6]) / np.linalg.norm(centre - P_DM[6])
    hidden, hidden_by = hidden_marks(p_DC, P_DM, MARK_PLATE, plates)
    assert hidden[6] and hidden_by[6] == 0


def test_plate_around_points_grows_by_the_margin():
    points = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 1.0, 1.0], [0.0, 1.0, 1.0]])
    plate = plate_around_points("G", points, [0, 0, -1], 0.1)
    np.testing.assert_allclose(np.sort(plate.vertices[:, 0]), [-0.1, -0.1, 1.1, 1.1])
    np.testing.assert_allclose(plate.vertices[:, 2], 1.0)
    np.testing.assert_allclose(plate.normal, [0, 0, -1])
    assert plate.offset == pytest.approx(-1.0)
    with pytest.raises(ValueError, match="one side"):
        plate_around_points("G", points, [1, 0, 0], 0.1)
    with pytest.raises(ValueError, match="off their plane"):
        plate_around_points("G", points + [[0, 0, 0.01], [0] * 3, [0] * 3, [0] * 3], [0, 0, 1], 0)
    with pytest.raises(ValueError, match="grow_m"):
        plate_around_points("G", points, [0, 0, 1], -0.1)


def test_plate_orders_vertices_counter_clockwise_about_normal():
    corners = [(0, 0, 0), (1, 1, 0), (1, 0, 0), (0, 1, 0)]
    for normal in ([0, 0, 1], [0, 0, -2]):
        plate = Plate("P", corners, normal)
        v = plate.vertices
        area_vector = 0.5 * np.sum(np.cross(v, np.roll(v, -1, axis=0)), axis=0)
        assert area_vector @ plate.normal > 0
        np.testing.assert_allclose(np.linalg.norm(plate.normal), 1.0)


@pytest.mark.parametrize(
    ("vertices", "normal", "match"),
    [
        ([(0, 0, 0), (1, 0, 0), (1, 1, 0.01), (0, 1, 0)], [0, 0, 1], "not planar"),
        ([(0, 0, 0), (1, 0, 0), (0.2, 0.2, 0), (0, 1, 0)], [0, 0, 1], "convex"),
        ([(0, 0, 0), (1, 0, 0), (2, 0, 0), (0, 1, 0)], [0, 0, 1], "convex"),
        ([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [0, 0, 0], "non-zero"),
        ([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [1, 0, 0], "perpendicular"),
        ([(0, 0, 0), (1, 0, 0)], [0, 0, 1], "at least 3"),
        ([(0, 0, np.nan), (1, 0, 0), (0, 1, 0)], [0, 0, 1], "NaN"),
    ],
)
def test_plate_bad_input(vertices, normal, match):
    with pytest.raises(ValueError, match=match):
        Plate("bad", vertices, normal)


def test_hidden_marks_bad_input():
    plates = [square(1.0)]
    with pytest.raises(ValueError, match="mark_plate"):
        hidden_marks(np.zeros(3), [[0, 0, 2.0]], [1], plates)
    with pytest.raises(ValueError, match="mark_plate must have shape"):
        hidden_marks(np.zeros(3), [[0, 0, 2.0]], [0, 0], plates)
    with pytest.raises(ValueError, match="p_FC"):
        hidden_marks([0.0, 0.0], [[0, 0, 2.0]], [0], plates)
    with pytest.raises(ValueError, match="eps_m"):
        hidden_marks(np.zeros(3), [[0, 0, 2.0]], [0], plates, eps_m=-1.0)
    with pytest.raises(ValueError, match="Plate"):
        hidden_marks(np.zeros(3), [[0, 0, 2.0]], [0], ["not a plate"])
