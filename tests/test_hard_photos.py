"""Photos of the "hard" condition (weak bright line) at 5 px/D: rods whose line hardly shows."""

import numpy as np
import pytest

from rodsim.pile import build_pile
from rodsim.render import CONDITIONS, render_photo
from rodvision.analyze import detect_in_photo
from rodvision.matching import match_rods

PX_PER_D = 5.0
ALPHA = 20


@pytest.mark.parametrize("seed", [1, 2])
def test_long_rods_seen_on_part_of_their_dark_body_are_kept_whole(seed):
    # On hard photos the bright line is weak and the rods are found on their dark bodies, which
    # fade where a neighbour lies alongside: a rod of a pair side by side is seen on a third of
    # its length or so, then stretched over its whole dark body. (Judged by the length seen,
    # such rods were dropped as fragments: 77 and 76 of these 80 rods found.)
    pile = build_pile(ALPHA, seed, width_d=4.0 * ALPHA, n_rods=80)
    photo = render_photo(pile.table, PX_PER_D, box_width_d=pile.meta["box_width"], **CONDITIONS["hard"], seed=seed)
    image = photo.image.astype(float) / np.iinfo(photo.image.dtype).max
    _, detection = detect_in_photo(image, diameter_px=PX_PER_D, length_px=ALPHA * PX_PER_D)
    match = match_rods(detection.rods, photo.truth)
    assert match.n_matched >= len(photo.truth) - 2
    assert len(detection.rods) - match.n_matched <= 1
