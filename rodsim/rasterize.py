"""Pixel-integrated rasterisation of rods and cell edges (the numba kernel of the renderer).

Every pixel is integrated over its area:

- a pixel on a rod's outline is clipped to the rod's straight part exactly (polygon clipping, so
  sides and corners are exact); round caps add strips across the cap, each cut exactly by the
  circle (error below 0.002 of a pixel);
- the straight cell edges have the exact box filter of a half-plane;
- the bright line along a rod's axis (any profile across the rod, sampled on 0 <= b <= 1) is
  integrated by regular supersampling.

What is accumulated is each rod's *absorbance* (1 - transmission) averaged over the pixel. Rods of
a real pile never overlap, so summing the absorbance of the rods that share a pixel is exact
there; where a hand-built table has overlapping rods the sum is clipped so that transmission
stays >= 0.
"""

import numpy as np
from numba import njit

from rodsim.geometry import SPHEROCYLINDER, axis_half_length

END_FADE_DIAMETERS = 1.0
"""The bright line fades in over this many rod diameters from each cut end."""

CAP_STRIPS = 32
"""A pixel on a round cap is integrated across the cap in this many strips, each cut exactly."""


def subsamples_per_side(px_per_d):
    """Supersampling grid (n x n per pixel) fine enough for the bright line at this scale.

    The samples are at most D/16 apart and at least 4 x 4 per pixel.
    """
    return max(4, int(np.ceil(16.0 / px_per_d)))


@njit(cache=True)
def _profile_at(profile, impact):
    """Linear interpolation of a profile sampled uniformly on 0 <= impact <= 1."""
    position = impact * (profile.size - 1)
    k = int(position)
    if k >= profile.size - 1:
        return profile[profile.size - 1]
    weight = position - k
    return profile[k] * (1.0 - weight) + profile[k + 1] * weight


@njit(cache=True)
def _step_coverage(distance_px, outer_px, inner_px):
    """Exact fraction of a pixel inside a straight edge at signed distance ``distance_px``.

    ``outer_px`` and ``inner_px`` are the half-widths ``(a + b) / 2`` and ``(a - b) / 2`` of the
    pixel's projection on the edge normal (a >= b: the normal's components, in absolute value).
    """
    if distance_px >= outer_px:
        return 1.0
    if distance_px <= -outer_px:
        return 0.0
    slope_width = outer_px - inner_px  # = b
    if slope_width < 1e-6:
        return distance_px / (2.0 * outer_px) + 0.5
    if distance_px < -inner_px:
        t = distance_px + outer_px
        return t * t / (2.0 * (outer_px + inner_px) * slope_width)
    if distance_px <= inner_px:
        return (distance_px + 0.5 * (outer_px + inner_px)) / (outer_px + inner_px)
    t = outer_px - distance_px
    return 1.0 - t * t / (2.0 * (outer_px + inner_px) * slope_width)


@njit(cache=True)
def _projection_half_widths(normal_x, normal_y):
    """Half-widths (outer, inner) of the unit pixel's projection onto a unit normal."""
    a, b = abs(normal_x), abs(normal_y)
    if b > a:
        a, b = b, a
    return 0.5 * (a + b), 0.5 * (a - b)


@njit(cache=True)
def _clip_polygon(us, vs, count, normal_u, normal_v, limit):
    """Clip a convex polygon (vertex arrays, ``count`` used) to the half-plane n . p <= limit."""
    out_u = np.empty(us.size)
    out_v = np.empty(vs.size)
    kept = 0
    for k in range(count):
        j = (k + 1) % count
        side_k = normal_u * us[k] + normal_v * vs[k] - limit
        side_j = normal_u * us[j] + normal_v * vs[j] - limit
        if side_k <= 0.0:
            out_u[kept], out_v[kept] = us[k], vs[k]
            kept += 1
        if (side_k < 0.0 < side_j) or (side_j < 0.0 < side_k):
            weight = side_k / (side_k - side_j)
            out_u[kept] = us[k] + weight * (us[j] - us[k])
            out_v[kept] = vs[k] + weight * (vs[j] - vs[k])
            kept += 1
    return out_u, out_v, kept


@njit(cache=True)
def _polygon_area(us, vs, count):
    """Area of a simple polygon (shoelace formula)."""
    twice = 0.0
    for k in range(count):
        j = (k + 1) % count
        twice += us[k] * vs[j] - us[j] * vs[k]
    return 0.5 * abs(twice)


@njit(cache=True)
def _v_range_at(us, vs, count, u):
    """Lowest and highest v of a convex polygon on the line at abscissa u."""
    lo, hi = np.inf, -np.inf
    for k in range(count):
        j = (k + 1) % count
        if (us[k] - u) * (us[j] - u) <= 0.0 and us[k] != us[j]:
            v = vs[k] + (u - us[k]) / (us[j] - us[k]) * (vs[j] - vs[k])
            lo, hi = min(lo, v), max(hi, v)
    return lo, hi


@njit(cache=True)
def _cap_area(us, vs, count, core_half_length, radius, side, strips):
    """Area of a pixel polygon inside the round cap beyond u = side * core_half_length.

    The polygon is clipped to the cap's half-plane exactly; across the cap it is integrated in
    ``strips`` strips perpendicular to the axis (equal steps of the angle on the circle), each cut
    exactly by the polygon and the circle.
    """
    cap_u, cap_v, kept = _clip_polygon(us, vs, count, -side, 0.0, -core_half_length)
    if kept < 3:
        return 0.0
    start, stop = np.inf, -np.inf
    for k in range(kept):
        start, stop = min(start, side * cap_u[k]), max(stop, side * cap_u[k])
    stop = min(stop, core_half_length + radius)
    if stop <= start:
        return 0.0
    # u = core + radius sin(phi): smooth at the tip, where the chord has a square-root edge.
    phi_start = np.arcsin(min((start - core_half_length) / radius, 1.0))
    phi_stop = np.arcsin(min((stop - core_half_length) / radius, 1.0))
    step = (phi_stop - phi_start) / strips
    area = 0.0
    for k in range(strips):
        phi = phi_start + (k + 0.5) * step
        lo, hi = _v_range_at(cap_u, cap_v, kept, side * (core_half_length + radius * np.sin(phi)))
        half_chord = radius * np.cos(phi)
        area += max(0.0, min(hi, half_chord) - max(lo, -half_chord)) * radius * np.cos(phi) * step
    return area


@njit(cache=True)
def _body_coverage(u0, v0, half_length, radius, core_half_length, round_caps, step_x, step_y, strips):
    """Fraction of the pixel centred at local (u0, v0) inside the rod outline.

    Pixels well inside count 1. Otherwise the pixel square (in the rod's local coordinates) is
    clipped to the straight part of the rod, which is exact; a spherocylinder adds its two caps
    (see :func:`_cap_area`). ``step_x`` and ``step_y`` are the local (u, v) steps of one pixel
    along the image x and y axes.
    """
    if round_caps:
        beyond_core = max(abs(u0) - core_half_length, 0.0)
        if np.sqrt(beyond_core * beyond_core + v0 * v0) + 0.7072 <= radius:
            return 1.0  # the pixel's half-diagonal is < 0.7072
    elif abs(u0) + 0.7072 <= half_length and abs(v0) + 0.7072 <= radius:
        return 1.0
    us = np.empty(8)
    vs = np.empty(8)
    for k, (sx, sy) in enumerate(((-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5))):
        us[k] = u0 + sx * step_x[0] + sy * step_y[0]
        vs[k] = v0 + sx * step_x[1] + sy * step_y[1]
    straight_u, straight_v, kept = us, vs, 4
    for normal_u, normal_v, limit in ((1.0, 0.0, core_half_length), (-1.0, 0.0, core_half_length),
                                      (0.0, 1.0, radius), (0.0, -1.0, radius)):
        straight_u, straight_v, kept = _clip_polygon(straight_u, straight_v, kept, normal_u, normal_v, limit)
        if kept < 3:
            break
    area = _polygon_area(straight_u, straight_v, kept) if kept >= 3 else 0.0
    if round_caps:
        area += _cap_area(us, vs, 4, core_half_length, radius, 1.0, strips)
        area += _cap_area(us, vs, 4, core_half_length, radius, -1.0, strips)
    return area


@njit(cache=True)
def _line_brightness(u, v, half_length, radius, core_half_length, round_caps, fade_px, profile):
    """Lens acceptance times end fade at local point (u, v); 0 outside the rod (``fade_px`` 0: no fade)."""
    along = abs(u)
    beyond_core = along - core_half_length
    if round_caps and beyond_core > 0.0:
        distance = np.sqrt(beyond_core * beyond_core + v * v)
    else:
        distance = abs(v)
    if distance >= radius or along >= half_length:
        return 0.0
    if fade_px <= 0.0:
        return _profile_at(profile, distance / radius)
    fade = min((half_length - along) / fade_px, 1.0)
    return fade * fade * (3.0 - 2.0 * fade) * _profile_at(profile, distance / radius)


@njit(cache=True)
def _band_dx(dy, direction_x, direction_y, reach):
    """Range of dx with |dx * direction_x + dy * direction_y| <= reach (empty: lo > hi)."""
    offset = dy * direction_y
    if abs(direction_x) < 1e-12:
        return (-np.inf, np.inf) if abs(offset) <= reach else (np.inf, -np.inf)
    a = (-reach - offset) / direction_x
    b = (reach - offset) / direction_x
    return min(a, b), max(a, b)


@njit(cache=True)
def add_rods(absorbance, x_px, y_px, angle_deg, length_px, diameter_px, shape, rim_contrast,
             line_contrast, profile, subsamples, fade_d):
    """Add the pixel-averaged absorbance of every rod to ``absorbance`` (rows = y_px, in place).

    The dark body of a rod is integrated over each pixel analytically (its coverage); the bright
    line, smooth and zero at the rims, by ``subsamples x subsamples`` supersampling.

    Parameters
    ----------
    absorbance : numpy.ndarray
        2-D float32 image, modified in place.
    x_px, y_px, angle_deg, length_px, diameter_px : numpy.ndarray
        Rods in image coordinates (pixel origin at the centre of the top-left pixel, y down;
        angle counter-clockwise as seen).
    shape : int
        Shape code of :data:`rodsim.geometry.SHAPES` (``length_px`` is tip to tip for both).
    rim_contrast : float
        Absorbance of the dark parts of a rod (1: black rims).
    line_contrast : float
        Fraction of the rim absorbance that the bright line gives back on the axis.
    profile : numpy.ndarray
        Lens acceptance across the rod, sampled on 0 <= b <= 1 (see rodsim.optics.line_profile).
    subsamples : int
        Supersampling grid per pixel side for the bright line.
    fade_d : float
        The line fades in over this many diameters from each cut end (0: no fade;
        :data:`END_FADE_DIAMETERS` for the lens model).
    """
    rows, cols = absorbance.shape
    round_caps = shape == SPHEROCYLINDER
    offsets = (np.arange(subsamples) + 0.5) / subsamples - 0.5
    weight = 1.0 / (subsamples * subsamples)
    for i in range(x_px.size):
        theta = np.deg2rad(angle_deg[i])
        axis_x, axis_y = np.cos(theta), -np.sin(theta)  # along the rod, in pixels (y down)
        across_x, across_y = -axis_y, axis_x
        step_x = (axis_x, across_x)  # local (u, v) change per pixel along the image x axis
        step_y = (axis_y, across_y)
        half_length = 0.5 * length_px[i]
        radius = 0.5 * diameter_px[i]
        core_half_length = axis_half_length(length_px[i], diameter_px[i], shape)
        fade_px = fade_d * diameter_px[i]
        reach_x = abs(axis_x) * half_length + abs(across_x) * radius + 1.0
        reach_y = abs(axis_y) * half_length + abs(across_y) * radius + 1.0
        col_first = max(0, int(np.floor(x_px[i] - reach_x)))
        col_last = min(cols - 1, int(np.ceil(x_px[i] + reach_x)))
        row_first = max(0, int(np.floor(y_px[i] - reach_y)))
        row_last = min(rows - 1, int(np.ceil(y_px[i] + reach_y)))
        reach_u, reach_v = half_length + 0.75, radius + 0.75  # pixels farther (half-diagonal < 0.75) miss the rod
        for row in range(row_first, row_last + 1):
            dy = row - y_px[i]
            lo_u, hi_u = _band_dx(dy, axis_x, axis_y, reach_u)
            lo_v, hi_v = _band_dx(dy, across_x, across_y, reach_v)
            lo, hi = max(lo_u, lo_v), min(hi_u, hi_v)
            if lo > hi:
                continue  # this row misses the rod (then lo or hi is infinite)
            first = max(col_first, int(np.ceil(x_px[i] + lo)))
            last = min(col_last, int(np.floor(x_px[i] + hi)))
            for col in range(first, last + 1):
                dx = col - x_px[i]
                u0 = dx * axis_x + dy * axis_y
                v0 = dx * across_x + dy * across_y
                body = _body_coverage(u0, v0, half_length, radius, core_half_length, round_caps, step_x, step_y,
                                      CAP_STRIPS)
                if body <= 0.0:
                    continue
                line = 0.0
                if line_contrast > 0.0:
                    for oy in offsets:
                        for ox in offsets:
                            u, v = u0 + ox * axis_x + oy * axis_y, v0 + ox * across_x + oy * across_y
                            line += _line_brightness(u, v, half_length, radius, core_half_length, round_caps,
                                                     fade_px, profile)
                absorbance[row, col] += rim_contrast * (body - line_contrast * line * weight)


def box_filtered_step(distance_px, normal_angle_rad):
    """Exact fraction of each pixel on the positive side of a straight edge.

    Parameters
    ----------
    distance_px : numpy.ndarray
        Signed distance of each pixel centre from the edge, positive inside.
    normal_angle_rad : float
        Angle of the edge normal to the pixel axes.

    Returns
    -------
    numpy.ndarray
        float32 coverage in [0, 1], of the shape of ``distance_px``.
    """
    outer_px, inner_px = _projection_half_widths(np.cos(normal_angle_rad), np.sin(normal_angle_rad))
    distance_px = np.asarray(distance_px, dtype=np.float32)
    return _step_coverage_map(distance_px.ravel(), outer_px, inner_px).reshape(distance_px.shape)


@njit(cache=True)
def _step_coverage_map(distance_px, outer_px, inner_px):
    coverage = np.empty(distance_px.size, dtype=np.float32)
    for k in range(distance_px.size):
        coverage[k] = _step_coverage(distance_px[k], outer_px, inner_px)
    return coverage
