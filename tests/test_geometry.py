"""The rod geometry kernels against shapely, an independent geometry library."""

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Polygon
from shapely.ops import nearest_points

from rodsim.errors import InputError
from rodsim.geometry import (
    SHAPES,
    box_clearance,
    half_extents,
    half_extents_of_all,
    lowest_point,
    rod_gap,
    rod_gaps,
    rod_separation_cs,
    rods_overlap,
    rods_overlap_cs,
    shape_code,
)


def _axis(x, y, theta, half):
    c, s = np.cos(theta) * half, np.sin(theta) * half
    return LineString([(x - c, y - s), (x + c, y + s)])


def _rectangle(x, y, theta, length, diameter):
    c, s = np.cos(theta), np.sin(theta)
    corners = [(u * length / 2, v * diameter / 2) for u, v in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    return Polygon([(x + u * c - v * s, y + u * s + v * c) for u, v in corners])


def _shapely_gap(rod1, rod2, shape):
    """Reference gap: polygon distance for rectangles, axis distance minus radii for spherocylinders."""
    if shape == "rectangle":
        return _rectangle(*rod1).distance(_rectangle(*rod2))
    axes = [_axis(x, y, t, max(length - d, 0.0) / 2) for x, y, t, length, d in (rod1, rod2)]
    return max(axes[0].distance(axes[1]) - (rod1[4] + rod2[4]) / 2, 0.0)


def _shapely_shape(rod, shape):
    if shape == "rectangle":
        return _rectangle(*rod)
    x, y, t, length, d = rod
    return _axis(x, y, t, max(length - d, 0.0) / 2).buffer(d / 2, quad_segs=256)


def _random_rod(rng, near=(0.0, 0.0), spread=30.0):
    length = rng.choice([1.0, 2.0, 12.0, 50.0]) * rng.uniform(0.8, 1.2)
    diameter = rng.uniform(0.5, 2.0)
    length = max(length, diameter)
    return (
        near[0] + rng.uniform(-spread, spread),
        near[1] + rng.uniform(-spread, spread),
        rng.uniform(-np.pi, np.pi),
        length,
        diameter,
    )


def _gap(rod1, rod2, shape):
    return rod_gap(*rod1, *rod2, SHAPES[shape])


def _overlap(rod1, rod2, shape):
    return rods_overlap(*rod1, *rod2, SHAPES[shape])


def _random_pairs(rng, count):
    pairs = []
    for _ in range(count):
        rod1 = _random_rod(rng)
        pairs.append((rod1, _random_rod(rng, near=rod1[:2], spread=rod1[3] / 2 + 3.0)))
    return pairs


def _special_pairs(rng, count):
    """Parallel, anti-parallel, collinear and crossing pairs."""
    pairs = []
    for k in range(count):
        x, y, theta, length, diameter = _random_rod(rng)
        kind = k % 4
        if kind == 0:  # parallel, side by side, shifted along the axis
            offset_along = rng.uniform(-length, length)
            offset_across = rng.choice([diameter, rng.uniform(0.0, 3.0 * diameter)])
            angle2 = theta + rng.choice([0.0, np.pi])
        elif kind == 1:  # collinear, end to end, sometimes exactly touching
            offset_along = length + rng.choice([0.0, rng.uniform(-1.0, 1.0)])
            offset_across = 0.0
            angle2 = theta + rng.choice([0.0, np.pi])
        elif kind == 2:  # crossing near the centre
            offset_along = rng.uniform(-length / 2, length / 2)
            offset_across = rng.uniform(-1.0, 1.0)
            angle2 = theta + rng.uniform(0.2, np.pi - 0.2)
        else:  # perpendicular T, tip of one at the side of the other
            offset_along = rng.uniform(-length / 2, length / 2)
            offset_across = length / 2 + diameter / 2 + rng.choice([0.0, rng.uniform(-0.5, 0.5)])
            angle2 = theta + np.pi / 2
        c, s = np.cos(theta), np.sin(theta)
        x2 = x + offset_along * c - offset_across * s
        y2 = y + offset_along * s + offset_across * c
        pairs.append(((x, y, theta, length, diameter), (x2, y2, angle2, length, diameter)))
    return pairs


def _near_touching_pairs(rng, count, shape):
    """Pairs moved along their closest-point line to a gap of +-1e-7 D (or to exact touch)."""
    pairs = []
    while len(pairs) < count:
        rod1, rod2 = _random_pairs(rng, 1)[0]
        gap = _shapely_gap(rod1, rod2, shape)
        if gap < 1e-3:
            continue
        if shape == "rectangle":
            p1, p2 = nearest_points(_rectangle(*rod1), _rectangle(*rod2))
        else:
            p1, p2 = nearest_points(
                _axis(*rod1[:3], max(rod1[3] - rod1[4], 0) / 2), _axis(*rod2[:3], max(rod2[3] - rod2[4], 0) / 2)
            )
        direction = np.array([p1.x - p2.x, p1.y - p2.y])
        direction /= np.linalg.norm(direction)
        target = rng.choice([1e-7, -1e-7, 0.0])
        shift = (gap - target) * direction
        pairs.append((rod1, (rod2[0] + shift[0], rod2[1] + shift[1], *rod2[2:]), target))
    return pairs


@pytest.mark.parametrize("shape", list(SHAPES))
def test_gap_agrees_with_shapely_on_random_and_special_pairs(shape):
    rng = np.random.default_rng(7)
    pairs = _random_pairs(rng, 3000) + _special_pairs(rng, 2000)
    ours = np.array([_gap(a, b, shape) for a, b in pairs])
    reference = np.array([_shapely_gap(a, b, shape) for a, b in pairs])
    np.testing.assert_allclose(ours, reference, rtol=0, atol=1e-9)
    # The sample really holds both separated and touching/overlapping pairs.
    assert (reference == 0).sum() > 500 and (reference > 0).sum() > 500


@pytest.mark.parametrize("shape", list(SHAPES))
def test_overlap_agrees_with_shapely(shape):
    rng = np.random.default_rng(11)
    pairs = _random_pairs(rng, 2000) + _special_pairs(rng, 2000)
    tol = 1e-6 if shape == "rectangle" else 1e-4  # the buffered spherocylinder is a polygon
    checked = 0
    for rod1, rod2 in pairs:
        a, b = _shapely_shape(rod1, shape), _shapely_shape(rod2, shape)
        if a.intersection(b).area > tol:
            assert _overlap(rod1, rod2, shape)
            checked += 1
        elif a.distance(b) > tol:
            assert not _overlap(rod1, rod2, shape)
            checked += 1
    assert checked > 3000


@pytest.mark.parametrize("shape", list(SHAPES))
def test_near_touching_pairs(shape):
    rng = np.random.default_rng(3)
    for rod1, rod2, target in _near_touching_pairs(rng, 1000, shape):
        gap = _gap(rod1, rod2, shape)
        assert gap == pytest.approx(max(target, 0.0), abs=1e-9)
        if target > 0:
            assert gap > 0 and not _overlap(rod1, rod2, shape)
        if target < 0:
            assert _overlap(rod1, rod2, shape)


@pytest.mark.parametrize("shape", list(SHAPES))
def test_touching_is_not_overlap(shape):
    # Two unit-diameter rods lying one on the other, exactly touching.
    rod1 = (0.0, 0.5, 0.0, 10.0, 1.0)
    rod2 = (3.0, 1.5, 0.0, 10.0, 1.0)
    assert _gap(rod1, rod2, shape) == 0.0
    assert not _overlap(rod1, rod2, shape)
    assert _overlap(rod1, (3.0, 1.4, 0.0, 10.0, 1.0), shape)


def _separation(rod1, rod2, shape):
    (x1, y1, t1, l1, d1), (x2, y2, t2, l2, d2) = rod1, rod2
    args = (x1, y1, np.cos(t1), np.sin(t1), l1, d1, x2, y2, np.cos(t2), np.sin(t2), l2, d2, SHAPES[shape])
    return rod_separation_cs(*args), rods_overlap_cs(*args)


@pytest.mark.parametrize("shape", list(SHAPES))
def test_separation_is_negative_exactly_on_overlap_and_moves_no_faster_than_a_few_times_the_rod(shape):
    rng = np.random.default_rng(17)
    pairs = _random_pairs(rng, 1000) + _special_pairs(rng, 1000)
    step = 1e-6  # no point of rod 2 moves farther than this (D)
    for rod1, rod2 in pairs:
        separation, overlap = _separation(rod1, rod2, shape)
        assert (separation < 0.0) == overlap
        assert separation <= _gap(rod1, rod2, shape) + 1e-12  # a lower bound on the gap
        x, y, theta, length, diameter = rod2
        direction = rng.uniform(0.0, 2.0 * np.pi)
        turn = rng.uniform(-1.0, 1.0) * step / np.hypot(length, diameter)  # bounding radius R: R * turn + shift <= step
        moved = (x + 0.5 * step * np.cos(direction), y + 0.5 * step * np.sin(direction), theta + turn, length, diameter)
        assert abs(_separation(rod1, moved, shape)[0] - separation) <= 4.0 * step


def test_rod_gaps_is_the_vectorised_rod_gap():
    rng = np.random.default_rng(5)
    rods = np.array([_random_rod(rng, spread=20.0) for _ in range(60)])
    pairs = np.array([(i, j) for i in range(60) for j in range(i + 1, 60)], dtype=np.int64)
    for shape in SHAPES:
        gaps = rod_gaps(rods[:, 0], rods[:, 1], rods[:, 2], rods[:, 3], rods[:, 4], SHAPES[shape], pairs)
        expected = [_gap(tuple(rods[i]), tuple(rods[j]), shape) for i, j in pairs]
        np.testing.assert_array_equal(gaps, expected)


@pytest.mark.parametrize("shape", list(SHAPES))
def test_bounding_box_floor_and_walls_agree_with_shapely(shape):
    rng = np.random.default_rng(9)
    for _ in range(500):
        rod = _random_rod(rng, near=(60.0, 40.0))
        xmin, ymin, xmax, ymax = _shapely_shape(rod, shape).bounds
        hx, hy = half_extents(*rod[2:], SHAPES[shape])
        tol = 1e-9 if shape == "rectangle" else 1e-4  # the buffered disc is a polygon
        assert rod[0] - hx == pytest.approx(xmin, abs=tol) and rod[0] + hx == pytest.approx(xmax, abs=tol)
        assert lowest_point(rod[1], *rod[2:], SHAPES[shape]) == pytest.approx(ymin, abs=tol)
        width = 120.0
        walls = box_clearance(*rod, SHAPES[shape], width, False)
        assert walls == pytest.approx(min(ymin, xmin, width - xmax), abs=tol)
        assert box_clearance(*rod, SHAPES[shape], width, True) == pytest.approx(ymin, abs=tol)


@pytest.mark.parametrize("shape", list(SHAPES))
def test_half_extents_of_all_is_half_extents_of_each(shape):
    rng = np.random.default_rng(4)
    rods = np.array([_random_rod(rng) for _ in range(50)])
    theta, length, diameter = rods[:, 2], rods[:, 3], rods[:, 4]
    half_x, half_y = half_extents_of_all(theta, length, diameter, SHAPES[shape])
    expected = np.array([half_extents(*rod[2:], SHAPES[shape]) for rod in rods])
    np.testing.assert_array_equal(half_x, expected[:, 0])
    np.testing.assert_array_equal(half_y, expected[:, 1])


def test_disc_is_a_spherocylinder_of_aspect_ratio_one():
    disc1 = (0.0, 0.0, 0.3, 1.0, 1.0)
    disc2 = (3.0, 4.0, -1.1, 1.0, 1.0)
    assert _gap(disc1, disc2, "spherocylinder") == pytest.approx(4.0)


def test_unknown_shape_is_a_clear_error():
    assert shape_code("spherocylinder") == 1
    with pytest.raises(InputError, match="shape"):
        shape_code("ellipse")


def test_shapely_reference_is_sane():
    # Guard the reference itself: two parallel rods one diameter apart have a gap of one diameter minus one.
    a = _rectangle(0, 0, 0, 10, 1)
    b = _rectangle(0, 2, 0, 10, 1)
    assert a.distance(b) == pytest.approx(1.0) and shapely.is_valid(a)
