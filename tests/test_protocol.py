"""Protocol knobs and presets of the Monte-Carlo pile: each knob does what it says, piles stay valid."""

import hashlib
import json

import numpy as np
import pandas as pd
import pytest
from test_pile import _assert_valid_pile

from rodsim.cli import main as rodsim_main
from rodsim.errors import InputError
from rodsim.pile import build_pile, pile_state
from rodsim.protocol import KNOBS, PRESETS, resolve_protocol
from rodsim.settle import TRIAL_STEP_D, draw_move

# sha256 of build_pile(12, 1, n_rods=100).table.to_numpy().tobytes(), built before the knobs existed (45e9e20)
PROJECT_FINGERPRINT = "cadefb691709c3bb66d000ccf3597fb5acf6b8f8a91c0ba79eb7e544f762ba4a"


def _fingerprint(pile):
    return hashlib.sha256(pile.table.to_numpy().tobytes()).hexdigest()


def test_protocol_project_is_the_default_pile_bit_for_bit():
    default = build_pile(12, 1, n_rods=100)
    project = build_pile(12, 1, n_rods=100, protocol="project")
    pd.testing.assert_frame_equal(default.table, project.table, check_exact=True)
    assert _fingerprint(default) == PROJECT_FINGERPRINT
    assert project.meta["protocol"] == "project" and project.meta["knobs"] == PRESETS["project"].as_dict()


def test_explicit_knobs_override_the_preset_and_the_rest_is_the_presets():
    name, paper = resolve_protocol("paper", lattice_d=0, window=None, pour_cover=0.2)
    assert name == "paper"
    assert paper.lattice_d == 0.0 and paper.pour_cover == 0.2
    assert paper.window == PRESETS["paper"].window == 5000  # None leaves the preset's value
    assert paper.lattice_stop == "last_node" and paper.mobile == "all"


def test_pile_json_records_the_preset_and_every_knob(tmp_path):
    out = tmp_path / "p.csv"
    with pytest.raises(SystemExit) as code:
        rodsim_main(["pile", "--alpha", "12", "--rods", "30", "--protocol", "paper", "--lattice-d", "0.5",
                     "--floor", "sticky", "--out", str(out)])
    assert code.value.code == 0
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["protocol"] == "paper" and set(meta["knobs"]) == set(KNOBS)
    assert meta["knobs"]["lattice_d"] == 0.5 and meta["knobs"]["floor"] == "sticky"
    assert meta["knobs"]["window"] == 5000 and meta["lattice_d"] == 0.5
    # the recorded knobs rebuild the same pile
    again = build_pile(12, 0, n_rods=30, protocol=meta["protocol"], **meta["knobs"])
    np.testing.assert_allclose(pd.read_csv(out)[["x", "y", "angle_deg"]], again.table[["x", "y", "angle_deg"]],
                               atol=1e-8)


@pytest.mark.parametrize("kwargs", [
    {"protocol": "paper"},
    {"protocol": "experiment"},
    {"pour_zone": "funnel", "funnel_width_l": 2.0, "funnel_x_frac": 0.3},
    {"floor": "sticky"},
    {"lattice_d": 0.5, "lattice_stop": "last_node", "shape": "spherocylinder"},
    {"max_turn_deg": 60.0, "periodic": True},
    {"initial_angles": "aligned", "pour_cover": 0.3, "mobile": "column"},
])
def test_piles_of_every_knob_have_no_overlaps_and_stay_in_the_box(kwargs):
    pile = build_pile(12, 3, n_rods=120, **kwargs)
    assert len(pile.table) == 120
    _assert_valid_pile(pile, kwargs.get("shape", "rectangle"))


def test_funnel_pour_makes_a_heap_whose_surface_slopes():
    width = 20 * 12
    pile = build_pile(12, 2, width_d=width, n_rods=240, pour_zone="funnel", funnel_width_l=2.0, mobile="column")
    _assert_valid_pile(pile, "rectangle")
    table = pile.table
    top = table.y + 6 * np.abs(np.sin(np.deg2rad(table.angle_deg))) + 0.5
    strip = np.clip((table.x / (width / 8)).astype(int), 0, 7)
    tops = top.groupby(strip).max().reindex(range(8), fill_value=0.0).to_numpy()
    # highest under the funnel (74 D), falling off to each side (53 and 46 D, then 9 and 8 D)
    centre, flanks, outer = tops[3:5].min(), tops[[2, 5]].max(), tops[[1, 6]].max()
    assert centre > 1.25 * flanks and outer < 0.3 * tops[[2, 5]].min()
    across = build_pile(12, 2, width_d=width, n_rods=240, mobile="column")
    top_across = across.table.y + 6 * np.abs(np.sin(np.deg2rad(across.table.angle_deg))) + 0.5
    assert tops.max() > 1.7 * top_across.max()  # poured across the box: 37 D at most
    # on a heap the lowest column top stays near the floor: surface lets every rod move, column the top layer
    surface = build_pile(12, 2, width_d=width, n_rods=240, pour_zone="funnel", funnel_width_l=2.0)
    last = [p.meta["groups"][-1] for p in (pile, surface)]
    assert last[1]["moving_rods"] == 240 and last[0]["moving_rods"] < 0.6 * 240  # 107


def test_fixed_energy_window_is_used_and_recorded():
    pile = build_pile(12, 1, n_rods=120, group_size=40, window=700)
    assert [group["window"] for group in pile.meta["groups"]] == [700] * 3
    assert pile.meta["window"] == 700 and pile.meta["window_per_moving_rod"] is None


def test_max_windows_caps_the_attempts_of_a_group():
    pile = build_pile(12, 1, n_rods=80, group_size=40, energy_tol=0.0, max_windows=3)
    for group in pile.meta["groups"]:
        assert group["attempted_moves"] == 3 * group["window"] and group["settled_by"] == "max_attempts"


def test_tolerance_in_rod_lengths_is_alpha_times_looser():
    in_d = build_pile(12, 1, n_rods=80, group_size=40, energy_tol=1e-3)
    in_l = build_pile(12, 1, n_rods=80, group_size=40, energy_tol=1e-3 / 12, energy_tol_unit="l")
    # 1e-3 / 12 L is 1e-3 D, up to rounding: the same moves
    assert in_l.meta["attempted_moves"] == in_d.meta["attempted_moves"]
    looser = build_pile(12, 1, n_rods=80, group_size=40, energy_tol=1e-3, energy_tol_unit="l")
    assert looser.meta["attempted_moves"] < in_d.meta["attempted_moves"]


@pytest.mark.parametrize("rule, expected", [
    ("all", lambda poured, group: poured),
    ("groups", lambda poured, group: group),
])
def test_which_rods_may_move(rule, expected):
    pile = build_pile(12, 1, n_rods=160, group_size=40, mobile=rule)
    poured = 0
    for group in pile.meta["groups"]:
        poured += group["rods_poured"]
        assert group["moving_rods"] == expected(poured, group["rods_poured"])


def test_last_groups_and_surface_depth_set_how_many_rods_move():
    two = build_pile(12, 1, n_rods=160, group_size=40, mobile="groups", mobile_groups=2)
    assert [g["moving_rods"] for g in two.meta["groups"]] == [40, 80, 80, 80]
    shallow = build_pile(12, 1, n_rods=160, group_size=40, mobile_depth_l=0.0)
    deep = build_pile(12, 1, n_rods=160, group_size=40, mobile_depth_l=3.0)
    moving = [[g["moving_rods"] for g in p.meta["groups"]] for p in (shallow, deep)]
    assert all(a <= b for a, b in zip(*moving)) and sum(moving[1]) > sum(moving[0])


def test_last_node_lattice_rule_leaves_rods_on_nodes_and_lets_them_go_farther():
    last = build_pile(12, 1, n_rods=60, lattice_d=0.25, lattice_stop="last_node")
    drop = build_pile(12, 1, n_rods=60, lattice_d=0.25)
    _assert_valid_pile(last, "rectangle")
    for column in ("x", "y"):
        nodes = last.table[column] / 0.25
        np.testing.assert_allclose(nodes, np.round(nodes), atol=1e-9)
    rate = [p.meta["accepted_moves"] / p.meta["attempted_moves"] for p in (last, drop)]
    assert rate[0] > 1.5 * rate[1]  # most blocked lattice moves still reach a node on the way


def _pair_order(table, near, far):
    """Mean cos 2(theta_i - theta_j) over the pairs of rods whose centres are ``near`` to ``far`` apart (D)."""
    xy = table[["x", "y"]].to_numpy()
    theta = np.deg2rad(table.angle_deg.to_numpy())
    distance = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
    i, j = np.nonzero(np.triu((distance >= near) & (distance < far), 1))
    return float(np.mean(np.cos(2 * (theta[i] - theta[j]))))


def test_aligned_initial_angles_give_short_range_order_in_the_poured_group():
    # one dense group, stopped after its first move: the rods as poured
    poured = {angles: build_pile(12, 4, n_rods=200, group_size=200, pour_cover=0.3, window=1, energy_tol=1e9,
                                 initial_angles=angles).table for angles in ("uniform", "aligned")}
    # pairs L/2 to L apart: 0.29 aligned (domains 1 L wide), 0.06 uniform; closer pairs are aligned
    # in both by the rods' excluded area (0.88 and 0.74 within L/2)
    uniform, aligned = (_pair_order(poured[a], 6.0, 12.0) for a in ("uniform", "aligned"))
    assert aligned > 0.22 and abs(uniform) < 0.1
    assert _pair_order(poured["aligned"], 0.0, 6.0) > _pair_order(poured["uniform"], 0.0, 6.0) + 0.08


def test_rotation_drawn_apart_from_the_step():
    pile = build_pile(12, 1, n_rods=5)
    tied_box = pile_state(pile.table, {**pile.meta, "max_step_d": 0.1})[1]
    free_box = pile_state(pile.table, {**pile.meta, "max_step_d": 0.1,
                                       "knobs": {**pile.meta["knobs"], "max_turn_deg": 30.0}})[1]
    np.random.seed(0)
    tied = np.array([draw_move(50.0, 50.0, tied_box) for _ in range(2000)])
    free = np.array([draw_move(50.0, 50.0, free_box) for _ in range(2000)])
    assert np.abs(tied[:, 2]).max() <= 0.1 / tied_box.radius  # the tip travels at most the step
    assert np.abs(free[:, 2]).max() == pytest.approx(np.deg2rad(30.0), rel=0.01)
    assert np.hypot(free[:, 0], free[:, 1]).max() <= 0.1  # the displacement alone keeps to the step


def test_sticky_floor_keeps_the_angle_a_rod_landed_at():
    flat, sticky = ([build_pile(12, seed, n_rods=1, floor=floor, energy_tol=1e-4, window=2000).table.iloc[0]
                     for seed in range(8)]
                    for floor in ("flat", "sticky"))
    # on the flat floor all but a rod that landed upright (seed 3) fall flat
    assert np.median([abs(rod.angle_deg) for rod in flat]) < 0.5
    tilts = np.array([abs(rod.angle_deg) for rod in sticky])
    assert np.median(tilts) > 30.0  # 58 degrees (8 rods)
    for rod in sticky:  # resting on the floor by its lowest point
        lowest = rod.y - 6 * abs(np.sin(np.deg2rad(rod.angle_deg))) - 0.5 * abs(np.cos(np.deg2rad(rod.angle_deg)))
        assert 0.0 <= lowest < TRIAL_STEP_D


def test_dense_pour_fills_its_zone_to_the_cover_asked():
    for cover, per_l2 in ((0.1, 2.0), (0.33, 8.0)):
        pile = build_pile(12, 1, n_rods=80, group_size=40, pour_cover=cover, pour_rods_per_l2=per_l2)
        x_low, x_high, y_low, y_high = pile.meta["groups"][0]["pour_zone_d"]
        covered = 40 * 12 / ((x_high - x_low) * (y_high - y_low))
        assert covered == pytest.approx(min(cover, per_l2 / 12))


def test_paper_preset_pile():
    pile = build_pile(12, 1, n_rods=60, group_size=30, protocol="paper")
    assert [g["window"] for g in pile.meta["groups"]] == [5000, 5000]
    assert [g["moving_rods"] for g in pile.meta["groups"]] == [30, 60]
    nodes = pile.table[["x", "y"]].to_numpy()  # lattice of 1 D
    np.testing.assert_allclose(nodes, np.round(nodes), atol=1e-9)


@pytest.mark.parametrize("knobs, name", [
    ({"pour_cover": 0}, "pour_cover"),
    ({"pour_rods_per_l2": -1}, "pour_rods_per_l2"),
    ({"pour_zone": "hopper"}, "pour_zone"),
    ({"funnel_width_l": 0}, "funnel_width_l"),
    ({"pour_zone": "funnel", "funnel_x_frac": 1.5}, "funnel_x_frac"),
    ({"initial_angles": "nematic"}, "initial_angles"),
    ({"domain_l": 0}, "domain_l"),
    ({"mobile": "some"}, "mobile"),
    ({"mobile_depth_l": -1}, "mobile_depth_l"),
    ({"mobile_groups": 1.5}, "mobile_groups"),
    ({"window": -5}, "window"),
    ({"window_per_rod": 0}, "window_per_rod"),
    ({"energy_tol": float("inf")}, "energy_tol"),
    ({"energy_tol_unit": "m"}, "energy_tol_unit"),
    ({"max_windows": 0}, "max_windows"),
    ({"lattice_d": -1}, "lattice_d"),
    ({"lattice_stop": "nearest"}, "lattice_stop"),
    ({"max_turn_deg": "big"}, "max_turn_deg"),
    ({"floor": "bumpy"}, "floor"),
    ({"group_size": True}, "group_size"),
    ({"protocol": "lab"}, "protocol"),
    ({"springiness": 0.5}, "springiness"),
])
def test_bad_knob_values_give_one_line_errors_naming_the_knob(knobs, name):
    with pytest.raises(InputError) as info:
        build_pile(12, 1, n_rods=5, **knobs)
    assert str(info.value).startswith(name) and "\n" not in str(info.value)


def test_command_line_names_a_bad_knob(tmp_path, capsys):
    with pytest.raises(SystemExit) as code:
        rodsim_main(["pile", "--alpha", "12", "--pour-cover", "-1", "--out", str(tmp_path / "bad.csv")])
    assert code.value.code == 2
    assert capsys.readouterr().err.strip().endswith("pour_cover: must be positive, got -1.0")
    assert list(tmp_path.iterdir()) == []
