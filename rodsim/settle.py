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
  jumped over, however long the rod and the move. Near contact (clearance below
  ``NEAR_D``) the rod advances by ``TRIAL_STEP_D`` and that pose is tested exactly against the
  near rods; if it overlaps, the move ends at the last pose (the rod is left where it
  overlapped nothing). A rod touching another can therefore still slide or roll off it; the
  price is that a path may graze a corner by less than ``TRIAL_STEP_D`` on its way. Every
  resting pose is exactly overlap-free, and rods come to rest less than ``NEAR_D`` apart.
* **Lattice (optional).** With ``lattice > 0`` the drawn end point is snapped to the lattice
  node at or below it, and a move that cannot reach it is not made at all (rotation stays free).
* **Settling.** Moves go on until the potential energy (sum of centre heights) has dropped by
  less than ``energy_tol`` over the last ``window`` attempted moves, or ``max_attempts`` is hit.
* **Reproducible.** The kernels seed numba's generator themselves, so a seed gives the same
  moves bit for bit.

Units are D; angles are radians. Rods are described by :data:`Rods`, the box by :data:`Box`.
"""

from collections import namedtuple

import numpy as np
from numba import njit

from rodsim.cells import block_cells, cell_of, insert_rod, move_rod
from rodsim.geometry import box_clearance_extents, half_extents_cs, rod_gap_cs, rods_overlap_cs

TRIAL_STEP_D = 1e-3
MARGIN_D = 0.5 * TRIAL_STEP_D
NEAR_D = TRIAL_STEP_D + MARGIN_D

Rods = namedtuple("Rods", "x y theta cos sin hx hy")
Rods.__doc__ = "Per-rod arrays: centre (D), angle (rad), its cosine and sine, bounding-box half extents (D)."

Box = namedtuple("Box", "length diameter shape width periodic radius lattice max_step")
Box.__doc__ = """The pile's fixed parameters: rod length and diameter (D), shape code, box width (D),
periodic sides, bounding radius of a rod (D), lattice spacing (D, 0 for none), longest move (D)."""


@njit(cache=True)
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


@njit(cache=True)
def _offset_x(dx, box):
    """Horizontal offset between two centres, through the nearest periodic image if periodic."""
    if box.periodic:
        return dx - box.width * np.floor(dx / box.width + 0.5)
    return dx


@njit(cache=True)
def gather_candidates(i, x, y, reach, rods, box, cells, block, out):
    """Rods other than ``i`` whose centres lie within ``reach`` of (x, y); return how many.

    Looks in the 3 x 3 block of cells around (x, y), so ``reach`` must not exceed the cell width.
    """
    n_block = block_cells(cell_of(x, y, cells), cells, box.periodic, block)
    count = 0
    reach2 = reach * reach
    for b in range(n_block):
        cell = block[b]
        for k in range(cells.counts[cell]):
            j = cells.members[cell, k]
            if j == i:
                continue
            dx = _offset_x(rods.x[j] - x, box)
            dy = rods.y[j] - y
            if dx * dx + dy * dy < reach2:
                out[count] = j
                count += 1
    return count


@njit(cache=True)
def overlaps_anything(x, y, c, s, hx, hy, rods, box, candidates, n_candidates):
    """True when a rod at this pose overlaps the floor, a wall or one of the candidates."""
    if box_clearance_extents(x, y, hx, hy, box.width, box.periodic) < 0.0:
        return True
    for k in range(n_candidates):
        j = candidates[k]
        dx = _offset_x(rods.x[j] - x, box)
        if rods_overlap_cs(
            0.0, 0.0, c, s, box.length, box.diameter,
            dx, rods.y[j] - y, rods.cos[j], rods.sin[j], box.length, box.diameter, box.shape,
        ):
            return True
    return False


@njit(cache=True)
def path_length(dx, dy, dtheta, box):
    """Longest distance any point of a rod travels on the path (dx, dy, dtheta), at most."""
    return np.hypot(dx, dy) + abs(dtheta) * box.radius


@njit(cache=True)
def follow_path(i, dx, dy, dtheta, rods, box, cells, block, candidates):
    """How far rod ``i`` gets along the path (dx, dy, dtheta) before it would overlap something.

    Returns
    -------
    float
        The fraction ``t`` in [0, 1] of the path travelled; the rod itself is not moved.
    """
    travel = path_length(dx, dy, dtheta, box)
    if travel == 0.0:
        return 0.0
    x0 = rods.x[i]
    y0 = rods.y[i]
    theta0 = rods.theta[i]
    n_cand = gather_candidates(i, x0, y0, 2.0 * box.radius + travel + 2.0 * NEAR_D, rods, box, cells, block, candidates)
    two_r = 2.0 * box.radius
    t = 0.0
    left = travel
    first = True
    while True:
        xt = x0 + t * dx
        yt = y0 + t * dy
        ct = np.cos(theta0 + t * dtheta)
        st = np.sin(theta0 + t * dtheta)
        hxt, hyt = half_extents_cs(ct, st, box.length, box.diameter, box.shape)
        trial = min(TRIAL_STEP_D, left)
        t_trial = min(t + trial / travel, 1.0)
        xs = x0 + t_trial * dx
        ys = y0 + t_trial * dy
        cs = np.cos(theta0 + t_trial * dtheta)
        ss = np.sin(theta0 + t_trial * dtheta)
        # The first sub-step only looks close by: a rod jammed in the pile is found out cheaply.
        cap = NEAR_D + 2.0 * TRIAL_STEP_D if first else left + MARGIN_D
        near = False
        wall = box_clearance_extents(xt, yt, hxt, hyt, box.width, box.periodic)
        if wall < NEAR_D:
            hxs, hys = half_extents_cs(cs, ss, box.length, box.diameter, box.shape)
            if box_clearance_extents(xs, ys, hxs, hys, box.width, box.periodic) < 0.0:
                return t
            near = True
        else:
            cap = min(cap, wall)
        for k in range(n_cand):
            j = candidates[k]
            ox = _offset_x(rods.x[j] - xt, box)
            oy = rods.y[j] - yt
            limit = two_r + cap
            if ox * ox + oy * oy >= limit * limit:
                continue
            if abs(ox) - hxt - rods.hx[j] >= cap or abs(oy) - hyt - rods.hy[j] >= cap:
                continue
            gap = rod_gap_cs(
                0.0, 0.0, ct, st, box.length, box.diameter,
                ox, oy, rods.cos[j], rods.sin[j], box.length, box.diameter, box.shape,
            )
            if gap < NEAR_D:
                if rods_overlap_cs(
                    xs, ys, cs, ss, box.length, box.diameter,
                    xt + ox, rods.y[j], rods.cos[j], rods.sin[j], box.length, box.diameter, box.shape,
                ):
                    return t
                near = True
            elif gap < cap:
                cap = gap
        step = trial if near else cap - MARGIN_D
        if step >= left:
            return 1.0
        t += step / travel
        left -= step
        first = False


@njit(cache=True)
def commit_move(i, t, dx, dy, dtheta, rods, box, cells):
    """Move rod ``i`` to the fraction ``t`` of its path and update its cell."""
    x = rods.x[i] + t * dx
    if box.periodic:
        x = x % box.width
    set_pose(i, x, rods.y[i] + t * dy, rods.theta[i] + t * dtheta, rods, box)
    move_rod(i, rods.x[i], rods.y[i], cells)


@njit(cache=True)
def draw_move(i, rods, box):
    """A random move of rod ``i``: (dx, dy, dtheta), never upward, no point travelling > max_step."""
    r = box.max_step * np.sqrt(np.random.random())
    direction = -np.pi * np.random.random()
    dx = r * np.cos(direction)
    dy = r * np.sin(direction)
    dtheta = (2.0 * np.random.random() - 1.0) * box.max_step / box.radius
    scale = min(1.0, box.max_step / path_length(dx, dy, dtheta, box))
    dx *= scale
    dy = min(dy * scale, 0.0)
    dtheta *= scale
    if box.lattice > 0.0:
        a = box.lattice
        dx = np.round((rods.x[i] + dx) / a) * a - rods.x[i]
        dy = np.floor((rods.y[i] + dy) / a + 1e-9) * a - rods.y[i]
        dy = min(dy, 0.0)
    return dx, dy, dtheta


@njit(cache=True)
def attempt_move(i, dx, dy, dtheta, rods, box, cells, block, candidates):
    """Try one move of rod ``i``.

    Returns
    -------
    (bool, float)
        Whether the rod moved at all, and the height its centre lost (D).
    """
    t = follow_path(i, dx, dy, dtheta, rods, box, cells, block, candidates)
    if box.lattice > 0.0 and t < 1.0:
        t = 0.0
    if t <= 0.0:
        return False, 0.0
    y_before = rods.y[i]
    commit_move(i, t, dx, dy, dtheta, rods, box, cells)
    return True, y_before - rods.y[i]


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
    n_active = active.size
    n = rods.x.size
    block = np.empty(9, dtype=np.int64)
    candidates = np.empty(n, dtype=np.int64)
    history = np.empty(window)
    drop_total = 0.0
    accepted = 0
    attempted = 0
    while attempted < max_attempts:
        slot = attempted % window
        if attempted >= window and drop_total - history[slot] < energy_tol:
            return attempted, accepted, drop_total, True
        history[slot] = drop_total
        i = active[np.random.randint(n_active)]
        dx, dy, dtheta = draw_move(i, rods, box)
        moved, drop = attempt_move(i, dx, dy, dtheta, rods, box, cells, block, candidates)
        accepted += moved
        drop_total += drop
        attempted += 1
    return attempted, accepted, drop_total, False


@njit(cache=True)
def place_rods(first, count, y_low, y_high, min_gap, max_tries, rods, box, cells, seed):
    """Place rods ``first .. first + count - 1`` at random, overlapping nothing.

    Centres are drawn uniformly in x across the box and in y between ``y_low`` and ``y_high``,
    angles uniformly; a draw is kept when it clears the floor, the walls and every rod already
    in the cell list by at least ``min_gap``, and then joins the list.

    Returns
    -------
    int
        How many rods were placed (fewer than ``count`` when ``max_tries`` draws in a row failed).
    """
    np.random.seed(seed)
    block = np.empty(9, dtype=np.int64)
    candidates = np.empty(rods.x.size, dtype=np.int64)
    for i in range(first, first + count):
        placed = False
        for _ in range(max_tries):
            x = box.width * np.random.random()
            y = y_low + (y_high - y_low) * np.random.random()
            theta = np.pi * np.random.random() - 0.5 * np.pi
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
            n_cand = gather_candidates(i, x, y, 2.0 * box.radius + min_gap, rods, box, cells, block, candidates)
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
                insert_rod(i, cell_of(x, y, cells), cells)
                placed = True
                break
        if not placed:
            return i - first
    return count
