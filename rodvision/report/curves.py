"""Curves and numbers read off many samples at once: means of curves, pooled voids, read-offs."""

import numpy as np
import pandas as pd

CORRELATION_THRESHOLD = 0.1  # normalised Q~ below this counts as having reached its asymptote


def curve_matrix(samples, curve, x, y):
    """Every sample's curve on one grid: the union of their bins.

    Parameters
    ----------
    samples : sequence of rodvision.report.inputs.Sample
    curve : str
        Key of :attr:`PileMeasures.curves` (e.g. ``"angle_distribution"``).
    x, y : str
        Its bin column and value column.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        The bins (ascending) and an array of shape (samples, bins) of ``y``, NaN where a sample
        has no value in a bin.
    """
    frames = [sample.measures.curves[curve][[x, y]] for sample in samples]
    # bins are computed alike in every sample; rounding guards against round-off
    grid = np.unique(np.concatenate([frame[x].to_numpy(float).round(9) for frame in frames])) if frames else np.empty(0)
    rows = np.full((len(frames), grid.size), np.nan)
    for row, frame in zip(rows, frames):
        row[np.searchsorted(grid, frame[x].to_numpy(float).round(9))] = frame[y].to_numpy(float)
    return grid, rows


def summarise_rows(x, grid, rows):
    """Mean over the rows of a :func:`curve_matrix`, bin by bin, with its standard error.

    Returns
    -------
    pandas.DataFrame
        ``x`` (the bin), ``mean``, ``error`` (standard error over samples; NaN from one sample)
        and ``n`` (samples with a value in that bin); bins without any value are left out.
    """
    rows = np.atleast_2d(np.asarray(rows, dtype=float))
    n = np.isfinite(rows).sum(axis=0)
    keep = n > 0
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.nansum(rows, axis=0)[keep] / n[keep]
        spread = np.sqrt(np.nansum((rows[:, keep] - mean) ** 2, axis=0) / (n[keep] - 1))
    return pd.DataFrame({x: grid[keep], "mean": mean, "error": np.where(n[keep] > 1, spread / np.sqrt(n[keep]), np.nan),
                         "n": n[keep]})


def mean_curve(samples, curve, x, y):
    """The mean over samples of one measured curve, bin by bin: :func:`summarise_rows` of :func:`curve_matrix`."""
    return summarise_rows(x, *curve_matrix(samples, curve, x, y))


def pooled_void_areas_L2(samples):
    """The areas (in L^2) of every void of every sample, in one array."""
    areas = [sample.measures.voids["area_L2"].to_numpy(float) for sample in samples]
    return np.concatenate(areas) if areas else np.empty(0)


def correlation_length_L(normalised_curve, threshold=CORRELATION_THRESHOLD):
    """Where normalised Q~ has reached its asymptote: the r / L beyond which it stays below ``threshold``.

    Parameters
    ----------
    normalised_curve : pandas.DataFrame
        ``r_L`` and ``mean`` (the output of :func:`mean_curve` on ``Q_tilde_normalised``).
    threshold : float

    Returns
    -------
    float
        The lower edge of the first bin from which every later bin is below ``threshold``
        (linearly interpolated to the crossing); NaN if the curve never settles below it.
    """
    curve = normalised_curve.dropna(subset=["mean"])
    r_L = curve["r_L"].to_numpy(float)
    values = curve["mean"].to_numpy(float)
    above = np.flatnonzero(values >= threshold)
    if above.size == 0 or above[-1] == values.size - 1:
        return float("nan") if above.size else float(r_L[0]) if r_L.size else float("nan")
    last = above[-1]
    r0, r1, v0, v1 = r_L[last], r_L[last + 1], values[last], values[last + 1]
    return float(r0 + (v0 - threshold) / (v0 - v1) * (r1 - r0))
