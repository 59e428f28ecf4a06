"""The Monte-Carlo simulator: exact non-overlap, no tunnelling, gravity, reproducibility, errors."""

import json

import numpy as np
import pandas as pd
import pytest
import shapely
from numba import njit
from shapely.geometry import LineString, Polygon

from rodsim.cli import main as rodsim_main
from rodsim.errors import InputError
from rodsim.geometry import SHAPES
from rodsim.pile import build_pile, pile_state, write_pile
from rodsim.settle import TRIAL_STEP_D, attempt_move, draw_move, settle
from rodvision.measures import measure_pile


def _outline(row, shape):
    """The rod as a shapely polygon (spherocylinders: the axis buffered, a polygon inside the true shape)."""
    theta = np.deg2rad(row.angle_deg)
    c, s = np.cos(theta), np.sin(theta)
    if shape == "rectangle":
        corners = [(u * row.length / 2, v * row.diameter / 2) for u, v in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
        return Polygon([(row.x + u * c - v * s, row.y + u * s + v * c) for u, v in corners])
    half = (row.length - row.diameter) / 2
    axis = LineString([(row.x - half * c, row.y - half * s), (row.x + half * c, row.y + half * s)])
    return axis.buffer(row.diameter / 2, quad_segs=32) if half > 0 else shapely.Point(row.x, row.y).buffer(row.diameter / 2, quad_segs=32)


def _assert_valid_pile(pile, shape):
    table, width = pile.table, pile.meta["box_width"]
    outlines = [_outline(row, shape) for row in table.itertuples()]
    if pile.meta["periodic"]:  # images one box width to each side take part too
        outlines = outlines + [shapely.affinity.translate(o, dx) for dx in (-width, width) for o in outlines]
    tree = shapely.STRtree(outlines)
    first, second = tree.query(outlines, predicate="intersects")
    crossing = [(i, j) for i, j in zip(first, second) if i < j and i % len(table) != j % len(table)]
    assert crossing == [], f"{len(crossing)} overlapping pairs"
    bounds = np.array([o.bounds for o in outlines[: len(table)]])
    assert bounds[:, 1].min() >= 0.0
    if not pile.meta["periodic"]:
        assert bounds[:, 0].min() >= 0.0 and bounds[:, 2].max() <= width
    else:
        assert table.x.min() >= 0.0 and table.x.max() < width


@pytest.mark.parametrize(
    "alpha, n_rods, width_factor",
    [(1, 150, 10), (12, 150, 10), (100, 80, 4), (1000, 50, 3)],
)
@pytest.mark.parametrize("shape", list(SHAPES))
def test_finished_pile_has_no_overlaps_and_stays_in_the_box(alpha, n_rods, width_factor, shape):
    pile = build_pile(alpha, seed=3, shape=shape, n_rods=n_rods, width_d=width_factor * alpha + 2)
    assert len(pile.table) == n_rods
    _assert_valid_pile(pile, shape)


def test_a_built_pile_packs_orders_and_touches_like_a_random_pile_of_rods():
    # 300 rods of alpha 10 in a box 6 L wide: over 18 seeds the bulk packing fraction measured
    # 0.49-0.56 (mean 0.52), Q 0.12-0.38 (mean 0.29), the bulk contact number 3.31-3.77 (mean 3.53).
    phi, q, z = [], [], []
    for seed in (41, 42, 43):
        pile = build_pile(10, seed=seed, n_rods=300, width_d=60)
        scalars = measure_pile(pile.table, box_width_d=pile.meta["box_width"], n_bootstrap=0, with_curves=False).scalars
        assert scalars["n_rods_bulk"] >= 140  # the bulk window holds about half the rods
        assert 0.47 <= scalars["packing_fraction"] <= 0.58
        assert 0.05 <= scalars["Q"] <= 0.5  # more flat than upright, far from a lattice (Q = 1)
        assert 3.2 <= scalars["contact_number"] <= 3.9
        # the loose layer under the free surface makes the whole pile less dense than its bulk
        assert scalars["packing_fraction_whole"] < scalars["packing_fraction"]
        phi.append(scalars["packing_fraction"]), q.append(scalars["Q"]), z.append(scalars["contact_number"])
    assert 0.49 <= np.mean(phi) <= 0.56
    assert 0.15 <= np.mean(q) <= 0.40
    assert 3.35 <= np.mean(z) <= 3.72


def test_periodic_pile_has_no_overlaps_through_the_sides():
    pile = build_pile(12, seed=4, n_rods=150, periodic=True)
    _assert_valid_pile(pile, "rectangle")
    # Rods straddle the periodic sides (a wall would forbid it).
    half_width = pile.table.length / 2 * np.abs(np.cos(np.deg2rad(pile.table.angle_deg)))
    assert ((pile.table.x < half_width) | (pile.table.x > pile.meta["box_width"] - half_width)).any()


def _state(poses, alpha, shape="rectangle"):
    """A hand-built pile of rods (x, y, theta_rad) in a box 10 L wide: returns rods, box, cells."""
    table = pd.DataFrame(poses, columns=["x", "y", "theta"]).assign(
        angle_deg=lambda t: np.rad2deg(t.theta), length=float(alpha), diameter=1.0
    )
    meta = {"shape": shape, "box_width": 10.0 * alpha, "periodic": False, "max_step_d": alpha / 6, "lattice_d": None}
    return pile_state(table, meta)


def _move(i, dx, dy, dtheta, rods, box, cells):
    n = rods.x.size
    scratch = np.empty(cells.counts.size, np.int64), np.empty(n, np.int64), np.full(n, -1, np.int64)
    return attempt_move(i, dx, dy, dtheta, rods, box, cells, *scratch)


@pytest.mark.parametrize("shape", list(SHAPES))
def test_no_tunnelling_a_long_rod_falling_fast_stops_on_a_thin_rod(shape):
    # Rod 0 (L = 1000 D, 1 D thick) lies across the path of rod 1, 1 D above it; rod 1 is asked
    # to fall 160 D in one move, which would put it wholly below rod 0 without overlapping it.
    rods, box, cells = _state([(5000.0, 300.0, 0.0), (5100.0, 302.0, 0.0)], alpha=1000, shape=shape)
    moved, drop = _move(1, 0.0, -160.0, 0.0, rods, box, cells)
    assert moved
    assert 301.0 <= rods.y[1] < 301.0 + TRIAL_STEP_D  # resting on rod 0
    assert drop == pytest.approx(1.0, abs=TRIAL_STEP_D)
    # The same with a crossing rod falling and turning: it stops on rod 0, above it.
    rods, box, cells = _state([(5000.0, 300.0, 0.0), (5000.0, 305.0, 0.002)], alpha=1000, shape=shape)
    moved, _ = _move(1, 0.0, -150.0, -0.004, rods, box, cells)
    assert moved and rods.y[1] > 300.0


def test_a_rod_touching_another_can_still_slide_off_it():
    # Rod 1 lies on the right end of rod 0, 1e-4 D above it; a sideways move is not blocked by the contact.
    rods, box, cells = _state([(50.0, 0.5, 0.0), (61.0, 1.5 + 1e-4, 0.0)], alpha=12)
    # A path into rod 0 is blocked at once ...
    moved, _ = _move(1, -1.0, -0.5, 0.0, rods, box, cells)
    assert not moved and rods.x[1] == 61.0
    # ... a sideways one is not blocked by the contact ...
    moved, drop = _move(1, 1.9, 0.0, 0.0, rods, box, cells)
    assert moved and rods.x[1] == pytest.approx(62.9) and drop == 0.0
    # ... and once clear of rod 0 the rod falls to the floor.
    moved, drop = _move(1, 0.0, -1.5, 0.0, rods, box, cells)
    assert moved and 0.5 <= rods.y[1] < 0.5 + TRIAL_STEP_D


@pytest.mark.parametrize("shape", list(SHAPES))
def test_moves_never_raise_a_centre_and_move_one_rod_only(shape):
    pile = build_pile(12, seed=5, shape=shape, n_rods=60)
    rods, box, cells = _state(
        list(zip(pile.table.x, pile.table.y, np.deg2rad(pile.table.angle_deg))), alpha=12, shape=shape
    )
    rng = np.random.default_rng(0)
    np.random.seed(0)
    moved_any = 0
    for _ in range(3000):
        i = int(rng.integers(rods.x.size))
        before = np.array([rods.x, rods.y, rods.theta])
        dx, dy, dtheta = draw_move(rods.x[i], rods.y[i], box)
        dx, dy, dtheta = 3 * dx, 3 * dy, 3 * dtheta  # bigger than the default moves
        moved, drop = _move(i, dx, dy, dtheta, rods, box, cells)
        after = np.array([rods.x, rods.y, rods.theta])
        assert rods.y[i] <= before[1, i] and drop >= 0.0
        others = np.arange(rods.x.size) != i
        np.testing.assert_array_equal(after[:, others], before[:, others])
        moved_any += moved
    assert moved_any > 30
    moved_table = pd.DataFrame(
        {"x": rods.x, "y": rods.y, "angle_deg": np.rad2deg(rods.theta), "length": 12.0, "diameter": 1.0}
    )
    _assert_valid_pile(type(pile)(moved_table, pile.meta), shape)


@njit
def _moves_one_by_one(active, rods, box, cells, n_moves, seed):
    """The moves of ``settle`` (same seed, no energy window) made through draw_move and attempt_move."""
    np.random.seed(seed)
    n = rods.x.size
    cell_scratch, candidates, blockers = np.empty(cells.counts.size, np.int64), np.empty(n, np.int64), np.full(n, -1)
    for _ in range(n_moves):
        i = active[np.random.randint(active.size)]
        dx, dy, dtheta = draw_move(rods.x[i], rods.y[i], box)
        attempt_move(i, dx, dy, dtheta, rods, box, cells, cell_scratch, candidates, blockers)


@pytest.mark.parametrize("shape, periodic", [("rectangle", False), ("spherocylinder", False), ("rectangle", True)])
def test_the_move_loops_shortcut_changes_no_move(shape, periodic):
    # settle decides most moves on an estimate of their first trial pose (no sine or cosine):
    # the same moves, bit for bit, as working each one out exactly.
    pile = build_pile(12, seed=3, shape=shape, n_rods=80, periodic=periodic)
    fast, slow = pile_state(pile.table, pile.meta), pile_state(pile.table, pile.meta)
    active = np.arange(len(pile.table))
    attempted, accepted, _, _ = settle(active, *fast, 20000, -np.inf, 20000, 7)
    _moves_one_by_one(active, *slow, 20000, 7)
    assert attempted == 20000 and accepted > 500
    for ours, exact in zip(fast[0], slow[0]):
        np.testing.assert_array_equal(ours, exact)


@pytest.mark.parametrize("periodic", [False, True])
def test_the_cell_list_keeps_every_rods_bounding_box_beside_it(periodic):
    pile = build_pile(12, seed=2, n_rods=80, periodic=periodic)
    rods, box, cells = pile_state(pile.table, pile.meta)
    attempted, accepted, _, _ = settle(np.arange(rods.x.size), rods, box, cells, 20000, -np.inf, 20000, 5)
    assert accepted > 1000
    listed = []
    for cell in range(cells.counts.size):
        for k in range(cells.counts[cell]):
            j = cells.members[cell, k]
            listed.append(j)
            assert cells.rod_cell[j] == cell and cells.rod_slot[j] == k
            assert tuple(cells.boxes[cell, k]) == (rods.x[j], rods.y[j], rods.hx[j], rods.hy[j])
    assert sorted(listed) == list(range(rods.x.size))


@pytest.mark.parametrize("alpha", [12, 100])
def test_a_single_rod_dropped_on_the_floor_ends_lying_flat_on_it(alpha):
    pile = build_pile(alpha, seed=2, n_rods=1, energy_tol=1e-4)
    rod = pile.table.iloc[0]
    assert abs(rod.angle_deg) < 0.5
    assert 0.5 <= rod.y < 0.5 + alpha * np.sin(np.deg2rad(0.5))


def test_same_seed_same_pile_different_seed_different_pile():
    first = build_pile(12, seed=8, n_rods=80)
    again = build_pile(12, seed=8, n_rods=80)
    other = build_pile(12, seed=9, n_rods=80)
    pd.testing.assert_frame_equal(first.table, again.table, check_exact=True)
    assert first.meta["attempted_moves"] == again.meta["attempted_moves"]
    assert not np.allclose(first.table.x, other.table.x)


def test_lattice_snaps_centres_to_nodes():
    pile = build_pile(12, seed=1, n_rods=60, lattice_d=0.25)
    _assert_valid_pile(pile, "rectangle")
    for column in ("x", "y"):
        nodes = pile.table[column] / 0.25
        np.testing.assert_allclose(nodes, np.round(nodes), atol=1e-9)


def test_height_target_stops_the_pile_when_it_is_high_across_the_box():
    pile = build_pile(12, seed=1, width_d=60, height_d=30)
    assert pile.meta["stopped_because"] == "height"
    assert pile.meta["surface_min_d"] >= 30
    # Every strip of the box one rod length wide holds a rod reaching that high.
    tops = pile.table.y + pile.table.length / 2 * np.abs(np.sin(np.deg2rad(pile.table.angle_deg))) + 0.5
    for left in np.arange(0, 60, 12):
        in_strip = (pile.table.x > left - 6.5) & (pile.table.x < left + 18.5)
        assert tops[in_strip].max() >= 30


def test_energy_window_scales_with_the_moving_rods():
    pile = build_pile(12, seed=1, n_rods=120, group_size=40)
    for group in pile.meta["groups"]:
        assert group["window"] == 10 * group["moving_rods"]
        assert group["settled_by"] == "energy_window"
    assert pile.meta["groups"][1]["moving_rods"] > 40  # the pile's surface moves too


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"alpha": 0}, "alpha"),
        ({"alpha": -3}, "alpha"),
        ({"alpha": 12, "width_d": -5}, "width_d"),
        ({"alpha": 12, "width_d": 8}, "width_d"),
        ({"alpha": 12, "periodic": True, "width_d": 30}, "width_d"),
        ({"alpha": 12, "n_rods": 0}, "n_rods"),
        ({"alpha": 12, "max_step_d": 0}, "max_step_d"),
        ({"alpha": 12, "shape": "ellipse"}, "shape"),
        ({"alpha": 12, "lattice_d": 5.0}, "lattice_d"),
        ({"alpha": "twelve"}, "alpha"),
    ],
)
def test_nonsense_parameters_give_one_line_errors(kwargs, name):
    alpha = kwargs.pop("alpha")
    with pytest.raises(InputError) as info:
        build_pile(alpha, **kwargs)
    assert str(info.value).startswith(name) and "\n" not in str(info.value)


def test_write_pile_and_the_command_line(tmp_path, capsys):
    pile = build_pile(12, seed=1, n_rods=30)
    write_pile(pile, tmp_path / "api.csv")
    assert json.loads((tmp_path / "api.json").read_text()) == json.loads(json.dumps(pile.meta))
    with pytest.raises(SystemExit) as code:
        rodsim_main(["pile", "--alpha", "12", "--seed", "1", "--rods", "30", "--out", str(tmp_path / "cli.csv")])
    assert code.value.code == 0
    cli_table = pd.read_csv(tmp_path / "cli.csv")
    np.testing.assert_allclose(cli_table[["x", "y", "angle_deg"]], pile.table[["x", "y", "angle_deg"]], atol=1e-8)
    meta = json.loads((tmp_path / "cli.json").read_text())
    for key in ("alpha", "seed", "shape", "box_width", "attempted_moves", "accepted_moves", "wall_time_s", "groups", "version"):
        assert key in meta
    assert meta["shape"] == "rectangle" and meta["box_width"] == 120 and meta["rods"] == 30


def test_command_line_refuses_nonsense_and_writes_nothing(tmp_path, capsys):
    with pytest.raises(SystemExit) as code:
        rodsim_main(["pile", "--alpha", "0", "--out", str(tmp_path / "bad.csv")])
    assert code.value.code == 2
    message = capsys.readouterr().err.strip()
    assert "alpha" in message and "\n" not in message
    assert list(tmp_path.iterdir()) == []
