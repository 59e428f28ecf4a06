"""Build a rod pile by pouring groups of rods and letting each settle (the paper's method).

The public API is :func:`build_pile` (returns a :class:`Pile`) and :func:`write_pile`. Every
choice of how the pile is made is a knob of :class:`rodsim.protocol.Protocol`, a keyword of
``build_pile``; ``protocol`` names a preset (see ``docs/protocols.md``). The defaults (preset
``project``) are described here.

Pouring. Each group of rods (``group_rods_per_l`` = 5 per L of box width) is placed at random
positions and orientations, overlapping nothing, in a pour zone across the box (or above a
funnel) that starts above the highest point of the pile; the zone is tall enough that the group
covers at most ``pour_cover`` = a tenth of its area (and at most ``pour_rods_per_l2`` = 2 rods per
L^2). The group then settles under the Monte-Carlo moves of :mod:`rodsim.settle`.

Which rods move (``mobile`` = surface). The new group and every rod of the pile whose top lies
above ``(lowest column top) - mobile_depth_l L``. Rods deeper than that settled under the same
criterion while they were near the surface, and rods poured above them can only block them
further (no move ever raises a centre), so they are left alone.

When a group has settled. The default energy window is ``window_per_rod`` = 10 attempted moves
per rod that can move: the paper's 5000 moves for piles of about 500 moving rods, "each
particle unable to move for, on average, 10 attempted moves". A group has settled when the sum
of the centre heights of the moving rods has dropped by less than ``energy_tol`` (D per moving
rod) over the last window, or after ``max_windows`` windows (recorded per group).

When the pile is done. When the pile is at least ``height_d`` high across the box (the lowest
of the column tops, columns one rod length wide, reaches it), or when ``n_rods`` rods have been
poured (the last group is cut short to fit).
"""

import time
from dataclasses import dataclass

import numpy as np
import pandas as pd
from numba import njit

from rodsim import __version__
from rodsim.cells import make_cells
from rodsim.errors import InputError
from rodsim.files import write_json
from rodsim.geometry import bounding_radius, shape_code
from rodsim.protocol import resolve_protocol
from rodsim.rodtable import normalize_angle_deg, write_rod_table
from rodsim.settle import (
    FLOOR_FLAT,
    FLOOR_STICKY,
    LATTICE_DROP,
    LATTICE_LAST_NODE,
    NEAR_D,
    Box,
    Rods,
    place_rods,
    set_pose,
    settle,
)

FLOOR_CODES = {"flat": FLOOR_FLAT, "sticky": FLOOR_STICKY}
LATTICE_STOP_CODES = {"drop": LATTICE_DROP, "last_node": LATTICE_LAST_NODE}
PLACEMENT_GAP_D = NEAR_D
PLACEMENT_TRIES = 10_000


@dataclass
class Pile:
    """A finished pile.

    Attributes
    ----------
    table : pandas.DataFrame
        The rod table: ``x``, ``y`` (centre, D; walls at x = 0 and ``box_width``, floor y = 0),
        ``angle_deg`` in (-90, 90], ``length``, ``diameter`` (D).
    meta : dict
        Exactly what ``pile.json`` holds: every parameter, the seed, ``box_width`` (D), move
        counts, wall time, per-group settling figures and the package version.
    """

    table: pd.DataFrame
    meta: dict


def _positive(name, value, allow_none=True):
    if value is None and allow_none:
        return None
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected a number, got {value!r}") from None
    if not np.isfinite(number) or number <= 0:
        raise InputError(f"{name}: must be a positive number, got {value!r}")
    return number


def _positive_int(name, value):
    if value is None:
        return None
    if isinstance(value, bool) or not float(value).is_integer() or value < 1:
        raise InputError(f"{name}: must be a positive whole number, got {value!r}")
    return int(value)


def _box(length, diameter, code, width, periodic, lattice, max_step, knobs):
    """The kernels' :data:`Box` of a pile with the protocol ``knobs`` (a dict of them)."""
    return Box(length, diameter, code, float(width), bool(periodic), bounding_radius(length, diameter, code),
               float(lattice), float(max_step), float(np.deg2rad(knobs["max_turn_deg"])), FLOOR_CODES[knobs["floor"]],
               LATTICE_STOP_CODES[knobs["lattice_stop"]])


def _cell_width(box):
    """Cell width of the cell list: L + D, or more if two rods can touch from farther apart."""
    return max(box.length + box.diameter, 2 * box.radius) + 4 * NEAR_D


def _rod_area(box):
    """A lower bound on the area of one rod, either shape (for the cell capacity)."""
    return box.length * box.diameter * np.pi / 4


def pile_state(table, meta):
    """The simulator's state of a pile, to go on moving its rods (benchmarks and tests use it).

    Parameters
    ----------
    table : pandas.DataFrame
        A rod table of equal rods (``length``, ``diameter`` taken from its first row).
    meta : dict
        The pile's parameters as in ``Pile.meta``: ``shape``, ``box_width``, ``periodic``,
        ``max_step_d``, ``lattice_d`` and the ``knobs`` of the moves (project's when absent) are used.

    Returns
    -------
    (Rods, Box, Cells)
    """
    length, diameter = float(table.length.iloc[0]), float(table.diameter.iloc[0])
    knobs = resolve_protocol(**{k: v for k, v in meta.get("knobs", {}).items()
                                if k in ("max_turn_deg", "floor", "lattice_stop")})[1].as_dict()
    box = _box(length, diameter, shape_code(meta["shape"]), meta["box_width"], meta["periodic"],
               meta["lattice_d"] or 0.0, meta["max_step_d"], knobs)
    n = len(table)
    rods = Rods(*[np.zeros(n) for _ in Rods._fields])
    for i, (x, y, angle_deg) in enumerate(zip(table.x, table.y, table.angle_deg)):
        set_pose(i, x, y, np.deg2rad(angle_deg), rods, box)
    cells = make_cells(rods.x, rods.y, rods.hx, rods.hy, n, box.width, rods.y.max() + box.radius, _cell_width(box),
                       box.radius, _rod_area(box))
    return rods, box, cells


def pour_zone(pile_top, count, box, knobs):
    """The zone (x_low, x_high, y_low, y_high; D) where ``count`` rods are poured above a pile
    ``pile_top`` high, with the protocol ``knobs`` (a dict of them).

    Across the box or the funnel (``pour_zone``), from a bounding radius (and the placement gap)
    above the pile, tall enough that the group covers at most ``pour_cover`` of it and holds at
    most ``pour_rods_per_l2`` rods per L^2, never less than one rod's bounding diameter tall.
    """
    x_low, x_high = _pour_span(knobs, box.width, box.length)
    density = min(knobs["pour_cover"] / (box.length * box.diameter), knobs["pour_rods_per_l2"] / box.length**2)
    y_low = pile_top + box.radius + PLACEMENT_GAP_D
    return x_low, x_high, y_low, y_low + max(count / (density * (x_high - x_low)), 2 * box.radius)


@njit(cache=True)
def _column_tops(rods, n, box, column_width):
    """Highest point of the first ``n`` rods over each column of the box (0 where a column is empty).

    Within a column, a rod reaches at most its upper edge line (centre height + slope times the
    distance along x + half its thickness measured vertically) at the column's higher side, and
    never above the top of its bounding box.
    """
    n_columns = max(1, int(np.ceil(box.width / column_width)))
    tops = np.zeros(n_columns)
    for i in range(n):
        x, y, c = rods.x[i], rods.y[i], rods.cos[i]
        left, right = x - rods.hx[i], x + rods.hx[i]
        abs_c = max(abs(c), 1e-12)
        slope = rods.sin[i] / (-abs_c if c < 0 else abs_c)
        for column in range(int(np.floor(left / column_width)), int(np.floor(right / column_width)) + 1):
            lo = max(column * column_width, left)
            hi = min((column + 1) * column_width, right)
            high_x = hi if slope > 0 else lo
            edge = y + slope * (high_x - x) + 0.5 * box.diameter / abs_c
            top = min(y + rods.hy[i], edge)
            k = column % n_columns if box.periodic else min(max(column, 0), n_columns - 1)
            tops[k] = max(tops[k], top)
    return tops


def _grow(rods, size):
    """Rod arrays with room for ``size`` rods (values copied)."""
    grown = []
    for values in rods:
        bigger = np.zeros(size)
        bigger[: values.size] = values
        grown.append(bigger)
    return Rods(*grown)


def _group_seeds(seed, group):
    """Two 32-bit seeds (placement, settling) for one group, derived from the pile's seed."""
    placement, settling = np.random.SeedSequence([seed, group]).generate_state(2)
    return int(placement), int(settling)


def build_pile(alpha, seed=0, *, shape="rectangle", width_d=None, height_d=None, n_rods=None, periodic=False,
               protocol=None, progress=False, **knobs):
    """Pour and settle a pile of rods of aspect ratio ``alpha`` (diameter 1, length ``alpha``).

    Parameters
    ----------
    alpha : float
        Aspect ratio L/D, at least 1.
    seed : int
        Random seed; the same parameters and seed give the same pile bit for bit.
    shape : {"rectangle", "spherocylinder"}
        Rod shape.
    width_d : float, optional
        Box width in D (default 10 L).
    height_d : float, optional
        Stop once the pile is this high across the box (default 7 L when ``n_rods`` is not given).
    n_rods : int, optional
        Stop after pouring this many rods.
    periodic : bool
        Periodic side boundaries instead of walls.
    protocol : str or rodsim.protocol.Protocol, optional
        The preset of the knobs: ``"project"`` (default), ``"paper"`` or ``"experiment"``.
    progress : bool
        Show a tqdm progress bar.
    **knobs
        Protocol knobs (:class:`rodsim.protocol.Protocol`: ``pour_cover``, ``group_size``,
        ``pour_zone``, ``initial_angles``, ``mobile``, ``window``, ``energy_tol``, ``lattice_d``,
        ``lattice_stop``, ``max_step_d``, ``max_turn_deg``, ``floor`` ...); a value given here
        overrides the preset's, None leaves it.

    Returns
    -------
    Pile

    Raises
    ------
    InputError
        A nonsense parameter (the message names it).

    Examples
    --------
    >>> pile = build_pile(8, seed=1, n_rods=40)
    >>> len(pile.table), pile.meta["box_width"]
    (40, 80.0)
    >>> list(pile.table.columns)
    ['x', 'y', 'angle_deg', 'length', 'diameter']
    """
    started = time.perf_counter()
    alpha = _positive("alpha", alpha, allow_none=False)
    if alpha < 1:
        raise InputError(f"alpha: the aspect ratio must be at least 1, got {alpha:g}")
    code = shape_code(shape)
    protocol_name, resolved = resolve_protocol(protocol, **knobs)
    knobs = resolved.as_dict()
    length, diameter = alpha, 1.0
    width = _positive("width_d", width_d) or 10.0 * length
    if n_rods is None:
        height = _positive("height_d", height_d) or 7.0 * length
    else:
        height = _positive("height_d", height_d)
    n_rods = _positive_int("n_rods", n_rods)
    max_step = knobs["max_step_d"] or length / 6.0
    group_size = knobs["group_size"] or max(1, int(round(knobs["group_rods_per_l"] * width / length)))
    lattice = knobs["lattice_d"]
    if lattice > max_step:
        raise InputError(f"lattice_d: a lattice of {lattice:g} D is coarser than the longest move ({max_step:g} D)")
    if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or seed < 0:
        raise InputError(f"seed: must be a whole number >= 0, got {seed!r}")

    box = _box(length, diameter, code, width, periodic, lattice, max_step, knobs)
    radius = box.radius
    cell_width = _cell_width(box)
    if width <= length and not periodic:
        raise InputError(f"width_d: a box {width:g} D wide is too narrow for one rod {length:g} D long lying flat")
    if periodic and width < 3 * cell_width:
        raise InputError(f"width_d: a periodic box must be at least {3 * cell_width:.4g} D wide (3 cells), got {width:g}")
    rod_area = _rod_area(box)

    rods = _grow(Rods(*[np.zeros(0)] * 7), n_rods or 4 * group_size)
    n_placed = 0
    groups = []
    group_starts = []
    attempted_total = accepted_total = 0
    surface = 0.0
    stopped_because = "n_rods"
    bar = _progress_bar(progress, n_rods, height)
    while True:
        count = group_size if n_rods is None else min(group_size, n_rods - n_placed)
        if count <= 0:
            break
        if n_placed + count > rods.x.size:
            rods = _grow(rods, 2 * (n_placed + count))
        pile_top = float((rods.y[:n_placed] + rods.hy[:n_placed]).max(initial=0.0))
        zone = pour_zone(pile_top, count, box, knobs)
        y_high = zone[3]
        cells = make_cells(rods.x, rods.y, rods.hx, rods.hy, n_placed, width, y_high, cell_width, radius, rod_area)
        place_seed, settle_seed = _group_seeds(seed, len(groups))
        directors, domain = _directors(knobs, zone, length, place_seed)
        placed = place_rods(n_placed, count, zone, PLACEMENT_GAP_D, PLACEMENT_TRIES, directors, domain, rods, box,
                            cells, place_seed)
        if placed < count:
            raise RuntimeError(f"could not place group {len(groups)}: only {placed} of {count} rods fitted the pour "
                               f"zone (pour_cover {knobs['pour_cover']:g}, pour_rods_per_l2 {knobs['pour_rods_per_l2']:g})")
        tops_before = _column_tops(rods, n_placed, box, length) if n_placed else np.zeros(1)
        group_starts.append(n_placed)
        n_placed += count
        active = _mobile_rods(knobs, rods, n_placed, tops_before, group_starts, box)
        group_window = knobs["window"] or knobs["window_per_rod"] * active.size
        if knobs["energy_tol_unit"] == "d":
            tolerance = knobs["energy_tol"] * active.size
        else:
            tolerance = knobs["energy_tol"] * length * active.size
        attempted, accepted, drop, by_window = settle(
            active, rods, box, cells, group_window, tolerance, knobs["max_windows"] * group_window, settle_seed
        )
        attempted_total += attempted
        accepted_total += accepted
        surface = float(_column_tops(rods, n_placed, box, length).min())
        groups.append(
            {
                "group": len(groups),
                "rods_poured": count,
                "pour_zone_d": [float(v) for v in zone],
                "moving_rods": int(active.size),
                "window": int(group_window),
                "attempted_moves": int(attempted),
                "accepted_moves": int(accepted),
                "energy_drop_d": float(drop),
                "settled_by": "energy_window" if by_window else "max_attempts",
                "surface_min_d": surface,
            }
        )
        bar.update(count)
        if n_rods is None:
            bar.set_postfix_str(f"surface {surface:.0f} of {height:.0f} D")
        if height is not None and surface >= height:
            stopped_because = "height"
            break
    bar.close()

    table = pd.DataFrame(
        {
            "x": rods.x[:n_placed],
            "y": rods.y[:n_placed],
            "angle_deg": normalize_angle_deg(np.rad2deg(rods.theta[:n_placed])),
            "length": length,
            "diameter": diameter,
        }
    )
    meta = {
        "alpha": alpha,
        "seed": int(seed),
        "shape": shape,
        "width_d": width,
        "height_d": height,
        "n_rods": n_rods,
        "max_step_d": max_step,
        "window": knobs["window"] or None,
        "window_per_moving_rod": None if knobs["window"] else knobs["window_per_rod"],
        "energy_tol": knobs["energy_tol"],
        "group_size": group_size,
        "lattice_d": lattice or None,
        "periodic": bool(periodic),
        "protocol": protocol_name,
        "knobs": knobs,
        "box_width": width,
        "rod_length": length,
        "rod_diameter": diameter,
        "rods": n_placed,
        "stopped_because": stopped_because,
        "surface_min_d": surface,
        "attempted_moves": int(attempted_total),
        "accepted_moves": int(accepted_total),
        "wall_time_s": time.perf_counter() - started,
        "groups": groups,
        "version": __version__,
    }
    return Pile(table=table, meta=meta)


def _pour_span(knobs, width, length):
    """The range of x (D) where poured rods' centres are drawn: the box, or the part of the funnel within it."""
    if knobs["pour_zone"] == "box":
        return 0.0, width
    centre, half = knobs["funnel_x_frac"] * width, 0.5 * knobs["funnel_width_l"] * length
    return max(0.0, centre - half), min(width, centre + half)


def _directors(knobs, zone, length, seed):
    """The initial angles' domains of a pour zone for :func:`rodsim.settle.place_rods`: a
    (rows, columns) array of directors (rad, uniform; empty for uniform angles) and (side D,
    spread rad)."""
    if knobs["initial_angles"] == "uniform":
        return np.zeros((0, 0)), (1.0, 0.0)
    side = knobs["domain_l"] * length
    shape = (max(1, int(np.ceil((zone[3] - zone[2]) / side))), max(1, int(np.ceil((zone[1] - zone[0]) / side))))
    directors = np.random.default_rng(seed).uniform(-0.5 * np.pi, 0.5 * np.pi, shape)
    return directors, (side, float(np.deg2rad(knobs["domain_spread_deg"])))


def _mobile_rods(knobs, rods, n_placed, tops_before, group_starts, box):
    """Indices of the rods that may move while the newest group settles (see the ``mobile`` knob).

    ``tops_before`` are the column tops (columns L wide) of the pile before the group was poured,
    ``group_starts`` the index of each group's first rod.
    """
    rule = knobs["mobile"]
    if rule == "all":
        return np.arange(n_placed, dtype=np.int64)
    if rule == "groups":
        first = group_starts[max(0, len(group_starts) - knobs["mobile_groups"])]
        return np.arange(first, n_placed, dtype=np.int64)
    top = rods.y[:n_placed] + rods.hy[:n_placed]
    depth = knobs["mobile_depth_l"] * box.length
    if rule == "surface":
        return np.flatnonzero(top >= tops_before.min() - depth).astype(np.int64)
    column = np.floor(rods.x[:n_placed] / box.length).astype(np.int64)
    column = column % tops_before.size if box.periodic else np.clip(column, 0, tops_before.size - 1)
    return np.flatnonzero(top >= tops_before[column] - depth).astype(np.int64)


def _progress_bar(enabled, n_rods, height):
    from tqdm import tqdm

    if n_rods:
        return tqdm(total=n_rods, unit="rod", desc="pouring", disable=not enabled)
    return tqdm(unit="rod", desc=f"pouring to {height:.0f} D", disable=not enabled)


def write_pile(pile, csv_path):
    """Write the pile's rod table to ``csv_path`` and its meta to the JSON beside it, atomically."""
    from pathlib import Path

    csv_path = Path(csv_path)
    write_rod_table(pile.table, csv_path)
    write_json(csv_path.with_suffix(".json"), pile.meta)
