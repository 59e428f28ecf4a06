"""Rod diameter and length in pixels, from the photo alone.

The diameter D comes from the first of these that gives one:

a. The widths of the photo's straight dark bands (:func:`rodvision.detection.silhouette.band_diameter_px`),
   where the look learned at that width (:func:`rodvision.detection.look.look_at_diameter`) is not
   of a bright line: bands of k touching rods are k D + c wide, c the narrowing that soft rims,
   shading and blur give every band alike, so the step of that comb is the rods' full width;
   without bundles, a blurred bar fitted to the single bands. L is then the most common length
   of the rods the silhouette finder finds at D (:func:`rodvision.detection.silhouette.silhouette_length_px`),
   or, where it finds too few, step 3 below.
b. The spacing of the bright lines of rods side by side (:func:`spacing_diameter_px`): touching
   rods' axes lie one D apart, whatever the camera. L is then step 3 at that D.
c. Steps 1-3:

1. A first guess of the diameter D: the trial diameter (on a geometric grid) at which the rods'
   width measured beside the lines found (step 2) best agrees with the trial; lines found on
   the bright lines alone, or on the dark rod bodies too for thin rods whose line is faint
   (:func:`coarse_diameter_px`). The window each trial looks at grows where it holds too few
   long lines, most cut by its edges (long rods). The search runs up from the fifth trial,
   stops once past the rods' width (at once where that trial measures them much thinner than
   itself), and runs the four smallest trials only where they may change the guess.
2. The diameter proper, rim to rim: the detector is run at that guess without a length prior
   (its lines found on the bright lines alone or with the dark bodies too, whichever measures
   nearer the guess: :func:`lines_and_diameter_px`); across each line it finds, the photo
   climbs from the dark rim back to the background at the rod's edge, D/2 from its axis,
   wherever no other rod touches that side. The most common half-width, doubled, is the
   width the photo shows (step 2 repeats at the new value until it settles). D is that, less
   twice how far beyond the edge blur (lens and pixels) puts the steepest climb: a rod's
   cross-section (a dark body with a Gaussian axial line, of widths, levels and blur all
   fitted; the blur first guessed from the edge width the photo shows), fitted to the mean
   profile beside those lines, shows how far
   (:func:`_steepest_beyond_edge_px`; taken off where it is at least ``DEBLUR_MARGIN`` of D,
   so that it does not over-correct where the push is as small as the edge's other errors).
3. The length L, tip to tip: along the axis of each line found at the width shown, beyond each of its
   ends, the photo climbs from the dark rod back to the background at the rod's tip, wherever
   no other rod touches it there (the line itself may stop short of the tip, where the bright
   line fades, or run on past it, on the dark body's blur). The most common length of the
   lines with both tips free is L (the mode, as for D), on a window a few rods long (steps 2
   and 3 done again on a wider window where the sample window is under four rods long, and
   the lines re-found on one three rods long where it is narrower still).
"""

import cv2
import numpy as np
import pandas as pd
from scipy.ndimage import convolve1d
from scipy.optimize import least_squares

from rodsim.errors import InputError
from rodvision.detection import ridges, segments
from rodvision.detection.find import bodies_help, find_rods, line_and_body_rods
from rodvision.detection.inputs import checked_image, checked_mask
from rodvision.detection.look import look_at_diameter
from rodvision.detection.silhouette import band_diameter_px, silhouette_length_px
from rodvision.detection.windows import busiest_window, darkness_sums

#: Trial diameters (pixels) of the coarse search.
COARSE_DIAMETERS_PX = 2.5 * 1.3 ** np.arange(12)
#: The coarse search looks at one window of the photo, where it is darkest: this many pixels
#: wide, or this many trial diameters if that is more. Where a trial finds fewer than
#: ``COARSE_MIN_LINES`` long lines there, a quarter of them at least ``COARSE_CUT_FRACTION`` of
#: the window long (long rods: few fit whole, most are cut by its edges, and a width measured
#: beside a handful of lines is that of whatever few bundles they hold), the window is doubled
#: until it holds that many or covers the photo, while it stays within ``COARSE_MAX_WINDOW_D``
#: trial diameters and ``COARSE_MAX_WORK_PX`` pixels once shrunk (however long the rods, a window
#: 100-odd diameters wide holds enough pieces of them).
COARSE_WINDOW_PX = 192
COARSE_WINDOW_D = 40.0
COARSE_MIN_LINES = 40
COARSE_CUT_FRACTION = 0.3
COARSE_MAX_WINDOW_D = 160.0
COARSE_MAX_WORK_PX = 1024
#: The coarse search's window may hold at most ``COARSE_MAX_WORK_PX`` pixels per this many pixels
#: of trial diameter (see ``COARSE_MAX_WINDOW_D``).
COARSE_WORK_DIAMETER_PX = 8.0
#: Trials at least this wide (pixels) look at their window shrunk so that the detector sees the
#: trial diameter in just over ``rodvision.detection.ridges.MIN_FILTER_DIAMETER_PX`` pixels (see
#: :func:`_trial_shrink`).
COARSE_SHRINK_FROM_PX = 12.0
#: A trial agrees with itself when its measured width is within this (natural log) of it (half
#: the grid's step, and a little); among those, the one whose width the trials measuring it
#: (within ``PLATEAU_FRACTION``) found the most long lines at, all together, wins: the rods' width
#: is measured at many trials, on many lines; a chance agreement (rods in bundles of three taken
#: for one) at few, on fewer lines.
SELF_CONSISTENT_LOG = 0.15
PLATEAU_FRACTION = 0.1
#: A trial nearly agrees with itself when its measured width is within this (natural log) of it
#: (the grid's step, and a little): the rods' width lies between two trials, one step apart.
NEAR_AGREEMENT_LOG = 0.3
#: Steps 2 and 3 look at the darkest window of the photo this many pixels wide, or this many
#: diameters if that is more: a few hundred rods; more take longer, no better (docs/decisions.md).
SAMPLE_WINDOW_PX = 640
SAMPLE_WINDOW_D = 80.0
#: Where the first estimate of the length is over ``1 / SAMPLE_WINDOW_L`` of the sample window,
#: steps 2 and 3 are done again on one ``LONG_SAMPLE_SCALE`` times as wide (1024 px or 128 D): in
#: a window under 4 rod lengths wide most rods are cut, and D drifts (docs/decisions.md).
SAMPLE_WINDOW_L = 4.0
LONG_SAMPLE_SCALE = 1.6
#: The length is measured on a window at least this many (first estimates of the) rod lengths
#: wide: where the sample window is narrower, the lines are found again on one that wide (in the
#: narrower one most rods are cut by its edges, and their lines are shorter than the rods).
LENGTH_WINDOW_L = 3.0
#: A line's tip is looked for along its axis from ``TIP_REACH_IN_D`` diameters inside each of its
#: ends to ``TIP_REACH_OUT_D`` beyond, on the photo averaged over ``TIP_ACROSS_D`` diameters either
#: side of the axis (lines on a weak bright line stop short of the tip, those on the dark bodies
#: run past it; docs/decisions.md); whether the photo climbs back to the background beyond it,
#: over ``TIP_WIDTH_D`` either side (the whole rod, its dark rims with its bright line).
TIP_REACH_IN_D = 1.0
TIP_REACH_OUT_D = 1.5
TIP_ACROSS_D = 0.15
TIP_WIDTH_D = 0.4
#: Where fewer than this many lines have both tips free, L is the mode of the lines' own lengths.
MIN_FREE_TIPS = 10
#: The diameter is re-measured with lines found at the last estimate until it moves by less
#: than this fraction (at most ``MAX_REFINEMENTS`` times); the lengths come from that last run.
CONVERGED_FRACTION = 0.03
MAX_REFINEMENTS = 3
#: The coarse search stops once this many trials in a row find under a third of the most lines
#: (with either look): waiting for a second changed no calibration (docs/decisions.md).
COARSE_PATIENCE = 1
#: The coarse search runs up the grid from this trial (:func:`coarse_trials`); the smaller ones,
#: the dearest (upsampled 1.7-4 times, three looks), only where they may change the guess
#: (:func:`_thinner_may_matter`; docs/decisions.md).
COARSE_FIRST_TRIAL = 4
#: A coarse guess is the width of single rods, not of bundles of thinner ones, where at least
#: this many lines lie side by side one of its widths apart (:func:`_most_side_by_side`: rods
#: touch their neighbours, bundles seldom do; docs/decisions.md).
SINGLE_RODS_SIDE_BY_SIDE = 10
#: Lines shorter than this many diameters do not take part in the calibration.
MIN_LINE_D = 4.0
#: When the coarse search on the bright lines alone finds rods thinner than this (pixels), or
#: none, the one on the dark bodies is taken (a wider one only where it agrees with itself);
#: otherwise a thinner one only where many more of its lines lie side by side
#: (``SIDE_BY_SIDE_RATIO``; see :func:`coarse_diameter_px`).
BODY_SEARCH_BELOW_PX = 6.5
#: A line's neighbour beside it is within ``SIDE_BY_SIDE_DEG`` of parallel and overlaps it along
#: (their centres less than ``SIDE_BY_SIDE_OVERLAP`` of their summed lengths apart along the
#: first); where the nearest is ``SIDE_BY_SIDE_SPACING`` widths to its side, they lie side by side
#: as touching rods of that width do. A thinner guess is taken over a wider one where more than
#: ``SIDE_BY_SIDE_RATIO`` times as many lines lie side by side one of its widths apart (see
#: :func:`_lies_side_by_side`).
SIDE_BY_SIDE_DEG = 8.0
SIDE_BY_SIDE_OVERLAP = 0.4
SIDE_BY_SIDE_SPACING = (0.75, 1.25)
SIDE_BY_SIDE_RATIO = 4.0
#: The spacing of the bright lines (:func:`spacing_diameter_px`) is measured at trials up to an
#: eighth of the photo wide (a few rods across at least), on the darkest window
#: ``SPACING_WINDOW_D`` trials wide (the same work at every trial: thin trials are upsampled,
#: wide ones shrunk, :func:`_trial_shrink`; a few hundred rods), doubled up to
#: ``SAMPLE_WINDOW_PX`` where it holds few lines, beside lines ``SPACING_MIN_LINE_D``
#: trials long (shorter ones are pieces and noise); a trial's mode needs ``SPACING_MIN_MODE``
#: neighbours, and D ``SPACING_MIN_LINES`` lines (fewer are a few rods' chance); D is the median
#: of the spacings within ``SPACING_NEAR`` of the mode (the scatter of a line's position).
SPACING_WINDOW_TRIALS = 8
SPACING_WINDOW_D = 80.0
SPACING_MIN_LINE_D = 3.0
SPACING_MIN_MODE = 5
SPACING_MIN_LINES = 10
SPACING_NEAR = 0.04
#: Rods side by side: at least a quarter of the spacings lie near the mode (fewer where rods lie
#: scattered apart; docs/decisions.md).
SPACING_MIN_FRACTION = 0.25
#: A 10 %-90 % climb of a step blurred by a Gaussian spans this many of its sigmas (2 x 1.2816):
#: the blur's first guess from the edge width the photo shows (:func:`_steepest_beyond_edge_px`).
EDGE_WIDTH_SIGMAS = 2.5631
#: The widths (Gaussian sigma, fractions of the rod's radius) of the axial line tried in that
#: fit: from a narrow line to one filling the rod's middle.
LINE_WIDTHS = np.arange(0.15, 0.61, 0.05)
#: Half-widths are sampled this far from each line's axis, in diameters of the current guess.
PROFILE_REACH_D = 1.2
#: The least push of the blur on D (as a fraction of D) that step 2 takes off: the edge's other
#: errors (noise, JPEG, the illumination's normalisation) move the steepest climb by up to 1 %
#: either way, and the detector fails just below the true D, so a smaller push is not told from
#: them and is left on (docs/decisions.md).
DEBLUR_MARGIN = 0.02


def estimate_rod_size_px(image, mask=None, *, diameter_px=None):
    """Estimate the rod diameter and tip-to-tip length in pixels from a photo.

    Parameters
    ----------
    image : numpy.ndarray
        2-D photo, background bright.
    mask : numpy.ndarray of bool, optional
        Where the pile is; only lines there are used.
    diameter_px : float, optional
        A known diameter: then only the length is estimated.

    Returns
    -------
    diameter_px, length_px : float
        The estimates.
    info : dict
        ``diameter`` and ``length``: dicts with ``source`` ("auto" or "given"), ``value_px``,
        ``spread_px`` (robust standard deviation of the individual measurements) and ``n_used``
        (how many went in); and ``coarse_diameter_px``, the first estimate of D (the bands' or
        the lines' spacing where one of those gives D, else the scale-space guess).

    Raises
    ------
    InputError
        No rods are seen, so nothing can be estimated.
    """

    image = checked_image(image)
    mask = checked_mask(mask, image.shape)
    darkness = darkness_sums(image, mask)
    if diameter_px is not None:
        return _size_from_edges_px(image, mask, darkness, diameter_px=diameter_px)
    banded, kind = _banded_diameter(image, mask)
    if banded is not None and kind != "line":
        # The rods' width from their bands; the length of the rods found at it.
        try:
            length = silhouette_length_px(image, banded[0], mask)
        except InputError:
            length = None
        if length is None:
            info = _size_from_edges_px(image, mask, darkness, diameter_px=banded[0])[2]
        else:
            info = {"length": {"source": "auto", "value_px": length[0], "spread_px": length[1], "n_used": length[2]}}
        return _with_diameter(banded, info)
    # A spacing is taken only where it agrees with the bands' width, and a trial measures the
    # rods' spacing only up to their width: wider trials cannot give one that is taken.
    widest_px = None if banded is None else banded[0] * np.exp(NEAR_AGREEMENT_LOG)
    spaced = spacing_diameter_px(image, mask, darkness, widest_px=widest_px)
    if spaced is not None and banded is not None and abs(np.log(spaced[0] / banded[0])) > NEAR_AGREEMENT_LOG:
        spaced = None  # the lines' spacing and the bands' width disagree: the edges are measured
    if spaced is not None:
        # The rods' width from their axes' spacing; the length measured at it.
        return _with_diameter(spaced, _size_from_edges_px(image, mask, darkness, diameter_px=spaced[0])[2])
    return _size_from_edges_px(image, mask, darkness, guess_px=coarse_diameter_px(image, mask, darkness))


def _with_diameter(found, info):
    """``estimate_rod_size_px``'s answer where D was ``found`` (value, spread, count) by the
    bands or the lines' spacing, and ``info`` holds the length."""
    info["diameter"] = {"source": "auto", "value_px": found[0], "spread_px": found[1], "n_used": found[2]}
    info["coarse_diameter_px"] = found[0]
    return float(found[0]), float(info["length"]["value_px"]), info


def _size_from_edges_px(image, mask, darkness, diameter_px=None, guess_px=None):
    """Steps 1-3 of the module notes after the first guess: D and L from the edges and tips of
    the lines found at ``diameter_px`` (given) or from ``guess_px`` (the coarse search's);
    returns what :func:`estimate_rod_size_px` does."""
    info = {"coarse_diameter_px": guess_px}
    size_px = int(max(SAMPLE_WINDOW_PX, SAMPLE_WINDOW_D * (guess_px or diameter_px)))
    sample, sample_mask, lines, measured, lines_guess = _sample_lines(image, mask, darkness, size_px, diameter_px, guess_px)
    length_px, spread, n_used = length_from_lines(sample, lines, measured[0])
    if SAMPLE_WINDOW_L * length_px > min(sample.shape) and sample.shape != image.shape:
        # Long rods: most are cut by the window's edges, and few sides are free.
        sample, sample_mask, lines, measured, lines_guess = _sample_lines(
            image, mask, darkness, int(LONG_SAMPLE_SCALE * size_px), diameter_px, guess_px)
        length_px, spread, n_used = length_from_lines(sample, lines, measured[0])
    # The lines are found, and the length measured, at the width the photo shows; the rods' own
    # width is that less the blur's push (found at a narrower width, the lines of hard photos of
    # thin rods break up and L comes out short: docs/decisions.md).
    found = measured if diameter_px is not None else diameter_from_edges(sample, lines, lines_guess, deblur=True)
    info["diameter"] = {"source": "auto" if diameter_px is None else "given", "value_px": found[0],
                        "spread_px": found[1], "n_used": found[2]}
    diameter_px = measured[0]
    size_px = int(LENGTH_WINDOW_L * length_px)
    if size_px > min(sample.shape) and sample.shape != image.shape:
        # Rods this long are mostly cut by the sample window's edges, their lines shorter.
        sample, sample_mask = busiest_window(image, mask, size_px, darkness)
        lines = find_rods(sample, diameter_px, None, sample_mask)
        length_px, spread, n_used = length_from_lines(sample, lines, diameter_px)
    info["length"] = {"source": "auto", "value_px": length_px, "spread_px": spread, "n_used": n_used}
    return float(found[0]), float(length_px), info


def spacing_diameter_px(image, mask=None, darkness=None, widest_px=None):
    """D from how far apart the bright lines of rods lying side by side are: touching rods'
    axes lie one diameter apart, whatever the camera.

    At each trial diameter of the coarse grid (up to an eighth of the photo, and ``widest_px``
    if given), the bright lines are found on the darkest window (:func:`_spacing_lines`), and
    the distances from each long line to its nearest neighbour beside it
    (:func:`_nearest_beside_px`) give a mode (:func:`_mode_of`). The bright lines lie on the
    rods' axes at any trial up to the rods' width, so those modes agree; wider trials see
    every second rod. D is the mode that the most lines, over all the trials whose modes agree
    with it (within ``PLATEAU_FRACTION``), support.

    Returns
    -------
    (diameter_px, spread_px, n_used) or None
        None where fewer than ``SPACING_MIN_LINES`` lines support any mode, or under
        ``SPACING_MIN_FRACTION`` of the spacings lie near it (rods apart, not side by side).
    """
    if darkness is None:
        darkness = darkness_sums(image, mask)
    modes = []
    for trial_d in COARSE_DIAMETERS_PX:
        if SPACING_WINDOW_TRIALS * trial_d > min(image.shape) or (widest_px is not None and trial_d > widest_px):
            break
        nearest_px = _nearest_beside_px(_spacing_lines(image, mask, darkness, trial_d))
        nearest_px = nearest_px[np.isfinite(nearest_px)]
        if nearest_px.size >= SPACING_MIN_MODE:
            modes.append((*_mode_of(nearest_px, bin_px=0.05 * trial_d), nearest_px))
    if not modes:
        return None
    values = np.array([mode[0] for mode in modes])
    counts = np.array([mode[2] for mode in modes])
    agree = [np.abs(values / value - 1.0) <= PLATEAU_FRACTION for value in values]
    support = [counts[agreeing].sum() for agreeing in agree]
    best = int(np.argmax(support))
    if support[best] < SPACING_MIN_LINES:
        return None
    # The touching rods' spacing is the low edge of the spacings near the mode (rods a little
    # apart or turned lie further): the median of those within SPACING_NEAR of it.
    pooled = np.concatenate([mode[3] for mode, agreeing in zip(modes, agree[best]) if agreeing])
    near = pooled[np.abs(pooled / values[best] - 1.0) <= SPACING_NEAR]
    if near.size < SPACING_MIN_FRACTION * pooled.size:
        return None  # rods apart: their spacings are the pile's, not the rods' width
    return float(np.median(near)), float(modes[best][1]), int(near.size)


def _spacing_lines(image, mask, darkness, trial_d):
    """The long bright lines (``SPACING_MIN_LINE_D`` trials) that :func:`spacing_diameter_px`
    measures at ``trial_d``: on the darkest window ``SPACING_WINDOW_D`` trials wide, doubled
    while it holds fewer than ``COARSE_MIN_LINES`` of them, up to ``SAMPLE_WINDOW_PX``."""
    size_px = int(SPACING_WINDOW_D * trial_d)
    while True:
        _, (on_lines, _), scale_xy, _ = _lines_in_window(image, mask, darkness, trial_d, _trial_shrink(trial_d), size_px,
                                                         body_look=False)
        on_lines = _scaled_lines(on_lines, *scale_xy)
        on_lines = on_lines[on_lines["length_px"] >= SPACING_MIN_LINE_D * trial_d]
        if len(on_lines) >= COARSE_MIN_LINES or size_px >= min(SAMPLE_WINDOW_PX, max(image.shape)):
            return on_lines
        size_px = 2 * size_px


def _banded_diameter(image, mask):
    """D from the widths of the dark bands and bundles (:func:`rodvision.detection.silhouette.band_diameter_px`)
    and the kind of look learned at it; (None, None) where no bands are measured. Where the kind
    is "line", a rod's line may split its dark body into two rims, whose bands are no rod's width:
    the lines are measured instead."""
    try:
        found = band_diameter_px(image, mask)
        return found, look_at_diameter(image, mask, found[0]).kind
    except InputError:
        return None, None


def _sample_lines(image, mask, darkness, size_px, diameter_px=None, guess_px=None):
    """Steps 2 and 3 on the darkest window ``size_px`` wide
    (:func:`~rodvision.detection.windows.busiest_window`): the window and its mask, the lines
    found there (at ``diameter_px`` if given, else at the diameter measured beside them, refined
    from ``guess_px``), that diameter as :func:`diameter_from_edges` gives it (``diameter_px``
    itself, spread 0, none used, if given), and the diameter the lines were found at.
    """

    sample, sample_mask = busiest_window(image, mask, size_px, darkness)
    if diameter_px is not None:
        return (sample, sample_mask, find_rods(sample, diameter_px, None, sample_mask), (float(diameter_px), 0.0, 0),
                float(diameter_px))
    for _ in range(MAX_REFINEMENTS):
        lines, measured = lines_and_diameter_px(sample, guess_px, sample_mask)
        converged = abs(measured[0] - guess_px) <= CONVERGED_FRACTION * guess_px
        if converged:
            break
        guess_px = measured[0]
    else:
        lines = lines_and_diameter_px(sample, guess_px, sample_mask)[0]
    return sample, sample_mask, lines, measured, guess_px


def lines_and_diameter_px(image, guess_px, mask=None):
    """The lines found at a diameter guess without a length prior, and the diameter measured
    beside them (:func:`diameter_from_edges`).

    Of the two tables of :func:`rodvision.detection.find.line_and_body_rods` (bright lines alone, dark
    bodies too), the one whose measured diameter is nearer the guess (in ratio) is kept: on
    photos of clean thin rods the dark-body look can find many more "rods" than there are (in
    the gaps between them), and the width beside those is no rod's (docs/decisions.md).

    Returns
    -------
    lines : pandas.DataFrame
    (diameter_px, spread_px, n_used)
        As :func:`diameter_from_edges` returns them.
    """

    on_lines, with_bodies = line_and_body_rods(image, guess_px, None, mask)
    seen = _edge_profile_image(image, guess_px)
    measured, failure = [], None
    for lines in [on_lines] if with_bodies is on_lines else [on_lines, with_bodies]:
        try:
            measured.append((lines, diameter_from_edges(image, lines, guess_px, seen)))
        except InputError as error:
            failure = error
    if not measured:
        raise failure
    return min(measured, key=lambda found: abs(np.log(found[1][0] / guess_px)))


def coarse_diameter_px(image, mask=None, darkness=None):
    """First guess of the rod diameter: the trial diameter that agrees best with itself
    (:func:`coarse_trials`, :func:`_best_trial`), on the bright lines alone or on the dark
    bodies too.

    The bodies show thin rods whose bright line is too faint, but on wide rods a small trial
    takes each of the two dark rims beside the line for a rod. So the bodies' guess is taken
    where the lines give none, one under ``BODY_SEARCH_BELOW_PX``, or one that no trial agrees
    with (it rests on support alone, and may be the width of bundles of thin rods); there, the
    bodies' guess is the width whose lines lie side by side most (:func:`_most_side_by_side_px`).
    But not one wider than the lines' that rests on support alone too: the bodies show bundles
    of thin rods whole. Otherwise the bodies' guess among trials below half the lines' guess. A
    bodies' guess under half the lines' (rims, or single rods of bundles that the lines see
    whole) is taken only where many more lines lie side by side one of its widths apart than
    one of the lines' widths apart (:func:`_lies_side_by_side`): touching rods do, in bundles or
    not; a rod's two rims lie two of their widths apart, and bundles seldom touch. The photos
    behind these rules are in docs/decisions.md.

    The trials below ``COARSE_FIRST_TRIAL`` are run, one at a time and the smallest last, only
    while they may change the guess (:func:`_thinner_may_matter`).

    ``darkness`` is :func:`~rodvision.detection.windows.darkness_sums` of the photo and mask, if
    already computed.
    """
    if darkness is None:
        darkness = darkness_sums(image, mask)
    trials = coarse_trials(image, mask, darkness)
    guess = _guess_from_trials(trials)
    for smallest in range(COARSE_FIRST_TRIAL, 0, -1):
        if not _thinner_may_matter(trials, guess, *COARSE_DIAMETERS_PX[[smallest, smallest - 1]]):
            break
        for look, trial in _coarse_trial(image, mask, darkness, COARSE_DIAMETERS_PX[smallest - 1]).items():
            if trial is not None:
                trials[look].insert(0, trial)
        guess = _guess_from_trials(trials)
    if guess is None:
        raise InputError("image: no rods seen (no straight bright lines with dark rims)")
    return guess


def _thinner_may_matter(trials, guess, smallest_d, thinner_d):
    """Whether the trial ``thinner_d``, the next below the smallest run (``smallest_d``), may
    change the coarse guess: unless the best of the bright lines' trials (:func:`_best_trial`)
    agrees with itself, the guess lies more than ``NEAR_AGREEMENT_LOG`` above ``thinner_d`` (so
    that it cannot nearly agree with the rods' width), at least ``SINGLE_RODS_SIDE_BY_SIDE``
    lines lie side by side one guessed width apart (single rods, not bundles), and the trial of
    ``smallest_d`` found fewer long lines than another with each look.

    A guess resting on support alone may change with the support of a thinner trial: the lines
    that the smallest trials find on thin rods can outweigh a width that a wider trial measured
    beside bundles of them (docs/decisions.md).
    """
    on_lines = _best_trial(trials["lines"])
    if guess is None or on_lines is None or not on_lines[1] or np.log(guess / thinner_d) <= NEAR_AGREEMENT_LOG:
        return True
    if _most_side_by_side(trials["lines"] + trials["bodies"], guess) < SINGLE_RODS_SIDE_BY_SIDE:
        return True  # bundles of thin rods, maybe: only the thinner trials resolve their rods
    return any(found_at and found_at[0][0] == smallest_d and found_at[0][1] == max(trial[1] for trial in found_at)
               for found_at in trials.values())


def _guess_from_trials(trials):
    """The guess of :func:`coarse_diameter_px` from the coarse trials (:func:`coarse_trials`),
    or None where no trial measured a width."""
    seen = trials["lines"] + trials["bodies"]
    on_lines = _best_trial(trials["lines"])
    with_bodies = _best_trial(trials["bodies"])
    if on_lines is None:
        return None if with_bodies is None else with_bodies[0]
    if with_bodies is not None and (on_lines[0] < BODY_SEARCH_BELOW_PX or not on_lines[1]):
        bodies_px = _most_side_by_side_px(trials["bodies"], seen, with_bodies[0], 0.5 * on_lines[0])
        bundles = bodies_px > on_lines[0] and not with_bodies[1]
        if not bundles and (bodies_px > 0.5 * on_lines[0] or _lies_side_by_side(seen, bodies_px, on_lines[0])):
            return bodies_px
    thinner = _best_trial([trial for trial in trials["bodies"] if trial[0] <= 0.5 * on_lines[0]])
    if thinner is not None and _lies_side_by_side(seen, thinner[0], on_lines[0]):
        return thinner[0]
    return on_lines[0]


def _most_side_by_side_px(bodies, trials, best_px, above_px):
    """The bodies' guess for thin rods: among ``best_px`` (:func:`_best_trial` of the bodies'
    trials) and the widths over ``above_px`` and more than ``SELF_CONSISTENT_LOG`` from it that
    credible bodies' trials (:func:`_credible`) nearly agreeing with themselves
    (``NEAR_AGREEMENT_LOG``) measured, the one at which the coarse ``trials`` saw the most lines
    side by side one width apart (:func:`_most_side_by_side`), ``best_px`` where that is as many.

    Thin rods touching a neighbour climb, on that side, towards its bright line, so the smallest
    trials measure them half as wide again, and the trials that measure their width may not be
    the ones nearest it. A trial twice the width it measures sees no rods of that width; and
    rims, under half the lines' guess (``above_px``), lie side by side as often as wide rods do
    (docs/decisions.md).
    """
    widths_px = [width for trial_d, _, width, _ in _credible(bodies)
                 if abs(np.log(width / trial_d)) <= NEAR_AGREEMENT_LOG
                 and abs(np.log(width / best_px)) > SELF_CONSISTENT_LOG and width > above_px]
    return max([best_px] + widths_px,
               key=lambda width: (_most_side_by_side(trials, width), width == best_px))


def _lies_side_by_side(trials, thinner_px, wider_px):
    """Whether the coarse trials saw more than ``SIDE_BY_SIDE_RATIO`` times as many lines side
    by side one thinner width apart as one wider width apart, and one more
    (:func:`_most_side_by_side`): whether the rods have the thinner width.

    Touching rods lie so, wherever rods lie close, and bundles of them seldom. The rims of wide
    rods lying side by side do too, but a little less often than the rods, so only a much
    larger count is the rods' (``SIDE_BY_SIDE_RATIO``). The numbers of lines found do not tell
    rods from bundles, nor always the widths measured beside them: a thin rod's side touching
    another rod climbs towards its bright line (docs/decisions.md).
    """
    return _most_side_by_side(trials, thinner_px) > SIDE_BY_SIDE_RATIO * (_most_side_by_side(trials, wider_px) + 1)


def _most_side_by_side(trials, width_px):
    """How many long lines the coarse trial nearest ``width_px`` found (with either look) whose
    nearest neighbour lies beside them one width away (``SIDE_BY_SIDE_SPACING`` widths:
    :func:`_nearest_beside_px`), among the trials that did not measure the rods more than
    ``NEAR_AGREEMENT_LOG`` thinner than the width (0 where none is left).

    The trial nearest the width, because a trial finds no two lines much closer than itself:
    trials wider than the rods find every second or third one, smaller trials break wide rods'
    lines apart. Not one that measured thinner rods: its lines one width apart are every second
    or third of those rods, not rods of that width side by side (docs/decisions.md). A trial
    that measured them wider counts: a thin rod's side touching another climbs towards its
    bright line (see :func:`_lies_side_by_side`).
    """
    trials = [trial for trial in trials if np.log(width_px / trial[2]) <= NEAR_AGREEMENT_LOG]
    if not trials:
        return 0
    offset = np.array([abs(np.log(trial[0] / width_px)) for trial in trials])
    low, high = SIDE_BY_SIDE_SPACING
    return max(int(((nearest_px >= low * width_px) & (nearest_px <= high * width_px)).sum())
               for (*_, nearest_px), off in zip(trials, offset) if off == offset.min())


def coarse_trials(image, mask=None, darkness=None):
    """The rods' width measured at each trial diameter of a geometric grid.

    For each trial, the detector (without a length prior) runs on the darkest window of the
    photo, shrunk so that a trial diameter of 12 pixels or more is seen in 8 (:func:`_trial_shrink`),
    and the rods' width is measured on the window itself beside the lines it finds
    (:func:`diameter_from_edges`): those on the bright lines alone,
    and those :func:`rodvision.detection.find.find_rods` keeps (found with the dark bodies too where that
    finds many more rods). A window too small for the rods (:func:`_cut_by_window`) is doubled
    until it holds enough of them. The search runs up the grid from ``COARSE_FIRST_TRIAL``, and
    stops once larger trials find few lines either way, once it is past the rods' width
    (:func:`_past_the_rods`), or at its first trial where the rods are thinner than that
    (:func:`_thinner_than_the_search`). ``darkness`` is
    :func:`~rodvision.detection.windows.darkness_sums` of the photo and mask, if already computed.

    Returns
    -------
    dict
        ``lines`` and ``bodies``: lists of (trial diameter, long lines found, width measured,
        each long line's distance to its nearest neighbour beside it), all in photo pixels
        (:func:`_measured_trial`); a trial whose lines show too few edges is left out.
    """
    trials = {"lines": [], "bodies": []}
    if darkness is None:
        darkness = darkness_sums(image, mask)
    for trial_d in COARSE_DIAMETERS_PX[COARSE_FIRST_TRIAL:]:
        if 4 * trial_d > min(image.shape):
            break
        measured = _coarse_trial(image, mask, darkness, trial_d)
        for look, trial in measured.items():
            if trial is not None:
                trials[look].append(trial)
        if (_thinner_than_the_search(trials["lines"]) or all(_faded(found_at) for found_at in trials.values())
                or _past_the_rods(trials["lines"], measured["lines"])):
            break  # larger trials only blur the lines further away
    return trials


def _coarse_trial(image, mask, darkness, trial_d):
    """One trial of :func:`coarse_trials` (:func:`_trial_in_window`), on a window doubled while
    it is too small for the rods (:func:`_cut_by_window`), up to ``COARSE_MAX_WINDOW_D`` trial
    diameters and ``COARSE_MAX_WORK_PX``."""
    shrink = _trial_shrink(trial_d)
    size_px = int(max(COARSE_WINDOW_PX, COARSE_WINDOW_D * trial_d))
    largest_px = min(COARSE_MAX_WINDOW_D * trial_d,
                     COARSE_MAX_WORK_PX * max(1, int(trial_d // COARSE_WORK_DIAMETER_PX)))
    measured, cut = _trial_in_window(image, mask, darkness, trial_d, shrink, size_px)
    while cut and size_px < max(image.shape) and 2 * size_px <= largest_px:
        size_px *= 2
        measured, cut = _trial_in_window(image, mask, darkness, trial_d, shrink, size_px)
    return measured


def _past_the_rods(on_lines, last):
    """Whether the coarse search has gone past the rods' width: the best of the bright lines'
    trials ``on_lines`` (:func:`_best_trial`) agrees with itself, and the ``last`` trial of them,
    wider than its width, does not (``SELF_CONSISTENT_LOG``); larger trials then change no
    guess (docs/decisions.md).
    """
    best = _best_trial(on_lines)
    if best is None or not best[1] or last is None:
        return False
    trial_d, _, width_px, _ = last
    return trial_d > best[0] and abs(np.log(width_px / trial_d)) > SELF_CONSISTENT_LOG


def _thinner_than_the_search(on_lines):
    """Whether the rods are thinner than every trial up the grid: the only bright-lines trial so
    far (``on_lines``, the first of the search to measure a width) measured them more than
    ``NEAR_AGREEMENT_LOG`` thinner than itself.

    Wider trials then see bundles of rods, or nothing, and the thinner ones, run after
    (:func:`_thinner_may_matter`), decide (docs/decisions.md).
    """
    return len(on_lines) == 1 and np.log(on_lines[0][0] / on_lines[0][2]) > NEAR_AGREEMENT_LOG


def _trial_in_window(image, mask, darkness, trial_d, shrink, size_px):
    """One trial of :func:`coarse_trials` on the darkest window ``size_px`` wide: its lines found
    on the window shrunk ``shrink`` times (:func:`_trial_shrink`), the rods' width measured
    beside them on the window itself (on the shrunk window it came out wider: docs/decisions.md).

    Returns
    -------
    measured : dict
        ``lines`` and ``bodies``: the trial as :func:`_measured_trial` gives it, or None.
    cut : bool
        Whether the window is too small for the rods (:func:`_cut_by_window`).
    """

    window, (on_lines, with_bodies), scale_xy, work_px = _lines_in_window(image, mask, darkness, trial_d, shrink, size_px)
    seen = _edge_profile_image(window, trial_d)
    measured = {"lines": _measured_trial(seen, _scaled_lines(on_lines, *scale_xy), trial_d)}
    # Where the bodies do not help, find_rods keeps the lines alone: the same measurement.
    measured["bodies"] = (_measured_trial(seen, _scaled_lines(with_bodies, *scale_xy), trial_d)
                          if bodies_help(on_lines, with_bodies) else measured["lines"])
    return measured, _cut_by_window([on_lines, with_bodies], trial_d / shrink, work_px)


def _lines_in_window(image, mask, darkness, trial_d, shrink, size_px, body_look=True):
    """The darkest window ``size_px`` wide (:func:`~rodvision.detection.windows.busiest_window`),
    and the two tables of :func:`rodvision.detection.find.line_and_body_rods` found at
    ``trial_d`` on it shrunk ``shrink`` times (in the shrunk window's pixels; without
    ``body_look`` the dark bodies are not looked at, and the second table is the first), the
    scales (x, y) back to the window's pixels (:func:`_scaled_lines`) and the shrunk window's
    smaller side."""
    window, window_mask = busiest_window(image, mask, size_px, darkness)
    work, work_mask = window, window_mask
    if shrink > 1:
        shape = (max(int(round(window.shape[1] / shrink)), 1), max(int(round(window.shape[0] / shrink)), 1))
        work = cv2.resize(window, shape, interpolation=cv2.INTER_AREA)
        if window_mask is not None:
            work_mask = cv2.resize(window_mask.astype(np.uint8), shape, interpolation=cv2.INTER_NEAREST) > 0
    found = line_and_body_rods(work, trial_d / shrink, None, work_mask, body_look=body_look)
    return window, found, (window.shape[1] / work.shape[1], window.shape[0] / work.shape[0]), min(work.shape)


def _trial_shrink(trial_d):
    """How many times a trial's window is shrunk for the detector: 1 below
    ``COARSE_SHRINK_FROM_PX``; above, so that the detector sees the trial diameter in just over
    ``rodvision.detection.ridges.MIN_FILTER_DIAMETER_PX`` pixels (which it does not upsample): a 15.7 px
    trial on a quarter of the pixels.

    Not below: the counts of long lines of the thinner trials decide between close calls, and
    shrunk, or looked at without the detector's upsampling, those trials found more lines along
    bundles of rods, lost the look at the dark bodies, or blurred the rods' lines
    (docs/decisions.md).
    """
    if trial_d < COARSE_SHRINK_FROM_PX:
        return 1.0
    # A hair over the filter's diameter once shrunk, so that the detector does not upsample.
    return trial_d / ridges.MIN_FILTER_DIAMETER_PX * (1.0 - 1e-9)


def _scaled_lines(lines, scale_x, scale_y):
    """Lines found on a window resized to ``1 / scale`` of its pixels (pixel centres mapped as
    :func:`cv2.resize` maps them), in the pixels of the window itself: the columns
    :func:`diameter_from_edges` reads."""
    if scale_x == scale_y == 1.0:
        return lines
    theta = np.deg2rad(lines["angle_deg"].to_numpy(dtype=float))
    length = lines["length_px"].to_numpy(dtype=float)
    along_x, along_y = length * np.cos(theta) * scale_x, -length * np.sin(theta) * scale_y
    return pd.DataFrame({"x_px": (lines["x_px"].to_numpy(dtype=float) + 0.5) * scale_x - 0.5,
                         "y_px": (lines["y_px"].to_numpy(dtype=float) + 0.5) * scale_y - 0.5,
                         "angle_deg": np.rad2deg(np.arctan2(-along_y, along_x)),
                         "length_px": np.hypot(along_x, along_y)})


def _cut_by_window(tables, d_px, window_px):
    """Whether a window is too small for the rods: the look (of ``tables``) that finds the most
    long lines finds fewer than ``COARSE_MIN_LINES``, and their upper quartile is at least
    ``COARSE_CUT_FRACTION`` of the window's width (most rods cut by its edges; few fit whole)."""
    lengths_px = max((lines["length_px"].to_numpy() for lines in tables),
                     key=lambda lengths: int((lengths >= MIN_LINE_D * d_px).sum()))
    lengths_px = lengths_px[lengths_px >= MIN_LINE_D * d_px]
    if lengths_px.size >= COARSE_MIN_LINES:
        return False
    return lengths_px.size > 0 and np.quantile(lengths_px, 0.75) >= COARSE_CUT_FRACTION * window_px


def _measured_trial(seen, lines, trial_d):
    """One trial of :func:`coarse_trials`: (trial diameter, long lines found, width measured
    beside them on ``seen``, :func:`_edge_profile_image` of the window, and how far each
    of those lines lies from its nearest neighbour beside it, :func:`_nearest_beside_px`), or
    None where the lines show too few edges."""
    try:
        width_px = diameter_from_edges(None, lines, trial_d, seen)[0]
    except InputError:
        return None
    long_lines = lines[lines["length_px"] >= MIN_LINE_D * trial_d]
    return float(trial_d), len(long_lines), width_px, _nearest_beside_px(long_lines)


def _nearest_beside_px(lines):
    """How far (pixels, across) each line lies from the nearest line beside it: within
    ``SIDE_BY_SIDE_DEG`` of parallel and overlapping along (``SIDE_BY_SIDE_OVERLAP``); inf where
    none is."""
    x_px, y_px, ux, uy, half_px = segments.line_geometry(lines, "length_px")
    ux, uy = ux[:, None], uy[:, None]
    dx, dy = x_px[None, :] - x_px[:, None], y_px[None, :] - y_px[:, None]
    angle_deg = lines["angle_deg"].to_numpy()
    turn_deg = np.abs((angle_deg[None, :] - angle_deg[:, None] + 90.0) % 180.0 - 90.0)
    summed_length_px = 2.0 * (half_px[:, None] + half_px[None, :])
    beside = (turn_deg < SIDE_BY_SIDE_DEG) & (np.abs(dx * ux + dy * uy) < SIDE_BY_SIDE_OVERLAP * summed_length_px)
    np.fill_diagonal(beside, False)
    return np.where(beside, np.abs(dy * ux - dx * uy), np.inf).min(axis=1, initial=np.inf)


def _faded(trials):
    """Whether the last ``COARSE_PATIENCE`` trials are none of them credible (:func:`_is_credible`)."""
    if len(trials) <= COARSE_PATIENCE:
        return False
    return not any(_is_credible(trials)[-COARSE_PATIENCE:])


def _best_trial(trials):
    """Among trials that found at least a third as many long lines as the best, the one that
    agrees with itself (``SELF_CONSISTENT_LOG``) and whose width has the most support (the long
    lines found by all the trials measuring that width, within ``PLATEAU_FRACTION``), then the
    one whose width is closest to itself: (that width, whether that trial agrees with itself),
    or None without trials.

    At the right trial the lines are rods' lines and their width is the trial; too small a
    trial breaks lines apart, too large a one blurs them away, and the widths disagree.
    """
    if not trials:
        return None
    counts = np.array([trial[1] for trial in trials])
    widths = np.array([trial[2] for trial in trials])
    ranked = []
    for trial, _, width, _ in _credible(trials):
        mismatch = abs(np.log(width / trial))
        measuring = np.abs(widths / width - 1.0) <= PLATEAU_FRACTION
        ranked.append((mismatch > SELF_CONSISTENT_LOG, -int(counts[measuring].sum()), mismatch, width))
    disagrees, *_, width_px = min(ranked)
    return float(width_px), not disagrees


def _credible(trials):
    """The trials that found at least a third as many long lines as the one that found most."""
    return [trial for trial, credible in zip(trials, _is_credible(trials)) if credible]


def _is_credible(trials):
    """Per trial, whether it found at least a third as many long lines as the one that found most."""
    most = max(trial[1] for trial in trials)
    return [trial[1] >= most / 3.0 for trial in trials]


def _edge_profile_image(image, guess_px):
    """The photo as :func:`diameter_from_edges` samples it: illumination-normalised over blocks
    8 diameters of ``guess_px`` wide, and its background level there (the median of its pixels
    over 0.8; 1 where there are none)."""
    normalised = ridges.normalise_illumination(image, 8.0 * guess_px)
    bright = normalised[normalised > 0.8]  # a copy: its median may reorder it (5 times quicker)
    return normalised, float(ridges.median_reordering(bright)) if bright.size else 1.0


def diameter_from_edges(image, lines, guess_px, seen=None, deblur=False):
    """Rod diameter from where the photo climbs back to the background beside each line.

    For each line at least ``MIN_LINE_D`` long, the illumination-normalised photo is averaged
    along the middle of the line at offsets across it; on each side, beyond the darkest rim value,
    the offset where it climbs most steeply (the rod's edge, wherever the blur puts the levels)
    is a half-width. Sides where another rod touches do not climb back and give nothing (or too
    much); the mode of the half-widths is that of the free sides. With ``deblur``, twice how
    far beyond the edge the blur puts the steepest climb (:func:`_steepest_beyond_edge_px`, on
    the mean profile of the sides within 15 % of the mode) is taken off it where it is at least
    ``DEBLUR_MARGIN`` of D.

    ``seen`` is :func:`_edge_profile_image` of ``image`` at ``guess_px``, if already computed
    (the image is then not read).

    Returns
    -------
    diameter_px, spread_px : float
        Twice the mode of the half-widths (less the blur's push with ``deblur``), and the robust
        spread of the diameters they imply.
    n_used : int
        Half-widths that went into the estimate.
    """
    lines = lines[lines["length_px"] >= MIN_LINE_D * guess_px]
    if lines.empty:
        raise InputError("image: no rods seen (no straight bright lines found)")
    normalised, background = _edge_profile_image(image, guess_px) if seen is None else seen
    step_px = max(guess_px / 40.0, 0.05)
    offsets = np.arange(step_px, PROFILE_REACH_D * guess_px, step_px)
    along_fraction = np.linspace(-0.3, 0.3, 15)
    theta = np.deg2rad(lines["angle_deg"].to_numpy())
    ux, uy = np.cos(theta), -np.sin(theta)
    # Sample points: line x along-position x offset.
    along = along_fraction[None, :, None] * lines["length_px"].to_numpy()[:, None, None]
    inner = offsets < 0.6 * guess_px
    half_widths, free_profiles = [], []
    for sign in (-1.0, 1.0):
        across = sign * offsets[None, None, :]
        xs = lines["x_px"].to_numpy()[:, None, None] + along * ux[:, None, None] - across * uy[:, None, None]
        ys = lines["y_px"].to_numpy()[:, None, None] + along * uy[:, None, None] + across * ux[:, None, None]
        profile = ridges.sample_bilinear(normalised, xs, ys).mean(axis=1)  # lines x offsets
        rim = profile[:, inner].min(axis=1)
        rim_at = np.argmin(np.where(inner[None, :], profile, np.inf), axis=1)
        beyond_rim = np.arange(offsets.size)[None, :] >= rim_at[:, None]
        climbs_back = np.where(beyond_rim, profile, -np.inf).max(axis=1) - rim >= 0.5 * (background - rim)
        # Sides that never climb back towards the background (a neighbour touches), or leave
        # under three steps beyond the rim, give nothing.
        free = climbs_back & (offsets.size - 1 - rim_at >= 3)
        slope = np.diff(profile, axis=1)[free]
        # The steepest step beyond the rim, refined by a parabola through it and its neighbours
        # where it has both.
        steepest = np.argmax(np.where(beyond_rim[free, :-1], slope, -np.inf), axis=1)
        rows = np.flatnonzero((steepest > rim_at[free]) & (steepest < slope.shape[1] - 1))
        a, b, c = (slope[rows, steepest[rows] + k] for k in (-1, 0, 1))
        curvature = a - 2 * b + c
        beyond = (steepest - rim_at[free]).astype(slope.dtype)  # steps from the rim
        beyond[rows] += np.divide(0.5 * (a - c), curvature, out=np.zeros_like(a), where=curvature != 0)
        half_widths.append(offsets[0] + (rim_at[free] + beyond + 0.5) * step_px)
        free_profiles.append(profile[free])
    half_widths = np.concatenate(half_widths)
    if half_widths.size < 3:
        raise InputError("image: too few rod edges seen to measure the rod diameter")
    value, spread, n_used = _mode_of(2.0 * half_widths, bin_px=max(0.02 * guess_px, 0.05))
    if not deblur:
        return value, spread, n_used
    near = np.abs(2.0 * half_widths - value) <= 0.15 * value
    mean_profile = np.concatenate(free_profiles)[near].mean(axis=0)
    push_px = 2.0 * _steepest_beyond_edge_px(offsets, mean_profile, background, 0.5 * value)
    return value - (push_px if push_px >= DEBLUR_MARGIN * value else 0.0), spread, n_used


def _rod_profile(params, offsets_px):
    """A rod's cross-section as the photo shows it, at offsets from its axis: dark (``contrast``)
    to its edge ``radius_px`` from the axis, giving back ``line`` of that along its bright axial
    line (a Gaussian ``line_width`` of the radius wide, its sigma), all blurred by a Gaussian
    ``sigma_px``."""
    background, contrast, line, radius_px, sigma_px, line_width = params
    fine_px = radius_px / 100.0
    reach_px = np.abs(offsets_px).max() + 4.0 * sigma_px + fine_px
    xs = np.arange(-reach_px, reach_px + 0.5 * fine_px, fine_px)
    bright = np.exp(-0.5 * (xs / (line_width * radius_px)) ** 2)
    inside = np.clip((radius_px - np.abs(xs)) / fine_px + 0.5, 0.0, 1.0)  # anti-aliased: smooth in radius_px
    sharp = 1.0 - inside * contrast * (1.0 - line * bright)
    half_kernel = int(4.0 * sigma_px / fine_px) + 1
    kernel = np.exp(-0.5 * (np.arange(-half_kernel, half_kernel + 1) * fine_px / sigma_px) ** 2)
    blurred = np.convolve(sharp, kernel / kernel.sum(), mode="same")
    return background * np.interp(offsets_px, xs, blurred)


def _steepest_beyond_edge_px(offsets_px, profile, background, radius_px):
    """How far beyond the rod's edge the photo climbs most steeply: the rod's profile
    (:func:`_rod_profile`) fitted to ``profile``, and its steepest climb beyond its darkest rim.

    Blur (lens and pixels) mixes the edge's climb with the fall of the bright line inside it,
    pushing the steepest climb outward by a growing part of the blur's width. The fit starts
    from the blur that the edge width of ``profile`` shows (its climb from the rim, 10 % to
    90 %, over ``EDGE_WIDTH_SIGMAS``)."""
    rim_at = np.argmin(np.where(offsets_px < 1.2 * radius_px, profile, np.inf))
    top_at = rim_at + np.argmax(profile[rim_at:]) + 1  # beyond the climb's top, neighbours
    climb = profile[rim_at:top_at]
    levels = profile[rim_at] + np.array([0.1, 0.9]) * (climb.max() - profile[rim_at])
    edge_px = np.interp(levels, np.maximum.accumulate(climb), offsets_px[rim_at:top_at])
    sigma_px = float(np.clip((edge_px[1] - edge_px[0]) / EDGE_WIDTH_SIGMAS, 0.05 * radius_px, radius_px))
    first = [background, 0.9, 0.8, radius_px, sigma_px]
    low = [0.5 * background, 0.1, 0.0, 0.5 * radius_px, 0.02 * radius_px]
    high = [1.5 * background, 1.0, 1.0, 1.5 * radius_px, radius_px]
    # The line's width is tried on a grid, then at the parabola's minimum through the best one
    # and its neighbours (fitted freely with the blur, the two trade off and the fit stalls in
    # shallow minima); the best fit of the others at each.
    def fitted_at(line_width):
        fit = least_squares(lambda p: _rod_profile((*p, line_width), offsets_px[:top_at]) - profile[:top_at], first,
                            bounds=(low, high), diff_step=1e-2)
        return fit.cost, (*fit.x, line_width)

    fits = [fitted_at(line_width) for line_width in LINE_WIDTHS]
    costs = np.array([cost for cost, _ in fits])
    best = int(np.argmin(costs))
    if 0 < best < costs.size - 1:
        a, b, c = costs[best - 1:best + 2]
        curvature = a - 2.0 * b + c
        if curvature > 0:
            step = LINE_WIDTHS[1] - LINE_WIDTHS[0]
            fits.append(fitted_at(LINE_WIDTHS[best] + 0.5 * (a - c) / curvature * step))
    params = min(fits, key=lambda found: found[0])[1]
    fine_px = np.linspace(0.0, offsets_px[-1], 1000)
    fitted = _rod_profile(params, fine_px)
    rim_at = np.argmin(np.where(fine_px < params[3], fitted, np.inf))
    steepest_px = fine_px[rim_at + np.argmax(np.diff(fitted[rim_at:]))] + 0.5 * (fine_px[1] - fine_px[0])
    return steepest_px - params[3]


def length_from_lines(image, lines, diameter_px):
    """Rod length, tip to tip, from the lines found on a photo: the mode of the lengths between
    the two tips of the lines whose tips are both free (:func:`tip_to_tip_px`; longer lines weigh
    more), or of the lines' own lengths where fewer than ``MIN_FREE_TIPS`` are.

    Returns
    -------
    length_px, spread_px : float
        The mode, and the robust spread of the lengths near it.
    n_used : int
    """
    lines = lines[lines["length_px"] >= MIN_LINE_D * diameter_px]
    if lines.empty:
        raise InputError("image: no rods seen (no line is several diameters long)")
    lengths_px = tip_to_tip_px(_edge_profile_image(image, diameter_px), lines, diameter_px)
    if lengths_px.size < MIN_FREE_TIPS:
        lengths_px = lines["length_px"].to_numpy(dtype=float)
    return _mode_of(lengths_px, bin_px=0.25 * diameter_px, weights=lengths_px)


def tip_to_tip_px(seen, lines, diameter_px):
    """The length between a line's two tips, for each line whose tips are both free.

    Along the line's axis beyond each end (from ``TIP_REACH_IN_D`` inside it to
    ``TIP_REACH_OUT_D`` beyond), the illumination-normalised photo ``seen``
    (:func:`_edge_profile_image`: the photo and its background level) is sampled across the
    rod's width (``TIP_WIDTH_D`` either side of the axis). Near the axis (``TIP_ACROSS_D``) it is
    darkest on the rod; beyond that, where it climbs most steeply is the tip. The tip is free
    where, across the whole width, the photo beyond it climbs back at least half way to the
    background from its darkest before it, and that darkest is at least half as dark as the
    line's middle (the line's end lies on its rod). Another rod touching the tip keeps it dark
    across its width, even where its own bright line lies on the axis; so does the edge of the
    photo.

    Returns
    -------
    numpy.ndarray
        Tip-to-tip lengths (pixels) of the lines with both tips free.
    """
    normalised, background = seen
    step_px = max(diameter_px / 20.0, 0.05)
    offsets = np.arange(-TIP_REACH_IN_D * diameter_px, TIP_REACH_OUT_D * diameter_px, step_px)
    across = np.linspace(-TIP_WIDTH_D, TIP_WIDTH_D, 9) * diameter_px
    near_axis = np.abs(across) <= TIP_ACROSS_D * diameter_px
    x_px, y_px, ux, uy, half_px = (column[:, None, None] for column in segments.line_geometry(lines, "length_px"))

    def profiles(along_px):
        """The photo near the axis and across the width (each lines x points), ``along_px``
        (lines x points) from each line's centre along it."""
        xs = x_px + along_px[:, None, :] * ux - across[None, :, None] * uy
        ys = y_px + along_px[:, None, :] * uy + across[None, :, None] * ux
        samples = ridges.sample_bilinear(normalised, xs, ys)
        return samples[:, near_axis].mean(axis=1), samples.mean(axis=1)

    middle = np.median(profiles(np.linspace(-0.25, 0.25, 11)[None, :] * 2.0 * half_px[:, 0, 0, None])[1], axis=1)
    points = np.arange(offsets.size)[None, :]
    length_px, free = 0.0, True
    for sign in (-1.0, 1.0):
        on_axis, across_width = profiles(sign * (half_px[:, 0] + offsets[None, :]))
        darkest_at = np.argmin(np.where(offsets <= 0.0, on_axis, np.inf), axis=1)
        tip_at = np.argmax(np.where(points[:, :-1] >= darkest_at[:, None], np.diff(on_axis, axis=1), -np.inf), axis=1)
        darkest = np.where(points <= tip_at[:, None], across_width, np.inf).min(axis=1)
        climbs_back = np.where(points > tip_at[:, None], across_width, -np.inf).max(axis=1) - darkest
        free = free & (climbs_back >= 0.5 * (background - darkest)) & (background - darkest >= 0.5 * (background - middle))
        length_px = length_px + half_px[:, 0, 0] + offsets[tip_at] + 0.5 * step_px
    return length_px[free]


def _mode_of(values, bin_px, weights=None):
    """Mode of a sample (peak of a smoothed histogram), refined by the median near it.

    Returns the mode, the robust standard deviation (1.4826 MAD) of the values within 15 % of
    it, and how many those are.
    """
    n_bins = max(int(np.ceil(np.ptp(values) / bin_px)), 1) + 1
    counts, edges = np.histogram(values, bins=n_bins, range=(values.min(), values.min() + n_bins * bin_px), weights=weights)
    smooth = convolve1d(counts.astype(float), [1.0, 2.0, 3.0, 2.0, 1.0], mode="constant")
    peak = 0.5 * (edges[np.argmax(smooth)] + edges[np.argmax(smooth) + 1])
    near = values[np.abs(values - peak) <= 0.15 * peak]
    if near.size == 0:
        return float(peak), 0.0, 0
    centre = float(np.median(near))
    spread = float(1.4826 * np.median(np.abs(near - centre)))
    return centre, spread, int(near.size)
