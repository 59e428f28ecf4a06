"""Checks of the detector's inputs: the photo, the mask and rod sizes given in pixels.
"""

import numpy as np

from rodsim.errors import InputError


def check_size_px(name, value):
    """Raise unless a rod size given in pixels is a positive finite number (None: not given)."""
    if value is None:
        return
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InputError(f"{name}: must be a number of pixels, got {value!r}")
    if not np.isfinite(value) or value <= 0:
        raise InputError(f"{name}: must be a positive number of pixels, got {value!r}")


def checked_image(image):
    """The photo as a float32 array (no copy if it is one); raise InputError unless it is a finite,
    numeric, 2-D array at least 8 pixels on each side."""
    array = np.asarray(image)
    if array.ndim != 2:
        raise InputError(f"image: must be a 2-D array (grey photo), got {array.ndim} dimension(s)")
    if array.dtype.kind not in "uif" or array.size == 0:
        raise InputError(f"image: must be a non-empty numeric array, got dtype {array.dtype}")
    array = array.astype(np.float32, copy=False)  # no copy of a float32 photo
    if not np.isfinite(array).all():
        raise InputError("image: contains NaN or infinite values")
    if min(array.shape) < 8:
        raise InputError(f"image: too small ({array.shape[1]} x {array.shape[0]} pixels)")
    return array


def checked_mask(mask, shape):
    """The mask as a bool array (None stays None); raise InputError unless it has the photo's ``shape``."""
    if mask is None:
        return None
    mask = np.asarray(mask)
    if mask.shape != shape:
        raise InputError(f"mask: shape {mask.shape} does not match the image {shape}")
    return mask.astype(bool)
