"""Load a photo (PNG, JPEG or TIFF; 8- or 16-bit; grey or colour) as a grey image in [0, 1].

Colour is turned into grey with the ITU-R BT.601 luma weights (0.299 R + 0.587 G + 0.114 B, the
weights of ``cv2.cvtColor``); an alpha channel is dropped. Integer images are divided by the
largest value of their type (255 or 65535), so a 12-bit image stored in 16 bits comes out dark
but with its shape intact. Floating-point TIFFs are taken as they are when they lie in [0, 1]
and are divided by their maximum otherwise. A multi-page TIFF gives its first page.
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rodsim.errors import InputError

LUMA_WEIGHTS_RGB = (0.299, 0.587, 0.114)
MAX_PIXELS = 250_000_000  # 2 GB as float64: far above any camera, far below a crash
FORMATS = "PNG, JPEG or TIFF"
TIFF_MAGIC = (b"II*\x00", b"MM\x00*", b"II+\x00", b"MM\x00+")  # classic and BigTIFF, both byte orders


@dataclass(frozen=True)
class Photo:
    """A photo as a grey image, with how it was read.

    Attributes
    ----------
    image : numpy.ndarray
        2-D float array in [0, 1] (float64 unless asked otherwise), row 0 at the top.
    path : pathlib.Path
        The file it came from.
    bit_depth : int
        Bits per sample in the file (8, 16, or 32 / 64 for floating point).
    original_shape : tuple of int
        Shape of the decoded array before conversion, channels included.
    color_conversion : str
        How colour was turned into grey (``"none (grey)"`` for a grey file).
    """

    image: np.ndarray
    path: Path
    bit_depth: int
    original_shape: tuple
    color_conversion: str

    def to_dict(self):
        """How the photo was read, as plain values (for summaries)."""
        return {
            "path": str(self.path),
            "bit_depth": self.bit_depth,
            "original_shape": list(self.original_shape),
            "color_conversion": self.color_conversion,
        }


def load_photo(path, *, max_pixels=MAX_PIXELS, dtype=np.float64):
    """Read a photo file as a grey float image in [0, 1].

    Parameters
    ----------
    path : str or Path
        A PNG, JPEG or TIFF file, 8- or 16-bit, grey, RGB or RGBA.
    max_pixels : int
        Refuse images with more pixels than this rather than run out of memory.
    dtype : numpy float type
        Of the image returned. float32 gives the same values as working in float64 and
        rounding, in half the memory (see :func:`_working_dtype`).

    Returns
    -------
    Photo

    Raises
    ------
    InputError
        The file is missing, empty, not an image, unreadable, of zero size, has an unsupported
        layout or sample type, or is larger than ``max_pixels``; the message names the file.
    """
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: no such file")
    if not path.is_file():
        raise InputError(f"{path}: not a file")
    if path.stat().st_size == 0:
        raise InputError(f"{path}: file is empty")
    _refuse_huge_header(path, max_pixels)
    raw, channel_order = _decode(path)
    if raw.size == 0:
        raise InputError(f"{path}: image has zero size {raw.shape}")
    if raw.shape[0] * raw.shape[1] > max_pixels:
        raise InputError(f"{path}: image of {raw.shape[1]} x {raw.shape[0]} pixels exceeds the limit of {max_pixels} pixels")
    grey_raw, conversion = _to_grey(raw, channel_order, path, _working_dtype(raw.dtype, dtype))
    grey, bit_depth = _to_unit_range(grey_raw, raw.dtype, path)
    return Photo(
        image=grey.astype(dtype, copy=False), path=path, bit_depth=bit_depth, original_shape=tuple(raw.shape),
        color_conversion=conversion,
    )


def _refuse_huge_header(path, max_pixels):
    """Refuse a huge image from its header alone, before decoding it (when Pillow can read it)."""
    from PIL import Image, UnidentifiedImageError

    Image.MAX_IMAGE_PIXELS = None  # the limit is ours, not a Pillow warning
    try:
        with Image.open(path) as header:
            width, height = header.size
    except (UnidentifiedImageError, OSError, ValueError):
        return  # Pillow cannot tell; the decoders below decide
    if width * height > max_pixels:
        raise InputError(f"{path}: image of {width} x {height} pixels exceeds the limit of {max_pixels} pixels")


def _decode(path):
    """Decode with OpenCV, falling back to scikit-image for TIFF variants OpenCV cannot read.

    Returns the array and the order of its colour channels (``"BGR"`` or ``"RGB"``).
    """
    import cv2

    log_level = cv2.utils.logging.getLogLevel()
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)  # failures are reported below
    try:
        raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    finally:
        cv2.utils.logging.setLogLevel(log_level)
    if raw is not None:
        return raw, "BGR"
    with open(path, "rb") as file:
        magic = file.read(4)
    if magic not in TIFF_MAGIC:
        raise InputError(f"{path}: not a readable {FORMATS} image (OpenCV cannot decode it)")
    try:
        from skimage import io

        raw = io.imread(str(path))
    except Exception as exc:  # any decoder failure means the same thing to the user
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise InputError(f"{path}: not a readable {FORMATS} image ({reason})") from None
    raw = np.asarray(raw)
    if raw.dtype == object or raw.ndim == 0:
        raise InputError(f"{path}: not a readable {FORMATS} image")
    return raw, "RGB"


def _working_dtype(sample_dtype, dtype):
    """The float type in which the grey levels of a photo of ``sample_dtype`` samples are worked
    out, for an image of ``dtype``.

    ``dtype`` itself where it holds every sample exactly (8- and 16-bit integers, float32 in
    float32), float64 otherwise. A grey photo is then scaled by one division in ``dtype``,
    which rounds as the division in float64 rounded to ``dtype`` does (double rounding is
    innocuous for a division when the wider type has at least 2p + 2 bits of significand, p
    those of the narrower: 53 >= 2 * 24 + 2 for float32; S. Figueroa, "When is double rounding
    innocuous?", SIGNUM Newsl. 30, 1995), without a float64 copy of the photo. Colour is
    always weighted in float64 (:func:`_to_grey`).
    """
    return np.dtype(dtype) if np.can_cast(sample_dtype, dtype, "safe") else np.dtype(np.float64)


def _to_unit_range(grey, dtype, path):
    """Scale grey samples decoded as ``dtype`` into [0, 1] (in place); return them and the bit depth."""
    if dtype in (np.uint8, np.uint16):
        grey /= np.iinfo(dtype).max
        np.minimum(grey, 1.0, out=grey)  # the luma weights sum to 1 up to rounding
        return grey, dtype.itemsize * 8
    if dtype in (np.float16, np.float32, np.float64):
        if not np.isfinite(grey).all():
            raise InputError(f"{path}: image has non-finite values")
        if grey.min() < 0.0:
            raise InputError(f"{path}: floating-point image has negative values")
        high = grey.max()
        if high > 1.0:
            grey /= high
        return grey, dtype.itemsize * 8
    raise InputError(f"{path}: unsupported sample type {dtype} (expected 8- or 16-bit integers or floats)")


def _to_grey(raw, channel_order, path, grey_dtype=np.float64):
    """Turn a decoded (H, W) or (H, W, C) image into a float grey image in its own units.

    A grey image comes back as ``grey_dtype``, a colour one as float64. Colour is weighted
    channel by channel so that no float copy of all channels is ever held
    (a 24 Mpx RGB photo stays well under 1 GB). Returns the image and a note of the conversion.
    """
    if raw.ndim == 2:
        return raw.astype(grey_dtype), "none (grey)"
    if raw.ndim != 3 or raw.shape[2] not in (1, 2, 3, 4):
        raise InputError(f"{path}: unsupported image layout {raw.shape} (expected grey, RGB or RGBA; one page)")
    channels = raw.shape[2]
    if channels in (1, 2):
        return raw[:, :, 0].astype(grey_dtype), "grey channel" + (", alpha dropped" if channels == 2 else "")
    rgb_index = (2, 1, 0) if channel_order == "BGR" else (0, 1, 2)
    grey = np.zeros(raw.shape[:2])
    for weight, index in zip(LUMA_WEIGHTS_RGB, rgb_index):
        grey += weight * raw[:, :, index]
    note = "BT.601 luma 0.299 R + 0.587 G + 0.114 B" + (", alpha dropped" if channels == 4 else "")
    return grey, note
