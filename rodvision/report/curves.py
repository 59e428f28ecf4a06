"""Curves and numbers read off many samples at once: means of curves, pooled voids, read-offs."""

import numpy as np
import pandas as pd

CORRELATION_THRESHOLD = 0.1  # normalised Q~ below this counts as having reached its asymptote


def mean_curve(samples, curve, x, y):
    """The mean over samples of one measured curve, bin by bin, with its standard error.

    Parameters
    ----------
    samples : sequence of rodvision.report.inputs.Sample
    curve : str
        Key of :attr:`PileMeasures.curves` (e.g. ``"angle_distribution"``).
    x, y : str
        Its bin column and value column.

    Returns
    -------
    pandas.DataFrame
        ``x`` (the bin), ``mean``, ``error`` (standard error over samples; NaN from one sample)
        and ``n`` (samples with a value in that bin), ordered by ``x``.
    """
    frames = [sample.measures.curves[curve][[x, y]] for sample in samples]
    if not frames:
        return pd.DataFrame(columns=[x, "mean", "error", "n"])
    values = pd.concat(frames, ignore_index=True).dropna(subset=[y])
    values[x] = values[x].round(9)  # bins computed alike in every sample; guard against round-off
    grouped = values.groupby(x)[y]
    return pd.DataFrame({"mean": grouped.mean(), "error": grouped.sem(), "n": grouped.count()}).reset_index()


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
