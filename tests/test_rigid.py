"""The rigid-body engine: rods at rest without overlap, inside the box, reproducible; friction and aligned pours."""

import json
import sys

import numpy as np
import pandas as pd
import pytest
import shapely
from shapely.geometry import LineString

from rodsim.cli import main as rodsim_main
from rodsim.errors import InputError
from rodsim.pile import write_pile
from rodsim.rigid import (
    OVERLAP_BOUND_D,
    build_rigid_pile,
    bundle_sizes,
    overlap_depths_d,
)

pytest.importorskip("pymunk")

from test_pile import _outline  # noqa: E402  (after the pymunk skip)

SMALL = {"width_d": 36.0, "n_rods": 60}  # alpha 6: two groups of 30 rods, about a second


def _assert_at_rest_in_box(pile, shape):
    """No two rods share a region thicker than OVERLAP_BOUND_D (shapely); every rod inside the box."""
    outlines = [_outline(row, shape) for row in pile.table.itertuples()]
    cores = [o.buffer(-OVERLAP_BOUND_D / 2) for o in outlines]  # two cores meet only where rods overlap that deep
    first, second = shapely.STRtree(cores).query(cores, predicate="intersects")
    assert [(i, j) for i, j in zip(first, second) if i < j] == []
    bounds = np.array([o.bounds for o in outlines])
    width = pile.meta["box_width"]
    assert bounds[:, 0].min() > -OVERLAP_BOUND_D and bounds[:, 2].max() < width + OVERLAP_BOUND_D
    assert bounds[:, 1].min() > -OVERLAP_BOUND_D
    assert pile.meta["max_overlap_d"] <= OVERLAP_BOUND_D


@pytest.fixture(scope="module")
def rectangles():
    return build_rigid_pile(6, seed=3, **SMALL)


def test_rectangles_rest_in_the_box_without_overlap(rectangles):
    _assert_at_rest_in_box(rectangles, "rectangle")
    assert len(rectangles.table) == 60
    assert all(group["settled_by"] == "rest" for group in rectangles.meta["groups"])
    # at rest: every rod leans on another rod or on the floor (none hangs in the pour zone)
    outlines = [_outline(row, "rectangle") for row in rectangles.table.itertuples()]
    floor = LineString([(0, 0), (36, 0)])
    gaps = [min([floor.distance(o)] + [o.distance(p) for p in outlines if p is not o]) for o in outlines]
    assert max(gaps) < 0.01


@pytest.mark.parametrize("alpha, width_d", [(6, 36.0), (1, 10.0)])
def test_spherocylinders_and_discs_rest_in_the_box_without_overlap(alpha, width_d):
    pile = build_rigid_pile(alpha, seed=3, shape="spherocylinder", width_d=width_d, n_rods=60)
    _assert_at_rest_in_box(pile, "spherocylinder")


def test_the_table_keeps_the_contract_and_the_meta_records_the_engine(rectangles, tmp_path):
    table = rectangles.table
    assert list(table.columns) == ["x", "y", "angle_deg", "length", "diameter"]
    assert ((table.angle_deg > -90) & (table.angle_deg <= 90)).all()
    meta = rectangles.meta
    assert meta["engine"] == "rigid" and meta["friction"] == 0.5 and meta["restitution"] == 0.1
    assert meta["seed"] == 3 and meta["box_width"] == 36.0 and meta["rods"] == 60 and meta["steps"] > 0
    write_pile(rectangles, tmp_path / "pile.csv")
    assert json.loads((tmp_path / "pile.json").read_text())["initial_angles"] == "uniform"


def test_the_same_seed_gives_the_same_pile_and_another_seed_another(rectangles):
    pd.testing.assert_frame_equal(build_rigid_pile(6, seed=3, **SMALL).table, rectangles.table, check_exact=True)
    assert not np.allclose(build_rigid_pile(6, seed=4, **SMALL).table.x, rectangles.table.x)


def test_overlap_depths_see_planted_overlaps():
    # two flat rods 0.7 D apart (0.3 D deep), a third crossing the right wall by 0.25 D, and one clear
    table = pd.DataFrame({"x": [10.0, 10.0, 33.25, 20.0], "y": [2.0, 2.7, 5.0, 9.0], "angle_deg": [0.0, 0.0, 0.0, 90.0],
                          "length": 6.0, "diameter": 1.0})
    assert overlap_depths_d(table, "rectangle", 36.0) == pytest.approx([0.3, 0.3, 0.25, 0.0], abs=1e-9)


def test_bundles_are_chains_of_near_parallel_rods_side_by_side():
    # rods 0-2 side by side (1.05 D apart, 0-3 degrees), 3 touching 2 end to end, 4 across 0, 5 alone
    table = pd.DataFrame({"x": [10.0, 10.2, 10.4, 16.45, 10.0, 30.0], "y": [1.0, 2.05, 3.1, 3.1, 6.5, 20.0],
                          "angle_deg": [0.0, 3.0, 0.0, 0.0, 90.0, 0.0], "length": 6.0, "diameter": 1.0})
    assert bundle_sizes(table).tolist() == [3, 1, 1, 1]
    assert bundle_sizes(table, max_angle_deg=2.0).tolist() == [1, 1, 1, 1, 1, 1]


def test_friction_makes_the_pile_taller_and_steeper():
    """Measured (alpha 6, one group of 30 rods, seeds 11-14): rods steeper than 20 degrees 0.17 of
    them without friction, 0.65 at friction 1; the highest centre 6.2 D against 8.7 D."""
    steep, top = {}, {}
    for friction in (0.0, 1.0):
        tables = [build_rigid_pile(6, seed=seed, friction=friction, width_d=36.0, n_rods=30).table
                  for seed in (11, 12, 13, 14)]
        steep[friction] = np.mean([(np.abs(t.angle_deg) > 20).mean() for t in tables])
        top[friction] = np.mean([t.y.max() for t in tables])
    assert steep[0.0] < 0.22 and steep[1.0] > 0.55
    assert top[1.0] > top[0.0] + 1.8


def test_an_aligned_pour_gives_bundles_of_touching_rods(rectangles):
    pile = build_rigid_pile(6, seed=3, initial_angles="aligned", **SMALL)
    _assert_at_rest_in_box(pile, "rectangle")
    # measured: the largest bundle 17 rods, 85 % of rods in bundles of 3 or more (uniform pour: 9, 67 %)
    sizes = bundle_sizes(pile.table)
    assert sizes.sum() == 60 and sizes[0] >= 12
    assert sizes[sizes >= 3].sum() / 60 > 0.8
    uniform = bundle_sizes(rectangles.table)
    assert uniform[0] < 12 and uniform[uniform >= 3].sum() / 60 < 0.72


@pytest.mark.parametrize("keyword, value, named", [
    ("friction", -0.1, "friction"), ("restitution", 1.5, "restitution"), ("restitution", -0.1, "restitution"),
    ("initial_angles", "random", "initial_angles"), ("alpha", 0.5, "alpha"), ("width_d", 5.0, "width_d"),
])
def test_bad_parameters_are_refused(keyword, value, named):
    kwargs = {"alpha": 6, **SMALL, keyword: value}
    with pytest.raises(InputError, match=named):
        build_rigid_pile(**kwargs)


def test_cli_builds_a_rigid_pile(tmp_path, capsys):
    out = tmp_path / "pile.csv"
    with pytest.raises(SystemExit) as exit_info:
        rodsim_main(["pile", "--engine", "rigid", "--friction", "0.3", "--restitution", "0", "--alpha", "6",
                     "--seed", "2", "--width-d", "36", "--rods", "30", "--out", str(out)])
    assert exit_info.value.code == 0
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["engine"] == "rigid" and meta["friction"] == 0.3 and meta["restitution"] == 0.0
    assert len(pd.read_csv(out)) == 30


@pytest.mark.parametrize("argv, named", [
    (["--engine", "rigid", "--window", "100"], "--window"),
    (["--friction", "0.3"], "--friction"),
])
def test_cli_refuses_options_of_the_other_engine(tmp_path, capsys, argv, named):
    with pytest.raises(SystemExit) as exit_info:
        rodsim_main(["pile", "--alpha", "6", "--rods", "5", "--out", str(tmp_path / "p.csv"), *argv])
    assert exit_info.value.code != 0 and named in capsys.readouterr().err


def test_without_pymunk_the_rigid_engine_says_how_to_install_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "pymunk", None)
    with pytest.raises(InputError, match="pip install pymunk"):
        build_rigid_pile(6, **SMALL)
