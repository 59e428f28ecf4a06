"""Continuing a finished pile: no overlaps, no centre rises, the energy never grows, reproducible."""

import numpy as np
import pandas as pd
import pytest
from test_pile import _assert_valid_pile

from rodsim.continuation import continue_pile
from rodsim.errors import InputError
from rodsim.pile import build_pile


@pytest.fixture(scope="module", params=[("rectangle", False), ("spherocylinder", True)], ids=["walls", "periodic"])
def finished(request):
    shape, periodic = request.param
    return build_pile(8, seed=4, shape=shape, n_rods=90, width_d=60, periodic=periodic), shape


@pytest.fixture(scope="module")
def continued(finished):
    pile, _ = finished
    return continue_pile(pile, 60, seed=11)


def test_continuing_leaves_no_overlap_and_stays_in_the_box(finished, continued):
    _, shape = finished
    _assert_valid_pile(continued, shape)


def test_no_centre_rises_and_the_energy_drop_is_what_the_rods_lost(finished, continued):
    pile, _ = finished
    before, after = pile.table, continued.table
    assert (after.y.to_numpy() <= before.y.to_numpy()).all()
    record = continued.meta["continuations"][-1]
    lost = float((before.y - after.y).sum())
    assert lost >= 0.0
    assert record["energy_drop_d"] == pytest.approx(lost, abs=1e-9)
    # the check is not empty: rods did move
    assert record["accepted_moves"] > 0 and record["rods_moved"] > 0
    assert record["attempted_moves"] == 60 * len(before)


def test_unmoved_rods_keep_their_rows_and_meta_records_the_continuation(finished, continued):
    pile, _ = finished
    moved = (continued.table[["x", "y", "angle_deg"]] != pile.table[["x", "y", "angle_deg"]]).any(axis=1)
    assert int(moved.sum()) == continued.meta["continuations"][-1]["rods_moved"]
    pd.testing.assert_frame_equal(continued.table[~moved], pile.table[~moved])
    assert continued.meta["continuations"][-1]["attempts_per_rod"] == 60
    assert continued.meta["continuations"][-1]["seed"] == 11
    assert continued.meta["alpha"] == pile.meta["alpha"] and continued.meta["seed"] == pile.meta["seed"]
    again = continue_pile(continued, 5, seed=1)
    assert [record["attempts_per_rod"] for record in again.meta["continuations"]] == [60, 5]


def test_same_seed_same_result_other_seed_other_result(finished, continued):
    pile, _ = finished
    pd.testing.assert_frame_equal(continue_pile(pile, 60, seed=11).table, continued.table)
    assert not continue_pile(pile, 60, seed=12).table.equals(continued.table)


def test_zero_attempts_return_the_same_table(finished):
    pile, _ = finished
    same = continue_pile(pile, 0, seed=3)
    pd.testing.assert_frame_equal(same.table, pile.table)
    assert same.meta["continuations"][-1]["attempted_moves"] == 0
    assert pile.meta.get("continuations") is None  # the parent is not changed


def test_the_energy_never_grows_chunk_after_chunk(finished):
    pile, _ = finished
    energies = [pile.table.y.sum()]
    for seed in range(4):
        pile = continue_pile(pile, 10, seed=seed)
        energies.append(pile.table.y.sum())
    assert np.all(np.diff(energies) <= 0.0)


@pytest.mark.parametrize("attempts, seed", [(-1, 0), (2.5, 0), (True, 0), (3, -1), (3, 1.5)])
def test_nonsense_parameters_are_refused(finished, attempts, seed):
    pile, _ = finished
    with pytest.raises(InputError, match="attempts_per_rod|seed"):
        continue_pile(pile, attempts, seed=seed)
