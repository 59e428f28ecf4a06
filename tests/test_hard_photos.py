"""Photos of the "hard" condition (weak bright line) of thin rods: rods whose line hardly shows."""

import numpy as np
import pytest

from rodsim.pile import build_pile
from rodsim.render import CONDITIONS, render_photo
from rodvision.analyze import detect_in_photo
from rodvision.detection.matching import detection_scores, match_rods

PX_PER_D = 5.0
ALPHA = 20


def _detect_given_size(alpha, seed, px_per_d, n_rods):
    """A pile of ``n_rods`` rods ``alpha`` D long in a box 4 L wide, its hard photo, the rods found in it
    with the true size given, and their matching to the truth."""
    pile = build_pile(alpha, seed, width_d=4.0 * alpha, n_rods=n_rods)
    photo = render_photo(pile.table, px_per_d, box_width_d=pile.meta["box_width"], **CONDITIONS["hard"], seed=seed)
    image = photo.image.astype(float) / np.iinfo(photo.image.dtype).max
    _, detection = detect_in_photo(image, diameter_px=px_per_d, length_px=alpha * px_per_d)
    return detection, photo.truth, match_rods(detection.rods, photo.truth)


@pytest.mark.parametrize("seed", [1, 2])
def test_long_rods_seen_on_part_of_their_dark_body_are_kept_whole(seed):
    # On hard photos the bright line is weak and the rods are found on their dark bodies, which
    # fade where a neighbour lies alongside: a rod of a pair side by side is seen on a third of
    # its length or so, then stretched over its whole dark body. (Judged by the length seen,
    # such rods were dropped as fragments: 77 and 76 of these 80 rods found.)
    detection, truth, match = _detect_given_size(ALPHA, seed, PX_PER_D, 80)
    assert match.n_matched >= len(truth) - 2
    assert len(detection.rods) - match.n_matched <= 1


def test_the_order_of_a_pile_of_short_rods_comes_back_within_a_hundredth():
    # Issue 4's target, Q = <cos 2 theta> of the rods found within 0.01 of the truth's, on a pile
    # of 250 rods 12 D long. Lines of the dark bodies kept whole for their stretched length rank
    # by the length seen: on short rods such a line can run across a pair of rods side by side,
    # and must not win against the rods' own lines. (Where short rods' lines were not kept whole,
    # rods of pairs lying near horizontal were missed: Q error -0.012.)
    detection, truth, match = _detect_given_size(12, 1, PX_PER_D, 250)
    assert abs(detection_scores(detection.rods, truth, match)["q_error"]) <= 0.01
    assert match.n_matched >= 0.96 * len(truth)


def test_long_rods_leaning_together_are_not_split_into_rods_beside_rods():
    # At 3 px/D, a pile of rods 40 D long leaning together in fans: the lines of the dark bodies
    # kept whole (above) are many and dark; had they a say in the slit cut, it would rise so far
    # that the axes of single rods, dark half a diameter out and to their rims, passed for seams
    # between two rods, each split into two lines half a diameter either side of the rod.
    # (So: 295 rods found for 250, 55 of them beside a rod found.)
    detection, truth, match = _detect_given_size(40, 2, 3.0, 250)
    assert len(detection.rods) - match.n_matched <= 4
    assert match.n_matched >= 0.95 * len(truth)
