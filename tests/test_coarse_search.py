"""Which trials the coarse search of the rod diameter runs (rodvision.detection.calibrate.coarse_trials and
coarse_diameter_px, the edge-width route of the calibration, called here directly: where the bands
or the lines' spacing give D, estimate_rod_size_px does not run it), and that it still finds the
rods' width where it once went wrong."""

import numpy as np
import pytest

from rodvision.detection import calibrate
from rodvision.detection.calibrate import estimate_rod_size_px
from test_calibrate import _photo_in_cell

NO_NEIGHBOURS = np.array([])


def _trial(trial_d, n_long, width_px, nearest_px=NO_NEIGHBOURS):
    """A coarse trial as :func:`rodvision.detection.calibrate._measured_trial` gives it."""
    return float(trial_d), n_long, width_px, nearest_px


# The bright lines' trials on the benchmark photo (8 px/D): the 7.14 px trial measures 8.13 px,
# agreeing with itself, and 48 of its lines lie one rod width beside another; the 9.28 px trial
# measures 13.06 px beside lines along pairs of rods.
ROD_WIDTH_APART = np.r_[np.full(48, 8.0), np.full(22, np.inf)]
ON_LINES = [_trial(4.23, 25, 8.08), _trial(5.49, 44, 8.10), _trial(7.14, 70, 8.13, ROD_WIDTH_APART)]


def test_search_stops_at_the_first_trial_past_an_agreeing_width():
    beyond = _trial(9.28, 116, 13.06)
    assert calibrate._past_the_rods(ON_LINES + [beyond], beyond)
    # Not while the last trial is narrower than the width, nor where it agrees with itself.
    assert not calibrate._past_the_rods(ON_LINES, ON_LINES[-1])
    agreeing = _trial(9.28, 116, 9.0)
    assert not calibrate._past_the_rods(ON_LINES + [agreeing], agreeing)
    # Nor where no trial agrees with itself (the width rests on support alone).
    unsure = [_trial(3.25, 66, 4.84), _trial(4.23, 55, 9.26), _trial(5.49, 14, 9.32)]
    assert not calibrate._past_the_rods(unsure, unsure[-1])
    assert not calibrate._past_the_rods(unsure, None)


def test_search_stops_at_its_first_trial_where_the_rods_are_thinner():
    # The 7.14 px trial on the bundled clean sample photo (5 px/D) measures 4.97 px: the rods are
    # thinner than every trial up the grid.
    assert calibrate._thinner_than_the_search([_trial(7.14, 99, 4.97)])
    assert not calibrate._thinner_than_the_search([_trial(7.14, 74, 8.13)])
    assert not calibrate._thinner_than_the_search([_trial(7.14, 74, 6.0)])  # nearly agreeing
    assert not calibrate._thinner_than_the_search([])
    # Only the search's first trial tells.
    assert not calibrate._thinner_than_the_search([_trial(7.14, 74, 8.13), _trial(9.28, 116, 5.0)])


def test_thinner_trials_are_run_only_where_they_may_change_the_guess():
    smallest_d, thinner_d = ON_LINES[0][0], 3.25
    bodies = [_trial(4.23, 45, 2.82), _trial(7.14, 92, 16.1)]
    assert not calibrate._thinner_may_matter({"lines": ON_LINES, "bodies": bodies}, 8.13, smallest_d, thinner_d)
    assert calibrate._thinner_may_matter({"lines": ON_LINES, "bodies": bodies}, None, smallest_d, thinner_d)
    most_at_smallest = [_trial(4.23, 140, 3.26), _trial(7.14, 92, 16.1)]
    assert calibrate._thinner_may_matter({"lines": ON_LINES, "bodies": most_at_smallest}, 8.13, smallest_d,
                                         thinner_d)
    # Lines that seldom lie side by side one guessed width apart may be along bundles of thinner
    # rods, which only the thinner trials resolve.
    apart = ON_LINES[:-1] + [_trial(7.14, 70, 8.13)]
    assert calibrate._thinner_may_matter({"lines": apart, "bodies": bodies}, 8.13, smallest_d, thinner_d)


def test_a_thinner_trial_is_run_where_it_may_nearly_agree_with_the_guess():
    # The benchmark photo's trials from 7.14 px up: the 7.14 px trial measures 8.13 px, agreeing
    # with itself; the 5.49 px trial, more than NEAR_AGREEMENT_LOG below 8.13 px, is not needed.
    on_lines = ON_LINES[2:] + [_trial(9.28, 116, 13.06)]
    trials = {"lines": on_lines, "bodies": on_lines}
    assert not calibrate._thinner_may_matter(trials, 8.13, 7.14, 5.49)
    # A guess within NEAR_AGREEMENT_LOG of the thinner trial may be that trial's own width.
    assert calibrate._thinner_may_matter(trials, 7.0, 7.14, 5.49)


@pytest.fixture
def trials_run(monkeypatch):
    """The trial diameters the coarse search runs (each window of each trial), in order."""
    run = []
    looked = calibrate._trial_in_window

    def spied(image, mask, darkness, trial_d, shrink, size_px):
        run.append(float(trial_d))
        return looked(image, mask, darkness, trial_d, shrink, size_px)

    monkeypatch.setattr(calibrate, "_trial_in_window", spied)
    return run


# Photos of wide rods, as (px/D, alpha, rods, condition, seed), and the smallest trial their search
# runs: clean, and rims of wide rods once taken for thin rods (see tests/test_calibrate.py), where
# the 7.14 px trial found the most long lines of the dark bodies' look, so the 5.49 px trial is
# run; photos where it did not, and the 5.49 px trial, more than NEAR_AGREEMENT_LOG below the rods'
# width, is not run.
WIDE = {"clean": ((8.0, 20.0, 250, "clean", 1), 3), "rims of wide rods": ((8.0, 20.0, 250, "typical", 2), 3),
        "clean, short rods": ((8.0, 8.0, 250, "clean", 1), 4), "typical": ((8.0, 20.0, 250, "typical", 1), 4)}


@pytest.mark.parametrize("pile, smallest", WIDE.values(), ids=WIDE.keys())
def test_search_of_wide_rods_runs_none_of_the_smallest_trials_nor_far_past_the_rods(pile, smallest, trials_run):
    px_per_d, alpha, n_rods, condition, seed = pile
    image, mask = _photo_in_cell(alpha, n_rods, px_per_d, condition, seed=seed)
    assert calibrate.coarse_diameter_px(image, mask) == pytest.approx(px_per_d, rel=0.1)
    # The search runs up from the 7.14 px trial; of the four below, only those from ``smallest``.
    assert trials_run[0] == pytest.approx(calibrate.COARSE_DIAMETERS_PX[4])
    assert min(trials_run) == pytest.approx(calibrate.COARSE_DIAMETERS_PX[smallest])
    # The largest trial run is the first one step (1.3 times) or more wider than the rods.
    assert px_per_d * 1.1 < max(trials_run) < px_per_d * 1.3**2


def test_search_of_thin_rods_runs_no_trial_above_the_first(trials_run):
    # A clean 5 px/D photo: the 7.14 px trial measures the rods well under its own width; the
    # search runs down from there, not up (it once ran the 9.28 and 12.07 px trials too).
    image, mask = _photo_in_cell(12.0, 250, 5.0, "clean")
    assert calibrate.coarse_diameter_px(image, mask) == pytest.approx(5.0, rel=0.03)
    assert trials_run[0] == max(trials_run) == pytest.approx(calibrate.COARSE_DIAMETERS_PX[4])


# Photos of thin rods side by side whose calibration once went wrong: in bundles of three;
# measured wider at the smallest trials, and a wider chance agreement.
THIN = {"rods side by side, in bundles": (3.0, 40.0, 250, "clean", 1),
        "rods side by side, wider chance agreement": (3.0, 30.0, 250, "clean", 3)}


@pytest.mark.parametrize("pile", THIN.values(), ids=THIN.keys())
def test_search_of_thin_rods_runs_the_smallest_trial_and_finds_them(pile, trials_run):
    px_per_d, alpha, n_rods, condition, seed = pile
    image, mask = _photo_in_cell(alpha, n_rods, px_per_d, condition, seed=seed)
    assert calibrate.coarse_diameter_px(image, mask) == pytest.approx(px_per_d, rel=0.1)
    assert calibrate.COARSE_DIAMETERS_PX[0] in trials_run
    assert estimate_rod_size_px(image, mask)[0] == pytest.approx(px_per_d, rel=0.1)


def test_long_rods_are_measured_on_a_window_several_rods_long():
    # A clean 8 px/D photo of alpha-40 rods (320 px long): on a 640 px sample window, two rods
    # long, most rods are cut by its edges and D came out 5.3 px. Where the first length is over
    # a quarter of the sample window, D is measured again on a wider one.
    image, mask = _photo_in_cell(40.0, 250, 8.0, "clean", seed=1)
    diameter_px, length_px, _ = estimate_rod_size_px(image, mask)
    assert diameter_px == pytest.approx(8.0, rel=0.03)
    assert length_px == pytest.approx(320.0, rel=0.02)



def _nearest_beside(n_long, apart):
    """Each of ``n_long`` lines' distance to its nearest neighbour beside it: ``apart`` maps a
    distance (pixels) to how many lie that far from theirs; the others have none."""
    return np.concatenate([np.full(count, float(distance_px)) for distance_px, count in apart.items()] +
                          [np.full(n_long - sum(apart.values()), np.inf)])


def _stored_trials(found_at):
    """A stand-in for :func:`rodvision.detection.calibrate._coarse_trial` that gives the trials of
    ``found_at``: for each trial diameter (to 0.01 px), the bright lines' and the dark bodies'
    look as (long lines, width measured, ``apart`` of :func:`_nearest_beside`), None where no
    width was measured; the bodies' look the lines' where it is not given."""
    def look_at(trial_d, look):
        if look is None:
            return None
        n_long, width_px, apart = look
        return _trial(trial_d, n_long, width_px, _nearest_beside(n_long, apart))

    def stored(image, mask, darkness, trial_d):
        on_lines, with_bodies = found_at.get(round(float(trial_d), 2), (None, None))
        lines = look_at(trial_d, on_lines)
        return {"lines": lines, "bodies": lines if with_bodies is None else look_at(trial_d, with_bodies)}
    return stored


# The coarse trials of two 3 px/D photos (as _stored_trials takes them), lines counted one rod
# width (3.15 or 3 px) and one bundle width apart. A hard one of alpha-20 rods (seed 2): the
# bright lines measure bundles (7.0-9.2 px), the dark bodies the rods (3.1-3.2 px); 14 lines of
# the 7.14 px trial's bodies lie one bundle width (8.01 px, the 9.28 px trial's) apart. A clean
# one of alpha-40 rods in bundles (seed 3): the 2.5 and 3.25 px trials measure the rods touching
# their neighbours, 4.7 px, none agreeing with itself; the dark bodies of the 4.23-7.14 px
# trials, the bundles (9.27 px), none agreeing with itself either.
STORED_TRIALS = {
    "bundles passing for single rods": {
        2.5: (None, (128, 3.08, {3.15: 28, 8.0: 10})),
        3.25: ((27, 7.04, {3.15: 2, 8.0: 1}), (102, 3.15, {3.15: 35, 8.0: 13})),
        4.23: ((19, 8.88, {8.0: 2}), (66, 3.10, {3.15: 2, 8.0: 11})),
        5.49: ((18, 9.16, {8.0: 1}), (73, 3.09, {8.0: 21})),
        7.14: ((19, 8.88, {}), (87, 3.19, {3.15: 1, 8.0: 14})),
        9.28: ((12, 8.01, {}), None), 12.07: ((5, 9.10, {}), None), 15.69: ((3, 11.12, {}), None)},
    "bundles on the dark bodies": {
        2.5: ((81, 4.70, {3.0: 49, 9.27: 3}), None), 3.25: ((77, 4.71, {3.0: 47, 9.27: 1}), None),
        4.23: ((23, 9.28, {3.0: 1, 9.27: 2}), (40, 9.27, {3.0: 1, 9.27: 1})),
        5.49: ((20, 9.27, {9.27: 1}), (48, 9.27, {9.27: 11})),
        7.14: ((13, 9.25, {9.27: 2}), (50, 9.27, {9.27: 19})),
        9.28: ((18, 9.25, {}), None), 12.07: ((17, 8.66, {9.27: 1}), None), 15.69: ((11, 9.98, {}), None),
        20.39: ((10, 10.77, {}), None), 26.51: ((7, 15.37, {}), None)},
}


@pytest.mark.parametrize("found_at", STORED_TRIALS.values(), ids=STORED_TRIALS.keys())
def test_bundles_of_thin_rods_are_not_taken_for_rods(found_at, monkeypatch):
    # The first: the bodies' lines of the 7.14 px trial, one bundle width apart, are every second
    # or third of the thin rods it measured, not bundles side by side; the guess stays open to
    # the thinner trials, which find the rods (D was once 8.3 px, the coarse guess 8.01 px). The
    # second: the bodies' width, twice the lines', rests on support alone (D was once 9.23 px,
    # the coarse guess 9.27 px; at a guess of 3-4.7 px, D comes out 3.2 px).
    monkeypatch.setattr(calibrate, "_coarse_trial", _stored_trials(found_at))
    # The rods' width (3 px), or that of rods touching their neighbours (4.7 px), not the
    # bundles' (8-9.3 px).
    assert 0.9 * 3.0 <= calibrate.coarse_diameter_px(np.ones((592, 252)), None, 0) < 1.6 * 3.0
