"""Order statistics inside numba kernels: the k-th smallest, the median and a percentile.

Small loops in place of numba's ``np.median`` and ``np.percentile``, whose implementations
cost seconds of compiling on a fresh install; they give the values those give (the percentile
interpolates linearly between the closest ranks as numba does, which can differ from numpy in
the last bit), for float arrays without NaN.
"""

import numpy as np

from rodsim.jit import inner_kernel, kernel


@kernel
def select(values, k):
    """The ``k``-th smallest of ``values`` (no NaN), by Wirth's selection in place: afterwards it
    is ``values[k]``, none after it smaller."""
    low, high = 0, values.size - 1
    while low < high:
        pivot = values[k]
        i, j = low, high
        while i <= j:
            while values[i] < pivot:
                i += 1
            while pivot < values[j]:
                j -= 1
            if i <= j:
                values[i], values[j] = values[j], values[i]
                i += 1
                j -= 1
        if j < k:
            low = i
        if k < i:
            high = j
    return values[k]


@inner_kernel
def _least(values, first):
    """The smallest of ``values[first:]`` (not empty)."""
    least = values[first]
    for k in range(first + 1, values.size):
        if values[k] < least:  # noqa: PLR1730 (min would compile once more in an inner kernel)
            least = values[k]
    return least


@kernel
def median_in_place(values):
    """``np.median`` of ``values`` (1-D, no NaN; NaN if empty), reordering them."""
    size = values.size
    if size == 0:
        return np.nan
    half = size // 2
    if size % 2:
        return select(values, half)
    return (select(values, half - 1) + _least(values, half)) / 2


@kernel
def percentile_in_place(values, q):
    """numba's ``np.percentile(values, q)`` (1-D, no NaN, not empty; ``0 < q < 100``), reordering them."""
    n = values.size
    if n == 1:
        return values[0]
    rank = 1 + (n - 1) * (q / 100.0)
    below = int(np.floor(rank)) - 1
    fraction = rank - np.floor(rank)
    lower = select(values, below)
    upper = _least(values, below + 1)
    return lower * (1 - fraction) + upper * fraction
