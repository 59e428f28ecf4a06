"""The upsampling of photos of thin rods for the ridge filter (rodvision.detection.ridges.upsample_for_filter)."""

import numpy as np
import pytest

from rodsim.pile import build_pile
from rodsim.render import CONDITIONS, render_photo
from rodvision.detection import ridges
from rodvision.analyze import detect_in_photo
from rodvision.detection.matching import detection_scores, match_rods

#: Rod diameters (pixels of the photo) either side of where an integer zoom jumped (8, 4, 8/3).
DIAMETERS_PX = (2.0, 2.6, 2.66, 2.67, 2.7, 3.0, 3.9, 3.99, 4.0, 4.01, 5.0, 7.5, 7.98, 8.0, 8.2, 12.0)


@pytest.mark.parametrize("diameter_px", DIAMETERS_PX)
def test_the_filter_sees_thin_rods_at_least_at_its_own_diameter(diameter_px):
    zoom = ridges.filter_zoom(diameter_px)
    assert zoom >= 1.0
    if diameter_px < ridges.NATIVE_FROM_PX:
        assert diameter_px * zoom >= ridges.MIN_FILTER_DIAMETER_PX * (1.0 - 1e-12)


def test_rods_just_thinner_than_the_filter_are_barely_upsampled():
    # (With the zoom rounded up to an integer, rods 7.98 px wide were seen 15.96 px wide, on
    # four times the pixels of rods 8 px wide.)
    assert ridges.filter_zoom(7.89) == pytest.approx(1.0, abs=0.03)
    assert ridges.filter_zoom(ridges.MIN_FILTER_DIAMETER_PX) == 1.0


@pytest.mark.parametrize("diameter_px", [7.9, 7.95, 7.98])
def test_rods_nearly_as_wide_as_the_filter_are_seen_as_they_are(diameter_px):
    # (The 1.0-1.013 times upsampling that 8 / D asks for cost three looks and gained nothing.)
    assert ridges.filter_zoom(diameter_px) == 1.0


def test_the_upsampled_pixel_count_is_continuous_in_the_diameter():
    # Diameters 1 % apart from 2 to 12 px: the upsampled photo is at most a few per cent bigger
    # from one to the next. (An integer zoom grew it 2.25 times from 4 to 3.99 px, 4 times from
    # 8 to 7.99.)
    image = np.ones((200, 300), dtype=np.float32)
    diameters_px = 2.0 * 1.01 ** np.arange(181)
    pixels = np.array([ridges.upsample_for_filter(image, diameter_px)[0].size for diameter_px in diameters_px])
    zooms = np.array([ridges.filter_zoom(diameter_px) for diameter_px in diameters_px])
    assert np.allclose(pixels, image.size * zooms**2, rtol=0.02)
    assert (pixels[1:] <= pixels[:-1]).all()
    assert (pixels[:-1] / pixels[1:]).max() < 1.05


def _photo_coordinates(shape, zoom):
    """Row and column on the photo of each pixel of a grid of ``shape`` upsampled ``zoom`` times."""
    return [(index - 0.5 * (zoom - 1.0)) / zoom for index in np.mgrid[0:shape[0], 0:shape[1]]]


@pytest.mark.parametrize("diameter_px", [7.98, 6.5, 4.5, 3.0, 2.5])
def test_a_photo_point_lies_at_zoom_x_plus_half_zoom_less_one_on_the_upsampled_grid(diameter_px):
    # A plane is interpolated exactly: each pixel of the upsampled grid holds the plane at the
    # photo point it maps back to (inside the photo; its border pixels are repeated beyond).
    rows, cols = np.mgrid[0:40, 0:50]
    image = (0.3 * cols + 0.7 * rows).astype(np.float32)
    big, _, zoom = ridges.upsample_for_filter(image, diameter_px)
    row_px, col_px = _photo_coordinates(big.shape, zoom)
    inside = (row_px >= 0) & (row_px <= 39) & (col_px >= 0) & (col_px <= 49)
    assert big.shape == (round(40 * zoom), round(50 * zoom))
    assert np.allclose(big[inside], (0.3 * col_px + 0.7 * row_px)[inside], atol=1e-4)


def test_the_mask_is_upsampled_with_the_photo():
    mask = np.zeros((40, 50), dtype=bool)
    mask[10:30, 5:20] = True
    _, big_mask, zoom = ridges.upsample_for_filter(np.ones(mask.shape, dtype=np.float32), 4.5, mask)
    row_px, col_px = _photo_coordinates(big_mask.shape, zoom)
    nearest = mask[np.clip(np.rint(row_px), 0, 39).astype(int), np.clip(np.rint(col_px), 0, 49).astype(int)]
    assert big_mask.shape == nearest.shape
    assert (big_mask == nearest).mean() > 0.995  # ties (half-way points) may go either way
    assert big_mask.sum() == pytest.approx(mask.sum() * zoom**2, rel=0.05)


@pytest.mark.parametrize("px_per_d", [7.95, 3.97])
def test_rods_just_thinner_than_where_the_zoom_jumped_are_found(px_per_d):
    # Photos of rods just under 8 and 4 px wide (upsampled 1.01 and 3 times; an integer zoom
    # took them 2 and 3 times).
    pile = build_pile(12, 1, width_d=36.0, n_rods=80)
    photo = render_photo(pile.table, px_per_d, box_width_d=pile.meta["box_width"], seed=1, **CONDITIONS["typical"])
    _, detection = detect_in_photo(photo.image.astype(float) / 255.0, diameter_px=px_per_d,
                                   length_px=12.0 * px_per_d)
    scores = detection_scores(detection.rods, photo.truth)
    match = match_rods(detection.rods, photo.truth)
    assert scores["f1"] >= 0.97
    assert np.sqrt(np.mean(match.across_error_d**2)) <= 0.1
