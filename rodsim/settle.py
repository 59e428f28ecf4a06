"""The Monte-Carlo kernel: rods moving down, one at a time, without ever overlapping.

This is the paper's method (Stokely, Diacou & Franklin 2003, after Buchalter & Bradley) made
exact for continuous positions:

* **A move.** One rod, picked at random among the rods allowed to move, gets a displacement
  drawn uniformly in the *lower* half disc of radius ``max_step`` (so a centre never rises) and
  a rotation drawn uniformly in ``+-max_step / R`` (``R`` the rod's bounding radius); when the
  tip would travel more than ``max_step`` both are scaled down together. The rod then follows
  the straight path in (x, y, theta) from its pose to the drawn one.
* **No tunnelling.** The path is followed in sub-steps no longer than the current clearance:
  while every other rod, the floor and the walls are at least ``clearance`` away, no point of
  the rod may travel more than ``clearance - MARGIN_D`` in the next sub-step, so nothing can be
  jumped over, however long the rod and the move. Near contact (clearance below ``NEAR_D``)
  the rod creeps by ``CREEP_STEP_D`` and that pose is tested exactly against every near rod;
  when it overlaps something, the poses a creep of ``TRIAL_STEP_D`` at a time would have tried
  on the way there are bisected, and the move ends at the last free one found, less than
  ``TRIAL_STEP_D`` short of the first blocked one (as if the rod had crept ``TRIAL_STEP_D`` at
  a time, a few tests instead of up to ``CREEP_STEPS``). A rod touching another can therefore
  still slide or roll off it. Every resting pose is exactly overlap-free, and a rod stops
  less than ``TRIAL_STEP_D`` from what stopped it.
* **Grazing.** Between two free poses tested ``s`` apart no point of the rod moves more than
  ``s``, so the path may pass through a corner it grazes by at most ``s / 2`` deep (a point
  deeper than that inside the other rod would be inside it at one of the two poses too): at
  most ``CREEP_STEP_D / 2`` = 5e-3 D here (a creep of ``TRIAL_STEP_D`` at a time: 5e-4 D).
  Measured while building an alpha = 10 pile of 400 rods (seed 2; every accepted move's path
  sampled every 2.5e-4 D): 4 of 71 000 accepted moves grazed, at most 1.5e-3 D deep (creeping
  by ``TRIAL_STEP_D`` instead: none of 64 000).
* **Free rotation (optional).** With ``max_turn > 0`` the rotation is drawn in ``+-max_turn``
  apart from the displacement, and neither is scaled down.
* **Lattice (optional).** With ``lattice > 0`` the drawn end point is snapped to the lattice
  node at or below it (rotation stays free). A move that cannot reach it is not made at all
  (``LATTICE_DROP``), or (``LATTICE_LAST_NODE``, the paper's "placed at its last allowable
  position") the rod goes to the last node of the lattice staircase to where it was stopped (each
  of x and y cut back toward the start to a whole number of spacings) with the rotation it
  reached, if that pose overlaps nothing (the jump of less than a spacing each way to it is not
  followed), else the move is not made.
* **Sticky floor (optional).** With ``floor = FLOOR_STICKY`` a rod whose lowest point is within
  ``NEAR_D`` of the floor is not moved again, so the floor keeps the angle a rod landed at.
* **Settling.** Moves go on until the potential energy (sum of centre heights) has dropped by
  less than ``energy_tol`` over the last ``window`` attempted moves, or ``max_attempts`` is hit.
* **Reproducible.** The kernels seed numba's generator themselves, so a seed gives the same
  moves bit for bit.

Units are D; angles are radians. Rods are described by :data:`Rods`, the box by :data:`Box`.
"""

from collections import namedtuple

import numpy as np
from numba import njit

from rodsim.cells import cells_in_range, move_rod, no_refcount_kernel
from rodsim.geometry import (
    box_clearance_extents,
    gap_lower_bound_cs,
    gap_margin_cs,
    half_extents_cs,
    rod_gap_cs,
    rod_gap_given_bound_cs,
    rod_separation_cs,
    rods_overlap_cs,
)

# Move-loop kernels never allocate, so they are compiled without numba's reference counting
# (no_refcount_kernel, ``_nrt=False``) and inlined into their callers: the same moves bit for bit,
# without the per-call cost of handing over the Rods and Cells arrays (docs/decisions.md).
#
# A move whose first trial pose overlaps the floor, a wall or one of its two hints is decided on an
# estimate of that pose without sines or cosines (_estimated_blocker); separations within
# FINE_TOLERANCE_D of zero and moves that go on are worked out exactly: the same answers, bit for bit.

TRIAL_STEP_D = 1e-3  # resolution of a stop: a rod rests closer than this (D) to what stopped it
CREEP_STEPS = 10  # a step near contact is this many trial steps
CREEP_STEP_D = CREEP_STEPS * TRIAL_STEP_D
MARGIN_D = 0.5 * TRIAL_STEP_D
NEAR_D = CREEP_STEP_D + MARGIN_D
NO_OVERLAP = -2  # what _first_overlap returns for a free pose (-1 is the floor or a wall)
BOUND_SLACK_D = 1e-7  # far above the rounding of a gap bound (D), far below MARGIN_D
STRETCH_D = 0.5  # after the probe, candidates are gathered this far (D) first (see _follow_path)
FINE_TOLERANCE_D = 1e-9  # an estimated first trial pose decides only separations farther than this from 0 (D)
UNSURE = -3  # what _estimated_blocker returns when the estimate cannot decide

Rods = namedtuple("Rods", "x y theta cos sin hx hy")
Rods.__doc__ = "Per-rod arrays: centre (D), angle (rad), its cosine and sine, bounding-box half extents (D)."

Box = namedtuple("Box", "length diameter shape width periodic radius lattice max_step max_turn floor lattice_stop",
                 defaults=(0.0, 0, 0))
Box.__doc__ = """The pile's fixed parameters: rod length and diameter (D), shape code, box width (D),
periodic sides, bounding radius of a rod (D), lattice spacing (D, 0 for none), longest move (D),
largest rotation drawn apart from the step (rad, 0: tied to the step), floor code
(:data:`FLOOR_FLAT` or :data:`FLOOR_STICKY`) and lattice stop rule (:data:`LATTICE_DROP` or
:data:`LATTICE_LAST_NODE`)."""

FLOOR_FLAT = 0
FLOOR_STICKY = 1  # a rod whose lowest point is within NEAR_D of the floor moves no more
LATTICE_DROP = 0  # a lattice move that cannot reach its end node is not made
LATTICE_LAST_NODE = 1  # ... or ends at the last node it reached, if that pose is free


@no_refcount_kernel
def set_pose(i, x, y, theta, rods, box):
    """Write a pose into the arrays of rod ``i`` (cosine, sine and extents follow)."""
    c = np.cos(theta)
    s = np.sin(theta)
    hx, hy = half_extents_cs(c, s, box.length, box.diameter, box.shape)
    rods.x[i] = x
    rods.y[i] = y
    rods.theta[i] = theta
    rods.cos[i] = c
    rods.sin[i] = s
    rods.hx[i] = hx
    rods.hy[i] = hy


@njit(cache=True, inline="always")
def _offset_x(dx, box):
    """Horizontal offset between two centres, through the nearest periodic image if periodic."""
    if box.periodic:
        return dx - box.width * np.floor(dx / box.width + 0.5)
    return dx


@no_refcount_kernel
def gather_candidates(i, x, y, half_x, half_y, rods, box, cells, cell_scratch, out):
    """Rods other than ``i`` whose bounding boxes reach within (half_x, half_y) of (x, y); return how many.

    The cells read are those where such a rod's centre can lie (no half extent exceeds the
    bounding radius); each rod in them is kept when its bounding box, grown by (half_x,
    half_y), holds (x, y).
    """
    reach_x = half_x + box.radius
    reach_y = half_y + box.radius
    n_cells = cells_in_range(x - reach_x, x + reach_x, y - reach_y, y + reach_y, cells.grid, box.periodic, cell_scratch)
    count = 0
    for b in range(n_cells):
        cell = cell_scratch[b]
        for k in range(cells.counts[cell]):
            j = cells.members[cell, k]
            xj, yj = cells.boxes[cell, k, 0], cells.boxes[cell, k, 1]
            hxj, hyj = cells.boxes[cell, k, 2], cells.boxes[cell, k, 3]
            # branch-free (the test is a coin toss to the branch predictor): j is written, and kept if it passes
            out[count] = j
            count += (j != i) & (abs(_offset_x(xj - x, box)) < half_x + hxj) & (abs(yj - y) < half_y + hyj)
    return count


@njit(cache=True, inline="always")
def path_length(dx, dy, dtheta, box):
    """Longest distance any point of a rod travels on the path (dx, dy, dtheta), at most."""
    return np.sqrt(dx * dx + dy * dy) + abs(dtheta) * box.radius


@njit(cache=True, inline="always")
def _pose(t, x0, y0, theta0, dx, dy, dtheta, box):
    """The pose at fraction ``t`` of a path: centre, cosine, sine and bounding-box half extents."""
    c = np.cos(theta0 + t * dtheta)
    s = np.sin(theta0 + t * dtheta)
    hx, hy = half_extents_cs(c, s, box.length, box.diameter, box.shape)
    return x0 + t * dx, y0 + t * dy, c, s, hx, hy


@njit(cache=True, inline="always")
def _directed_cap(clearance, approach, travel):
    """The clearance cap (in D at full speed) that a clearance approached at ``approach`` allows.

    ``approach`` bounds how fast (per unit path fraction) the clearance can shrink; ``travel``
    is the bound used for every other constraint, so the slower the approach, the larger the
    cap: the rod may then go farther before that clearance is used up.
    """
    if approach <= 0.0:
        return np.inf
    return MARGIN_D + (clearance - MARGIN_D) * travel / approach


@njit(cache=True)
def _rod_clearance(xj, yj, cj, sj, hxj, hyj, here, motion, cap, box):
    """The clearance cap after looking at rod j (centre, cosine, sine, half extents) from ``here``.

    ``motion`` is (dx, dy, spin, travel): the path's displacement, the fastest any point turns
    (``|dtheta| R``) and the bound on any point's speed, all per unit path fraction. Returns
    ``cap`` lowered to what rod j allows, or -1.0 when rod j is near (exact gap below
    ``NEAR_D``). Rod j allows the larger of its exact gap and its separating-axis margin
    scaled by how slowly the rod approaches along that axis (the margin along a fixed axis
    shrinks no faster than the rod's points move along it). Cheap bounds (bounding discs,
    bounding boxes, the separating axis) skip the exact gap of rods that cannot lower ``cap``.

    Also returns the best lower bound on the gap to rod j that was worked out on the way
    (bounding boxes, separating axis or the exact gap; -inf when only the discs were looked at).
    """
    xt, yt, ct, st, hxt, hyt = here
    dx, dy, spin, travel = motion
    ox = _offset_x(xj - xt, box)
    oy = yj - yt
    limit = 2.0 * box.radius + cap
    if ox * ox + oy * oy >= limit * limit:
        return cap, -np.inf
    apart_x = abs(ox) - hxt - hxj
    apart_y = abs(oy) - hyt - hyj
    if apart_x >= cap or apart_y >= cap:
        return cap, max(apart_x, apart_y)
    margin, nx, ny = gap_lower_bound_cs(0.0, 0.0, ct, st, box.length, box.diameter, ox, oy, cj, sj, box.length, box.diameter)
    if margin >= cap:
        return cap, margin
    directed = -np.inf
    if margin > MARGIN_D:
        directed = _directed_cap(margin, max(dx * nx + dy * ny, 0.0) + spin, travel)
        if directed >= cap:
            return cap, margin
    gap = rod_gap_given_bound_cs(
        margin, 0.0, 0.0, ct, st, box.length, box.diameter, ox, oy, cj, sj, box.length, box.diameter, box.shape
    )
    if gap < NEAR_D and directed < NEAR_D:
        return -1.0, max(gap, margin)
    return min(cap, max(gap, directed)), max(gap, margin)


@njit(cache=True)
def _box_cap(here, motion, cap, box):
    """The clearance cap after looking at the floor and walls from ``here``; -1.0 when near.

    Each of floor, left and right wall allows its clearance scaled by how slowly the rod
    approaches it (see :func:`_rod_clearance`); a clearance below ``NEAR_D`` makes it near.
    """
    x, y, _, _, hx, hy = here
    dx, dy, spin, travel = motion
    floor = y - hy
    if floor < NEAR_D:
        return -1.0
    cap = min(cap, _directed_cap(floor, max(-dy, 0.0) + spin, travel))
    if not box.periodic:
        left = x - hx
        right = box.width - x - hx
        if min(left, right) < NEAR_D:
            return -1.0
        cap = min(cap, _directed_cap(left, max(-dx, 0.0) + spin, travel))
        cap = min(cap, _directed_cap(right, max(dx, 0.0) + spin, travel))
    return cap


@njit(cache=True, inline="always")
def _trial_overlaps(there, x_from, j, rods, box):
    """Whether the trial pose ``there`` (centre, cosine, sine, half extents) overlaps rod ``j``,
    taken at its periodic image nearest ``x_from``.

    Bounding boxes apart reject at once; otherwise the exact overlap test decides.
    """
    xj = x_from + _offset_x(rods.x[j] - x_from, box)
    yj = rods.y[j]
    if abs(xj - there[0]) >= there[4] + rods.hx[j] or abs(yj - there[1]) >= there[5] + rods.hy[j]:
        return False
    return rods_overlap_cs(
        there[0], there[1], there[2], there[3], box.length, box.diameter,
        xj, yj, rods.cos[j], rods.sin[j], box.length, box.diameter, box.shape,
    )


@njit(cache=True, inline="always")
def _swap(candidates, bounds, a, b):
    """Swap entries ``a`` and ``b`` of the candidates and their bounds."""
    candidates[a], candidates[b] = candidates[b], candidates[a]
    bounds[a], bounds[b] = bounds[b], bounds[a]


@no_refcount_kernel
def _start_bounds(here, reach, travelled, n_cand, candidates, bounds, rods, box):
    """Lower bounds on the gaps from the pose ``here`` to the first ``n_cand`` candidates, plus
    ``travelled`` (see :func:`_follow_path`), in ``bounds``; return how many candidates are kept.

    Each bound is the separating-axis margin (see :func:`gap_lower_bound_cs`). A rod at least
    ``reach`` away is dropped. The candidate with the smallest bound is swapped to the front, so
    that the next sub-step looks at it first: the cap it sets lets the bounds of the others skip
    them, and it is the likeliest to overlap a trial pose. The cap is a minimum over the
    candidates, so their order changes at most which overlapping rod is named as the blocker (a
    hint), never how far the rod gets.
    """
    kept = 0
    first = 0  # where the smallest bound kept so far is
    for k in range(n_cand):
        j = candidates[k]
        bound = gap_margin_cs(
            0.0, 0.0, here[2], here[3], box.length, box.diameter,
            _offset_x(rods.x[j] - here[0], box), rods.y[j] - here[1], rods.cos[j], rods.sin[j],
            box.length, box.diameter,
        )
        candidates[kept] = j
        bounds[kept] = bound + travelled
        if bound + travelled < bounds[first]:  # never true for a rod dropped next, unless nothing is kept yet
            first = kept
        kept += bound - BOUND_SLACK_D < reach  # branch-free: dropped rods are overwritten
    if kept > 0:
        _swap(candidates, bounds, 0, first)
    return kept


@njit(cache=True, inline="always")
def _gather_within(i, here, reach, travelled, rods, box, cells, cell_scratch, candidates, bounds):
    """Every rod (other than ``i``) less than ``reach`` from the pose ``here`` into ``candidates``,
    with its bound (see :func:`_start_bounds`; ``travelled`` is the distance the rod has
    travelled so far); return how many.

    Read from the cells: the rods whose bounding boxes come within ``reach`` of that of
    ``here`` (grown by ``BOUND_SLACK_D``, far above the rounding), then those whose bounds are
    less than ``reach``. Any other rod is at least ``reach`` away.
    """
    grown = reach + BOUND_SLACK_D
    n_cand = gather_candidates(i, here[0], here[1], here[4] + grown, here[5] + grown, rods, box, cells, cell_scratch,
                               candidates)
    return _start_bounds(here, reach, travelled, n_cand, candidates, bounds, rods, box)


@no_refcount_kernel
def _first_overlap(pose, x_from, candidates, n_cand, rods, box):
    """What the pose (centre, cosine, sine, half extents) overlaps: the floor or a wall (-1), else
    the first of ``candidates[:n_cand]`` it overlaps (rods taken at their images nearest
    ``x_from``), else :data:`NO_OVERLAP`."""
    if box_clearance_extents(pose[0], pose[1], pose[4], pose[5], box.width, box.periodic) < 0.0:
        return -1
    for k in range(n_cand):
        if _trial_overlaps(pose, x_from, candidates[k], rods, box):
            return candidates[k]
    return NO_OVERLAP


@njit(cache=True, inline="always")
def _fraction_at(t_from, k, travel):
    """The fraction ``k`` trial steps (``TRIAL_STEP_D``) along a path of ``travel`` from ``t_from``, at most 1."""
    return min(t_from + k * (TRIAL_STEP_D / travel), 1.0)


@no_refcount_kernel
def _last_free(t_from, k_free, blocker, path, candidates, n_cand, rods, box):
    """The last free pose of a creep step from ``t_from``: the creep pose is blocked by ``blocker``.

    The poses tried are those a creep of ``TRIAL_STEP_D`` at a time from ``t_from`` would try,
    ``k = k_free + 1 .. CREEP_STEPS`` steps along (``k_free`` steps along is free): bisection
    finds a free ``k`` whose next is blocked in a few tests, each of the floor, the walls and
    every one of ``candidates[:n_cand]`` (every rod the creep step can reach). ``path`` is (x0,
    y0, theta0, dx, dy, dtheta, travel): the start pose and the path (see :func:`_pose`) and its
    :func:`path_length`.

    Returns
    -------
    (float, int)
        That free fraction, and what blocks the next (a rod, or -1 for the floor or a wall).
    """
    x0, y0, theta0, dx, dy, dtheta, travel = path
    k_blocked = CREEP_STEPS
    while k_blocked - k_free > 1:
        k = (k_free + k_blocked) // 2
        pose = _pose(_fraction_at(t_from, k, travel), x0, y0, theta0, dx, dy, dtheta, box)
        hit = _first_overlap(pose, x0, candidates, n_cand, rods, box)
        if hit == NO_OVERLAP:
            k_free = k
        else:
            k_blocked, blocker = k, hit
    return _fraction_at(t_from, k_free, travel), blocker


@no_refcount_kernel
def _clearance_cap(here, motion, cap, near, travelled, left, n_cand, candidates, bounds, rods, box):
    """Look at the candidates from the pose ``here`` after the first sub-step: lower the cap, or find one near.

    ``motion`` is as in :func:`_rod_clearance`; ``travelled`` the distance (D) any point of the
    rod may have moved so far and ``left`` what is left of the path. Rods the rest of the path
    cannot reach are dropped from ``candidates[:n_cand]`` (and ``bounds``, see
    :func:`_follow_path`), rods whose bound keeps them out of the way are kept without a look,
    and the first rod found near goes to the front. Once the sub-step is near (``near`` on
    entry, or a rod found near), the others are no longer looked at for their clearance.

    Returns
    -------
    (int, float, bool)
        How many candidates are kept, the cap and whether the sub-step is near.
    """
    kept = 0
    out_of_reach = 2.0 * box.radius + left + MARGIN_D
    for k in range(n_cand):
        j = candidates[k]
        bound = bounds[k]
        clear = bound - travelled - BOUND_SLACK_D  # rod j is at least this far
        if clear >= (NEAR_D if near else max(cap, NEAR_D)):  # too far to lower the cap or be near
            candidates[kept] = j
            bounds[kept] = bound
            # dropped (branch-free) when the rest of the path cannot bring it near either
            kept += clear < left + NEAR_D
            continue
        ox = _offset_x(rods.x[j] - here[0], box)
        oy = rods.y[j] - here[1]
        if ox * ox + oy * oy >= out_of_reach * out_of_reach:
            continue  # the rest of the path cannot reach rod j
        bounds[kept] = bound
        candidates[kept] = j
        kept += 1
        if near:  # the step is a creep step whatever rod j allows
            continue
        clearance, lower = _rod_clearance(rods.x[j], rods.y[j], rods.cos[j], rods.sin[j], rods.hx[j], rods.hy[j],
                                          here, motion, cap, box)
        if lower + travelled > bound:
            bounds[kept - 1] = lower + travelled
        if clearance >= 0.0:
            cap = clearance
            continue
        near = True
        _swap(candidates, bounds, 0, kept - 1)  # looked at first in the next sub-step, it makes that one near at once
    return kept, cap, near


@njit(cache=True, inline="always")
def _follow_path(i, dx, dy, dtheta, rods, box, cells, cell_scratch, candidates, bounds, hint, hint2):
    """How far rod ``i`` gets along the path (dx, dy, dtheta) before it would overlap something.

    The first sub-step is a probe: a creep step (below) among the rods that it can reach,
    straight from the cells (bounding boxes, then separating-axis margins less than the step).
    It first tests the pose ``TRIAL_STEP_D`` along, and the rod stops where it is if that
    overlaps: a rod at rest touches its neighbours, and most moves (most attempts in a settled
    pile) push it into one of them. Most of the rest stop within the probe too. Later sub-steps
    work through candidates gathered around the pose reached, dropping those the rest of the
    path can no longer reach: first every rod less than ``STRETCH_D`` away (the rest of the path
    plus ``NEAR_D`` if the probe found no rod within its step: such a rod is likely to fly),
    then, once a rod not gathered could be near the rod or lower the cap, twice as far or as
    far as that cap (at most the rest of the path plus ``NEAR_D``), and the sub-step is looked
    at again. A moving rod mostly stops within a fraction of D (alpha 1000: three in four moves
    past the probe within 0.1 D, of a path up to L / 6), so it looks at the few rods near it
    rather than at every rod its whole path could reach; the rods not gathered are too far to
    change the cap, so the answer is the same.

    Once a sub-step is near something (the floor, a wall or a rod), its step is a creep step
    of ``CREEP_STEP_D`` whatever the other rods allow: the rest are not looked at for their
    clearance, the first rod found near goes to the front of the candidates for the next
    sub-step, and the pose one creep step on is tested against every candidate. If it
    overlaps something, the stretch is bisected (:func:`_last_free`) and the rod stops less
    than ``TRIAL_STEP_D`` short of it.

    The floor and the walls, then ``hint`` (the rod that blocked rod ``i`` last time), then
    ``hint2`` (-1 for none) are looked at first: if the pose ``TRIAL_STEP_D`` along overlaps
    one, the move is over before any cell is read. The probe would test that pose against them
    all, so the answer is the same as without the hints.

    ``bounds`` is a scratch array as long as ``candidates``. While the path is followed,
    ``bounds[k]`` holds a lower bound on the gap to rod ``candidates[k]`` plus the distance (D)
    the rod had travelled when the bound was found: the gap can shrink no faster than the rod's
    points travel, so a rod whose bound, less the distance travelled since, is still at least
    the current cap (and ``NEAR_D``) by a safe margin would leave the cap as it is, and is
    skipped. The answer is the same as without it.

    Returns
    -------
    (float, int)
        The fraction ``t`` in [0, 1] of the path travelled (the rod itself is not moved), and
        the rod that stopped it (-1 when nothing did, or the floor or a wall did).
    """
    travel = path_length(dx, dy, dtheta, box)
    if travel == 0.0:
        return 0.0, -1
    x0 = rods.x[i]
    y0 = rods.y[i]
    theta0 = rods.theta[i]
    motion = (dx, dy, abs(dtheta) * box.radius, travel)
    path = (x0, y0, theta0, dx, dy, dtheta, travel)
    # The start is the rod's stored pose (what _pose gives at t = 0); a near sub-step's creep
    # pose is the next sub-step's start.
    next_here = (x0 + 0.0 * dx, y0 + 0.0 * dy, rods.cos[i], rods.sin[i], rods.hx[i], rods.hy[i])
    fine = _pose(_fraction_at(0.0, 1, travel), x0, y0, theta0, dx, dy, dtheta, box)
    if box_clearance_extents(fine[0], fine[1], fine[4], fine[5], box.width, box.periodic) < 0.0:
        return 0.0, -1
    for h in (hint, hint2):
        if h >= 0 and _trial_overlaps(fine, x0, h, rods, box):
            return 0.0, h
    t = 0.0
    left = travel
    travelled = 0.0  # distance (D) any point of the rod may have moved so far, at most
    n_cand = -1  # nothing gathered yet
    reach = 0.0  # of the last gather (D)
    complete = 0.0  # the candidates hold every rod less than complete - travelled (D) away
    while True:
        here = next_here
        creep = min(CREEP_STEP_D, left)
        t_creep = _fraction_at(t, CREEP_STEPS, travel)
        probe = n_cand < 0
        if probe:  # a creep step: only the rods it can reach matter
            reach = creep
            n_cand = _gather_within(i, here, reach, travelled, rods, box, cells, cell_scratch, candidates, bounds)
            complete = travelled + reach
            near = True
            wanted = STRETCH_D if n_cand > 0 else travel  # a rod touching nothing is likely to fly: its whole path
        else:
            if complete - travelled < NEAR_D:  # a rod not gathered may be near: gather farther
                reach = min(max(2.0 * reach, wanted), left + NEAR_D)
                n_cand = _gather_within(i, here, reach, travelled, rods, box, cells, cell_scratch, candidates, bounds)
                complete = travelled + reach
            cap = _box_cap(here, motion, left + MARGIN_D, box)
            near = cap < 0.0
            n_cand, cap, near = _clearance_cap(here, motion, cap, near, travelled, left, n_cand, candidates, bounds,
                                               rods, box)
            if not near and complete - travelled < cap:  # a rod not gathered may lower the cap: gather, look again
                complete = travelled
                wanted = cap
                continue
        there = here
        if near:
            k_free = 0
            if probe:
                hit = _first_overlap(fine, x0, candidates, n_cand, rods, box)
                if hit != NO_OVERLAP:
                    return 0.0, hit
                k_free = 1
            there = _pose(t_creep, x0, y0, theta0, dx, dy, dtheta, box)
            hit = _first_overlap(there, here[0], candidates, n_cand, rods, box)
            if hit != NO_OVERLAP:
                return _last_free(t, k_free, hit, path, candidates, n_cand, rods, box)
        step = creep if near else cap - MARGIN_D
        if step >= left:
            return 1.0, -1
        if near:  # on the grid of trial steps from where the rod came near
            t = t_creep
            next_here = there
        else:
            t += step / travel
            next_here = _pose(t, x0, y0, theta0, dx, dy, dtheta, box)
        left -= step
        travelled += step


@no_refcount_kernel
def commit_move(i, t, dx, dy, dtheta, rods, box, cells):
    """Move rod ``i`` to the fraction ``t`` of its path and update its cell."""
    x = rods.x[i] + t * dx
    if box.periodic:
        x = x % box.width
    set_pose(i, x, rods.y[i] + t * dy, rods.theta[i] + t * dtheta, rods, box)
    move_rod(i, rods.x[i], rods.y[i], rods.hx[i], rods.hy[i], cells)


@njit(cache=True, inline="always")
def _draw(box):
    """The random numbers of a move: distance (D), direction (rad, in [-pi, 0]) and rotation (rad),
    before :func:`_scaled_move` scales them."""
    r = box.max_step * np.sqrt(np.random.random())
    direction = -np.pi * np.random.random()
    if box.max_turn > 0.0:
        dtheta = (2.0 * np.random.random() - 1.0) * box.max_turn
    else:
        dtheta = (2.0 * np.random.random() - 1.0) * box.max_step / box.radius
    return r, direction, dtheta


@njit(cache=True, inline="always")
def _scaled_move(x, y, r, direction, dtheta, box):
    """The move (dx, dy, dtheta) of a rod centred at (x, y) drawn as (r, direction, dtheta) (see
    :func:`_draw`), scaled so that no point travels more than max_step (unless the rotation is drawn
    apart, ``max_turn > 0``: the displacement is at most max_step already), snapped to the lattice."""
    dx = r * np.cos(direction)
    dy = r * np.sin(direction)
    scale = 1.0 if box.max_turn > 0.0 else min(1.0, box.max_step / path_length(dx, dy, dtheta, box))
    dx *= scale
    dy = min(dy * scale, 0.0)
    dtheta *= scale
    if box.lattice > 0.0:
        a = box.lattice
        dx = np.round((x + dx) / a) * a - x
        dy = np.floor((y + dy) / a + 1e-9) * a - y
        dy = min(dy, 0.0)
    return dx, dy, dtheta


@njit(cache=True, inline="always")
def draw_move(x, y, box):
    """A random move of a rod centred at (x, y): (dx, dy, dtheta), never upward, no point travelling > max_step."""
    r, direction, dtheta = _draw(box)
    return _scaled_move(x, y, r, direction, dtheta, box)


@njit(cache=True, inline="always")
def _cos_sin_below(direction):
    """Cosine and sine of an angle in [-pi, 0] to within 1e-9, by polynomials (no library call)."""
    a = direction + 0.5 * np.pi  # cos(direction) = sin(a), sin(direction) = -cos(a), |a| <= pi / 2
    a2 = a * a  # Taylor series to a**13 and a**14: the first term left out is below 7e-10
    sin_a = a * (1.0 - a2 / 6.0 * (1.0 - a2 / 20.0 * (1.0 - a2 / 42.0 * (1.0 - a2 / 72.0 * (
        1.0 - a2 / 110.0 * (1.0 - a2 / 156.0))))))
    cos_a = 1.0 - a2 / 2.0 * (1.0 - a2 / 12.0 * (1.0 - a2 / 30.0 * (1.0 - a2 / 56.0 * (1.0 - a2 / 90.0 * (
        1.0 - a2 / 132.0 * (1.0 - a2 / 182.0))))))
    return sin_a, -cos_a


@njit(cache=True, inline="always")
def _estimated_fine_pose(i, r, direction, dtheta, rods, box):
    """The first trial pose of the move drawn as (r, direction, dtheta) (see :func:`_draw`): the
    pose ``TRIAL_STEP_D`` along its path, estimated without a library call, every point within
    1e-12 D of the exact one (what :func:`_follow_path` works out from :func:`_scaled_move`).

    The scaling of :func:`_scaled_move` cancels out of a step of fixed length; the rotation of
    at most TRIAL_STEP_D / R is a Taylor series to its cube. Valid only without a lattice and
    for a path longer than ``2 * TRIAL_STEP_D`` (else the pose is the end of the path).
    """
    w = TRIAL_STEP_D / (r + abs(dtheta) * box.radius)
    c_dir, s_dir = _cos_sin_below(direction)
    turn = w * dtheta
    half_turn2 = 0.5 * turn * turn
    c0, s0 = rods.cos[i], rods.sin[i]
    c = c0 * (1.0 - half_turn2) - s0 * turn * (1.0 - half_turn2 / 3.0)
    s = s0 * (1.0 - half_turn2) + c0 * turn * (1.0 - half_turn2 / 3.0)
    hx, hy = half_extents_cs(c, s, box.length, box.diameter, box.shape)
    return rods.x[i] + w * r * c_dir, rods.y[i] + w * r * s_dir, c, s, hx, hy


@njit(cache=True, inline="always")
def _sign_within(value):
    """1 if ``value`` > FINE_TOLERANCE_D, -1 if below minus it, else 0 (undecided)."""
    return (value > FINE_TOLERANCE_D) - (value < -FINE_TOLERANCE_D)


@njit(cache=True, inline="always")
def _estimated_separation_sign(pose, j, rods, box):
    """The sign (see :func:`_sign_within`) of the separation of an estimated pose of a rod from rod
    ``j`` (its image nearest the pose): bounding boxes apart, then :func:`rod_separation_cs`."""
    ox = _offset_x(rods.x[j] - pose[0], box)
    oy = rods.y[j] - pose[1]
    if max(abs(ox) - pose[4] - rods.hx[j], abs(oy) - pose[5] - rods.hy[j]) > FINE_TOLERANCE_D:
        return 1
    return _sign_within(rod_separation_cs(
        0.0, 0.0, pose[2], pose[3], box.length, box.diameter,
        ox, oy, rods.cos[j], rods.sin[j], box.length, box.diameter, box.shape,
    ))


@njit(cache=True, inline="always")
def _estimated_blocker(i, r, direction, dtheta, hint, hint2, rods, box):
    """What :func:`_follow_path` finds blocking the first trial pose of the move drawn as (r,
    direction, dtheta) among the floor and walls (-1), ``hint`` and ``hint2``, decided from the
    estimated pose (:func:`_estimated_fine_pose`): that, :data:`NO_OVERLAP` when none of them
    blocks it, or :data:`UNSURE` (a separation within FINE_TOLERANCE_D of zero, far above the
    error of the estimate and of the rounding, a lattice, or a short path).

    A clearance or a separation (bounding boxes apart, or :func:`rod_separation_cs`) moves no
    more than a few times as far as the rod's points do, so one farther than FINE_TOLERANCE_D
    from zero at the estimate has the same sign at the exact pose, however rounded: the answer
    is the one :func:`_follow_path` would give.
    """
    if box.lattice > 0.0 or min(r + abs(dtheta) * box.radius, box.max_step) <= 2.0 * TRIAL_STEP_D:
        return UNSURE
    fine = _estimated_fine_pose(i, r, direction, dtheta, rods, box)
    verdict = _sign_within(box_clearance_extents(fine[0], fine[1], fine[4], fine[5], box.width, box.periodic))
    if verdict <= 0:
        return -1 if verdict < 0 else UNSURE
    for h in (hint, hint2):
        if h >= 0:
            verdict = _estimated_separation_sign(fine, h, rods, box)
            if verdict <= 0:
                return h if verdict < 0 else UNSURE
    return NO_OVERLAP


@njit(cache=True)
def attempt_move(i, dx, dy, dtheta, rods, box, cells, cell_scratch, candidates, blockers):
    """Try one move of rod ``i``; ``blockers[i]`` (the rod that stopped it last, or -1) is
    used as the hint of :func:`_follow_path` and updated.

    Returns
    -------
    (bool, float)
        Whether the rod moved at all, and the height its centre lost (D).
    """
    earlier = np.full(blockers.size, -1, dtype=np.int64)
    return _attempt_move(i, dx, dy, dtheta, rods, box, cells, cell_scratch, candidates, np.empty(candidates.size),
                         blockers, earlier, True)


@njit(cache=True, inline="always")
def _attempt_move(i, dx, dy, dtheta, rods, box, cells, cell_scratch, candidates, bounds, blockers, earlier,
                  use_hints):
    """:func:`attempt_move` with the scratch array of :func:`_follow_path`; ``earlier[i]`` is the
    rod that stopped rod ``i`` before ``blockers[i]`` did (the second hint); both are looked at
    first only if ``use_hints`` (else they are known not to block the first trial pose)."""
    hint, hint2 = (blockers[i], earlier[i]) if use_hints else (-1, -1)
    t, blocker = _follow_path(i, dx, dy, dtheta, rods, box, cells, cell_scratch, candidates, bounds, hint, hint2)
    _record_blocker(i, blocker, blockers, earlier)
    if box.lattice > 0.0 and t < 1.0:
        if box.lattice_stop == LATTICE_LAST_NODE:
            return _move_to_last_node(i, t, dx, dy, dtheta, rods, box, cells, cell_scratch, candidates)
        t = 0.0
    if t <= 0.0:
        return False, 0.0
    y_before = rods.y[i]
    commit_move(i, t, dx, dy, dtheta, rods, box, cells)
    return True, y_before - rods.y[i]


@no_refcount_kernel
def _move_to_last_node(i, t, dx, dy, dtheta, rods, box, cells, cell_scratch, candidates):
    """Move rod ``i`` (on a lattice node), stopped at fraction ``t`` of its path (dx, dy, dtheta),
    to the last node it reached: each of x and y cut back toward the start to whole lattice
    spacings, the rotation the one reached, if that pose overlaps nothing.

    Returns
    -------
    (bool, float)
        Whether the rod moved, and the height its centre lost (D), as :func:`attempt_move`.
    """
    a = box.lattice
    x0, y0 = rods.x[i], rods.y[i]
    kx = np.trunc(t * np.round(dx / a))  # whole spacings reached, toward the start
    ky = np.trunc(t * np.round(dy / a))
    turn = t * dtheta
    if kx == 0.0 and ky == 0.0 and turn == 0.0:
        return False, 0.0
    x = x0 if kx == 0.0 else (np.round(x0 / a) + kx) * a
    y = y0 if ky == 0.0 else (np.round(y0 / a) + ky) * a
    c = np.cos(rods.theta[i] + turn)
    s = np.sin(rods.theta[i] + turn)
    hx, hy = half_extents_cs(c, s, box.length, box.diameter, box.shape)
    n_cand = gather_candidates(i, x, y, hx, hy, rods, box, cells, cell_scratch, candidates)
    if _first_overlap((x, y, c, s, hx, hy), x, candidates, n_cand, rods, box) != NO_OVERLAP:
        return False, 0.0
    commit_move(i, 1.0, x - x0, y - y0, turn, rods, box, cells)
    return True, y0 - rods.y[i]


@njit(cache=True, inline="always")
def _record_blocker(i, blocker, blockers, earlier):
    """Rod ``i`` was stopped by ``blocker``: the hints of its next move (see :func:`_attempt_move`)."""
    last = blockers[i]
    blockers[i] = blocker
    if last >= 0 and last != blocker:
        earlier[i] = last


@njit(cache=True)
def settle(active, rods, box, cells, window, energy_tol, max_attempts, seed):
    """Move randomly chosen ``active`` rods until the potential energy stops falling.

    Parameters
    ----------
    active : ndarray of int
        The rods that may be picked.
    rods, box, cells : Rods, Box, Cells
        The pile; changed in place.
    window : int
        Attempted moves over which the energy drop is measured.
    energy_tol : float
        Stop once the sum of centre heights fell by less than this (D) over ``window`` moves.
    max_attempts : int
        Stop after this many attempted moves whatever the energy does.
    seed : int
        Seed of numba's random generator.

    Returns
    -------
    (int, int, float, bool)
        Attempted moves, accepted moves (the rod moved at all), total drop of the sum of centre
        heights (D), and whether the energy window (rather than ``max_attempts``) stopped it.
    """
    np.random.seed(seed)
    n = rods.x.size
    cell_scratch = np.empty(cells.counts.size, dtype=np.int64)
    candidates = np.empty(n, dtype=np.int64)
    blockers = np.full(n, -1, dtype=np.int64)
    history = np.empty(window)
    bounds = np.empty(n)
    earlier = np.full(n, -1, dtype=np.int64)
    return _settle_moves(active, rods, box, cells, window, energy_tol, max_attempts, cell_scratch, candidates, bounds,
                         blockers, earlier, history)


@no_refcount_kernel
def _settle_moves(active, rods, box, cells, window, energy_tol, max_attempts, cell_scratch, candidates, bounds, blockers,
                  earlier, history):
    """The move loop of :func:`settle`, given its scratch arrays (numba's generator already seeded)."""
    n_active = active.size
    drop_total = 0.0
    accepted = 0
    attempted = 0
    slot = 0  # attempted % window
    while attempted < max_attempts:
        if attempted >= window and drop_total - history[slot] < energy_tol:
            return attempted, accepted, drop_total, True
        history[slot] = drop_total
        slot = slot + 1 if slot + 1 < window else 0
        i = active[np.random.randint(n_active)]
        if box.floor == FLOOR_STICKY and rods.y[i] - rods.hy[i] < NEAR_D:  # stuck where it landed
            attempted += 1
            continue
        r, direction, dtheta = _draw(box)
        blocker = _estimated_blocker(i, r, direction, dtheta, blockers[i], earlier[i], rods, box)
        if blocker == UNSURE or blocker == NO_OVERLAP:
            dx, dy, dtheta = _scaled_move(rods.x[i], rods.y[i], r, direction, dtheta, box)
            moved, drop = _attempt_move(i, dx, dy, dtheta, rods, box, cells, cell_scratch, candidates, bounds,
                                        blockers, earlier, blocker == UNSURE)
        else:  # the move stops where it starts
            _record_blocker(i, blocker, blockers, earlier)
            moved, drop = False, 0.0
        accepted += moved
        drop_total += drop
        attempted += 1
    return attempted, accepted, drop_total, False


@njit(cache=True)
def place_rods(first, count, zone, min_gap, max_tries, directors, domain, rods, box, cells, seed):
    """Place rods ``first .. first + count - 1`` at random, overlapping nothing.

    Centres are drawn uniformly in the pour zone ``zone`` = (x_low, x_high, y_low, y_high), and
    angles uniformly, or (``directors`` not empty) within ``+-domain[1]`` (rad) of the director
    ``directors[row, col]`` of the square domain of side ``domain[0]`` (D) counted from the
    zone's lower left corner that holds the centre. A draw is kept when it clears the floor, the
    walls and every rod already in the cell list by at least ``min_gap``, and then joins the list.

    Returns
    -------
    int
        How many rods were placed (fewer than ``count`` when ``max_tries`` draws in a row failed).
    """
    np.random.seed(seed)
    cell_scratch = np.empty(cells.counts.size, dtype=np.int64)
    candidates = np.empty(rods.x.size, dtype=np.int64)
    return _place_rods(first, count, zone, min_gap, max_tries, directors, domain, rods, box, cells, cell_scratch,
                       candidates)


@njit(cache=True, inline="always")
def _initial_angle(x, y, zone, directors, domain):
    """The angle of a rod placed at (x, y) (see :func:`place_rods`), one random draw."""
    if directors.shape[0] == 0:
        return np.pi * np.random.random() - 0.5 * np.pi
    row = min(int((y - zone[2]) / domain[0]), directors.shape[0] - 1)
    col = min(int((x - zone[0]) / domain[0]), directors.shape[1] - 1)
    return directors[row, col] + domain[1] * (2.0 * np.random.random() - 1.0)


@no_refcount_kernel
def _place_rods(first, count, zone, min_gap, max_tries, directors, domain, rods, box, cells, cell_scratch, candidates):
    """The placement loop of :func:`place_rods`, given its scratch arrays (numba's generator already seeded)."""
    x_low, x_high, y_low, y_high = zone
    for i in range(first, first + count):
        placed = False
        for _ in range(max_tries):
            x = x_low + (x_high - x_low) * np.random.random()
            y = y_low + (y_high - y_low) * np.random.random()
            theta = _initial_angle(x, y, zone, directors, domain)
            if box.lattice > 0.0:
                x = np.round(x / box.lattice) * box.lattice
                y = np.round(y / box.lattice) * box.lattice
                if box.periodic:
                    x = x % box.width
            c = np.cos(theta)
            s = np.sin(theta)
            hx, hy = half_extents_cs(c, s, box.length, box.diameter, box.shape)
            if box_clearance_extents(x, y, hx, hy, box.width, box.periodic) < min_gap:
                continue
            n_cand = gather_candidates(i, x, y, hx + min_gap, hy + min_gap, rods, box, cells, cell_scratch, candidates)
            clear = True
            for k in range(n_cand):
                j = candidates[k]
                gap = rod_gap_cs(
                    0.0, 0.0, c, s, box.length, box.diameter,
                    _offset_x(rods.x[j] - x, box), rods.y[j] - y, rods.cos[j], rods.sin[j],
                    box.length, box.diameter, box.shape,
                )
                if gap < min_gap:
                    clear = False
                    break
            if clear:
                set_pose(i, x, y, theta, rods, box)
                move_rod(i, x, y, hx, hy, cells)
                placed = True
                break
        if not placed:
            return i - first
    return count
