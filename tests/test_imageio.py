"""Loading photos: every format and depth comes back as the same grey image; bad files are refused."""

import cv2
import numpy as np
import pytest
import tifffile

from rodsim.errors import InputError
from rodvision.detection.imageio import load_photo

H, W = 24, 40


def _grey_unit():
    """A smooth grey test pattern in [0, 1] with its full range."""
    yy, xx = np.mgrid[0:H, 0:W]
    return (xx + 2 * yy) / (W - 1 + 2 * (H - 1))


def _rgb_unit():
    """An RGB pattern (channels R, G, B in [0, 1]) and its BT.601 luma."""
    grey = _grey_unit()
    rgb = np.stack([grey, 1.0 - grey, 0.5 * grey], axis=-1)
    return rgb, 0.299 * rgb[..., 0] + 0.587 * rgb[..., 1] + 0.114 * rgb[..., 2]


def _as_int(unit, dtype):
    return np.round(unit * np.iinfo(dtype).max).astype(dtype)


@pytest.mark.parametrize("suffix", [".png", ".tif"])
@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_lossless_grey_files_come_back_exactly(tmp_path, suffix, dtype):
    path = tmp_path / f"photo{suffix}"
    cv2.imwrite(str(path), _as_int(_grey_unit(), dtype))
    photo = load_photo(path)
    tolerance = 0.5 / np.iinfo(dtype).max + 1e-12
    assert photo.image.dtype == np.float64 and photo.image.shape == (H, W)
    np.testing.assert_allclose(photo.image, _grey_unit(), atol=tolerance)
    assert (photo.bit_depth, photo.original_shape, photo.color_conversion) == (np.dtype(dtype).itemsize * 8, (H, W), "none (grey)")


@pytest.mark.parametrize("suffix", [".png", ".tif"])
@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_colour_files_become_bt601_luma_whatever_the_channel_order(tmp_path, suffix, dtype):
    rgb, luma = _rgb_unit()
    path = tmp_path / f"photo{suffix}"
    cv2.imwrite(str(path), _as_int(rgb[..., ::-1], dtype))  # OpenCV writes BGR
    photo = load_photo(path)
    np.testing.assert_allclose(photo.image, luma, atol=1.0 / np.iinfo(dtype).max)
    assert "0.299 R + 0.587 G + 0.114 B" in photo.color_conversion and photo.original_shape == (H, W, 3)


@pytest.mark.parametrize("colour", [False, True])
@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_float32_photos_are_the_float64_ones_rounded(tmp_path, colour, dtype):
    rgb, _ = _rgb_unit()
    path = tmp_path / "photo.png"
    cv2.imwrite(str(path), _as_int(rgb if colour else _grey_unit(), dtype))
    single = load_photo(path, dtype=np.float32).image
    assert single.dtype == np.float32
    assert np.array_equal(single, load_photo(path).image.astype(np.float32))


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.float32])
def test_float32_grey_photos_are_the_float64_ones_rounded_at_every_level(tmp_path, dtype):
    # a grey photo is scaled in float32 itself: every level must round as in float64
    if dtype == np.float32:  # floats above 1 are divided by their maximum
        levels = np.random.default_rng(1).uniform(0.0, 3.0, 256 * 256).astype(np.float32)
        path = tmp_path / "photo.tif"
        tifffile.imwrite(path, levels.reshape(256, 256))
    else:
        levels = np.arange(np.iinfo(dtype).max + 1, dtype=np.int64).astype(dtype)
        path = tmp_path / "photo.png"
        cv2.imwrite(str(path), np.resize(levels, (256, levels.size // 256 + 1)))
    single = load_photo(path, dtype=np.float32).image
    assert single.dtype == np.float32
    assert np.array_equal(single, load_photo(path).image.astype(np.float32))


def test_rgba_png_drops_alpha(tmp_path):
    rgb, luma = _rgb_unit()
    bgra = np.dstack([rgb[..., ::-1], np.full((H, W), 0.2)])
    path = tmp_path / "photo.png"
    cv2.imwrite(str(path), _as_int(bgra, np.uint8))
    photo = load_photo(path)
    np.testing.assert_allclose(photo.image, luma, atol=1 / 255)
    assert "alpha dropped" in photo.color_conversion


@pytest.mark.parametrize("colour", [False, True])
def test_jpeg_is_close_to_the_original(tmp_path, colour):
    rgb, luma = _rgb_unit()
    path = tmp_path / "photo.jpg"
    image = rgb[..., ::-1] if colour else _grey_unit()
    cv2.imwrite(str(path), _as_int(image, np.uint8), [cv2.IMWRITE_JPEG_QUALITY, 95])
    photo = load_photo(path)
    assert np.abs(photo.image - (luma if colour else _grey_unit())).mean() < 0.02
    assert photo.bit_depth == 8


@pytest.mark.parametrize(
    "write",
    [
        lambda path, image: tifffile.imwrite(path, image.astype(np.float16)),  # OpenCV reads no float16 TIFF
        lambda path, image: tifffile.imwrite(path, _as_int(image, np.uint16), compression="lzma"),  # nor LZMA
    ],
    ids=["float16", "lzma"],
)
def test_tiff_variants_opencv_cannot_read_fall_back_to_scikit_image(tmp_path, write):
    path = tmp_path / "photo.tif"
    write(path, _grey_unit())
    assert cv2.imread(str(path), cv2.IMREAD_UNCHANGED) is None
    np.testing.assert_allclose(load_photo(path).image, _grey_unit(), atol=1e-3)


def test_float_tiff_beyond_one_is_divided_by_its_maximum(tmp_path):
    path = tmp_path / "photo.tif"
    tifffile.imwrite(path, (4.0 * _grey_unit()).astype(np.float32))
    photo = load_photo(path)
    np.testing.assert_allclose(photo.image, _grey_unit(), atol=1e-6)
    assert photo.bit_depth == 32


def _write_bytes(content):
    return lambda path: path.write_bytes(content)


@pytest.mark.parametrize(
    "name, make, message",
    [
        ("missing.png", None, "no such file"),
        ("empty.png", _write_bytes(b""), "file is empty"),
        ("notes.png", _write_bytes(b"these are my lab notes, not a photo\n" * 10), "not a readable"),
        ("cut.png", lambda path: path.write_bytes(cv2.imencode(".png", np.zeros((50, 50), np.uint8))[1].tobytes()[:60]), "not a readable"),
        ("folder.png", lambda path: path.mkdir(), "not a file"),
        ("int32.tif", lambda path: tifffile.imwrite(path, np.ones((4, 4), np.int32)), "unsupported sample type"),
        ("zero.tif", lambda path: tifffile.imwrite(path, np.zeros((0, 5), np.uint8)), "zero size"),
    ],
)
def test_bad_files_raise_one_line_errors_naming_the_file(tmp_path, name, make, message):
    path = tmp_path / name
    if make is not None:
        make(path)
    with pytest.raises(InputError) as info:
        load_photo(path)
    text = str(info.value)
    assert name in text and message in text and "\n" not in text


def test_absurd_sizes_are_refused_before_decoding(tmp_path):
    path = tmp_path / "big.png"
    cv2.imwrite(str(path), np.zeros((300, 400), np.uint8))
    with pytest.raises(InputError, match=r"big.png: image of 400 x 300 pixels exceeds the limit"):
        load_photo(path, max_pixels=100_000)
