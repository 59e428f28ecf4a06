"""Build a rod pile with a frictional rigid-body engine (pymunk): rods poured in groups fall and rest.

The public API is :func:`build_rigid_pile` (returns a :class:`rodsim.pile.Pile`, written by
:func:`rodsim.pile.write_pile`), :func:`overlap_depths_d` and :func:`bundle_sizes`.

Pouring. As :func:`rodsim.pile.build_pile` pours: each group (same default size) is placed,
overlapping nothing, in the same pour zone above the highest point of the pile, between walls at
x = 0 and ``width_d`` over a floor at y = 0. ``initial_angles="uniform"`` uses the Monte Carlo's
own placement (uniform centres and angles); ``"aligned"`` places the group as domains of up to
``domain_rods`` parallel rods side by side (each domain at a uniform angle), as the paper's
experiment prepared its plates, so that the pile holds aligned bundles of touching rods.

Physics. Units are D and the time ``sqrt(D / g)`` (gravity 1). Rods have unit density;
rectangles are pymunk polygons, spherocylinders two-vertex pymunk polygons of radius D/2 (the
same shape as a segment of that radius, but collided as polygons: segment-segment contacts of
near-parallel rods let them sink into each other by up to 0.8 D and never rest). Chipmunk
multiplies the friction (and elasticity) of two touching shapes, so every shape, the walls and
floor among them, gets the square root of ``friction`` (and of ``restitution``): any two touch
with exactly those coefficients.

Which rods move. As in the Monte Carlo, rods whose top lies deeper than ``ACTIVE_DEPTH_L`` below
the lowest column top when a group is poured are made static: they rested under the same rule
while near the surface, and simulating the whole pile at every group would cost time growing with it.

When a group rests. Every ``CHECK_STEPS`` steps the fastest point of any moving rod is
compared with ``REST_SPEED``; the group rests once it stayed below for ``REST_TIME``
(or after ``MAX_GROUP_TIME``, recorded per group).

Overlap. Chipmunk lets touching shapes interpenetrate a little (``COLLISION_SLOP`` and what
the solver leaves under load); :func:`overlap_depths_d` measures it, the deepest is recorded in
the meta (``max_overlap_d``), and a warning says so if it is deeper than ``OVERLAP_BOUND_D``.
"""

import time
import warnings

import numpy as np
import pandas as pd

from rodsim import __version__
from rodsim.cells import make_cells
from rodsim.errors import InputError
from rodsim.geometry import (
    axis_half_length,
    bounding_radius,
    box_clearance_extents,
    half_extents,
    rod_gap,
    rod_separation_cs,
    shape_code,
)
from rodsim.pile import (
    PLACEMENT_GAP_D,
    PLACEMENT_TRIES,
    Pile,
    _cell_width,
    _column_tops,
    _group_seeds,
    _grow,
    _positive,
    _positive_int,
    _progress_bar,
    _rod_area,
    pour_zone,
)
from rodsim.rodtable import normalize_angle_deg
from rodsim.protocol import PRESETS
from rodsim.settle import Box, Rods, place_rods, set_pose

PROJECT_POUR = PRESETS["project"].as_dict()
"""The Monte Carlo's default protocol: its pour (zone, cover, density) is this engine's too."""
ACTIVE_DEPTH_L = PROJECT_POUR["mobile_depth_l"]

TIME_STEP = 0.01  # sqrt(D/g): a rod falling from the top of a 100 D pour moves 0.14 D a step, a seventh of its width
ITERATIONS = 20  # solver iterations a step (chipmunk's default 10), for stiff contacts under a pile 7 L high
COLLISION_SLOP = 0.002  # D: the interpenetration chipmunk leaves uncorrected (its default 0.1 is a tenth of a rod)
# sqrt(gD), i.e. 1e-4 D a step: a point this slow covers 0.01 D in REST_TIME (a tenth of the gap at which
# bundle_sizes counts a contact), and its kinetic energy could lift its rod by 5e-5 D only
REST_SPEED = 0.01
REST_TIME = 1.0  # sqrt(D/g): the time a rod takes to fall half a diameter from rest
CHECK_STEPS = 25  # steps between two looks at the speeds
MAX_GROUP_TIME = 200.0  # sqrt(D/g): several times what a group takes to rest (docs/decisions.md)
# D: the deepest overlap of two rods (or a rod and the box) a finished pile may have, above the deepest
# measured (docs/decisions.md, "Overlap bound of the rigid engine")
OVERLAP_BOUND_D = 0.005
INITIAL_ANGLES = ("uniform", "aligned")
DOMAIN_RODS = 10


def _coefficient(name, value, upper=None):
    """A friction or restitution coefficient: finite, >= 0 (and <= upper)."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected a number, got {value!r}") from None
    if not np.isfinite(number) or number < 0 or (upper is not None and number > upper):
        bounds = f"between 0 and {upper:g}" if upper is not None else "zero or positive"
        raise InputError(f"{name}: must be {bounds}, got {value!r}")
    return number


def _import_pymunk():
    try:
        import pymunk
    except ImportError:
        raise InputError("engine rigid: needs pymunk; pip install pymunk (or pip install 'rodpiles[rigid]')") from None
    return pymunk


def _make_space(pymunk, width, friction, restitution):
    """A space with gravity 1 (D / time^2) and a floor and two walls, thick enough not to be tunnelled."""
    space = pymunk.Space()
    space.gravity = (0.0, -1.0)
    space.iterations = ITERATIONS
    space.collision_slop = COLLISION_SLOP
    thick = 5.0
    top = 1e7
    for a, b in (((-thick, -thick), (width + thick, -thick)), ((-thick, 0.0), (-thick, top)),
                 ((width + thick, 0.0), (width + thick, top))):
        wall = pymunk.Segment(space.static_body, a, b, thick)
        wall.friction = np.sqrt(friction)
        wall.elasticity = np.sqrt(restitution)
        space.add(wall)
    return space


def _add_rod(pymunk, space, x, y, theta, length, shape_name, friction, restitution):
    """Add one rod (diameter 1, unit density) at rest; return its body."""
    if shape_name == "rectangle":
        mass = length
        body = pymunk.Body(mass, pymunk.moment_for_box(mass, (length, 1.0)))
        shape = pymunk.Poly.create_box(body, (length, 1.0))
    else:
        half = axis_half_length(length, 1.0, 1)
        mass = 2 * half + np.pi / 4
        body = pymunk.Body(mass, pymunk.moment_for_segment(mass, (-half, 0.0), (half, 0.0), 0.5))
        # a disc (alpha 1) is a circle: a polygon of two equal vertices is degenerate
        shape = pymunk.Poly(body, [(-half, 0.0), (half, 0.0)], radius=0.5) if half > 0 else pymunk.Circle(body, 0.5)
    body.position = (float(x), float(y))
    body.angle = float(theta)
    shape.friction = np.sqrt(friction)
    shape.elasticity = np.sqrt(restitution)
    space.add(body, shape)
    return body


def _place_aligned(first, count, y_low, y_high, domain_rods, rods, box, seed):
    """Place rods ``first .. first + count - 1`` as domains of parallel rods side by side.

    Each domain draws its size (1 to ``domain_rods``), a centre uniform in the zone and an
    angle uniform in (-90, 90] degrees; its rods lie ``1 + PLACEMENT_GAP_D`` D apart across their
    axis. A domain is kept when every rod centre is in the zone, clear of the walls and of the
    group's rods placed before by ``PLACEMENT_GAP_D`` (rods below the zone are farther than that).

    Returns
    -------
    int
        How many rods were placed.
    """
    rng = np.random.default_rng(seed)
    placed = 0
    while placed < count:
        size = min(int(rng.integers(1, domain_rods + 1)), count - placed)
        for _ in range(PLACEMENT_TRIES):
            x0, y0 = rng.uniform(0.0, box.width), rng.uniform(y_low, y_high)
            theta = np.pi * rng.random() - 0.5 * np.pi
            across = (np.arange(size) - 0.5 * (size - 1)) * (box.diameter + PLACEMENT_GAP_D)
            xs, ys = x0 - np.sin(theta) * across, y0 + np.cos(theta) * across
            if _domain_clear(xs, ys, theta, y_low, y_high, first + placed, rods, box):
                for x, y in zip(xs, ys):
                    set_pose(first + placed, x, y, theta, rods, box)
                    placed += 1
                break
        else:
            return placed
    return placed


def _domain_clear(xs, ys, theta, y_low, y_high, first, rods, box):
    """Whether rods at ``xs, ys`` (angle ``theta``) have their centres in the zone and clear the walls and
    the rods ``0 .. first - 1`` near the zone by ``PLACEMENT_GAP_D``."""
    if ys.min() < y_low or ys.max() > y_high:
        return False
    hx, hy = half_extents(theta, box.length, box.diameter, box.shape)
    if min(box_clearance_extents(x, y, hx, hy, box.width, False) for x, y in zip(xs, ys)) < PLACEMENT_GAP_D:
        return False
    others = np.flatnonzero(rods.y[:first] - rods.hy[:first] > y_low - 2 * box.radius)
    for x, y in zip(xs, ys):
        near = others[np.hypot(rods.x[others] - x, rods.y[others] - y) < 2 * box.radius + PLACEMENT_GAP_D]
        for j in near:
            if rod_gap(x, y, theta, box.length, box.diameter, rods.x[j], rods.y[j], rods.theta[j],
                       box.length, box.diameter, box.shape) < PLACEMENT_GAP_D:
                return False
    return True


def _settle_group(space, bodies, half_length):
    """Step until the moving rods rest; return (steps, rested)."""
    moving = [b for b in bodies if b.body_type == b.DYNAMIC]
    steps = 0
    quiet_time = 0.0
    while steps * TIME_STEP < MAX_GROUP_TIME:
        for _ in range(CHECK_STEPS):
            space.step(TIME_STEP)
        steps += CHECK_STEPS
        fastest = max(b.velocity.length + abs(b.angular_velocity) * half_length for b in moving)
        quiet_time = quiet_time + CHECK_STEPS * TIME_STEP if fastest < REST_SPEED else 0.0
        if quiet_time >= REST_TIME:
            return steps, True
    return steps, False


def _freeze_deep(pymunk, space, bodies, rods, n, box, surface):
    """Make static the rods whose top lies deeper than ACTIVE_DEPTH_L below ``surface``; return how many move."""
    moving = 0
    for i in range(n):
        body = bodies[i]
        if body.body_type == body.DYNAMIC and rods.y[i] + rods.hy[i] < surface - ACTIVE_DEPTH_L * box.length:
            body.body_type = pymunk.Body.STATIC
            body.velocity, body.angular_velocity = (0.0, 0.0), 0.0
            space.reindex_shapes_for_body(body)
        moving += body.body_type == body.DYNAMIC
    return moving


def _read_poses(bodies, rods, box):
    """Copy every body's pose into the rod arrays (for the column tops and the next pour)."""
    for i, body in enumerate(bodies):
        set_pose(i, body.position.x, body.position.y, body.angle, rods, box)


def build_rigid_pile(
    alpha,
    seed=0,
    *,
    shape="rectangle",
    width_d=None,
    height_d=None,
    n_rods=None,
    group_size=None,
    friction=0.5,
    restitution=0.1,
    initial_angles="uniform",
    domain_rods=DOMAIN_RODS,
    progress=False,
):
    """Pour rods of aspect ratio ``alpha`` (diameter 1, length ``alpha``) and let a rigid-body engine settle them.

    Parameters
    ----------
    alpha : float
        Aspect ratio L/D, at least 1.
    seed : int
        Random seed of the pour; the same parameters and seed give the same pile bit for bit.
    shape : {"rectangle", "spherocylinder"}
        Rod shape.
    width_d, height_d, n_rods, group_size
        As for :func:`rodsim.pile.build_pile` (box 10 L wide, 7 L high, 5 rods per L of width a group).
    friction : float
        Coulomb friction coefficient between any two rods and between a rod and the box (>= 0).
    restitution : float
        Coefficient of restitution, 0 to 1.
    initial_angles : {"uniform", "aligned"}
        Uniform angles as the Monte Carlo pours, or aligned domains (see module doc).
    domain_rods : int
        Largest domain of an aligned pour, in rods.
    progress : bool
        Show a tqdm progress bar.

    Returns
    -------
    rodsim.pile.Pile

    Raises
    ------
    InputError
        A nonsense parameter, or pymunk is not installed.
    """
    started = time.perf_counter()
    pymunk = _import_pymunk()
    alpha = _positive("alpha", alpha, allow_none=False)
    if alpha < 1:
        raise InputError(f"alpha: the aspect ratio must be at least 1, got {alpha:g}")
    code = shape_code(shape)
    length, diameter = alpha, 1.0
    width = _positive("width_d", width_d) or 10.0 * length
    height = _positive("height_d", height_d) if n_rods is not None else _positive("height_d", height_d) or 7.0 * length
    n_rods = _positive_int("n_rods", n_rods)
    group_size = _positive_int("group_size", group_size) or max(1, int(round(5 * width / length)))
    friction = _coefficient("friction", friction)
    restitution = _coefficient("restitution", restitution, upper=1.0)
    if initial_angles not in INITIAL_ANGLES:
        raise InputError(f"initial_angles: choose one of {', '.join(INITIAL_ANGLES)}, got {initial_angles!r}")
    domain_rods = _positive_int("domain_rods", domain_rods)
    if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or seed < 0:
        raise InputError(f"seed: must be a whole number >= 0, got {seed!r}")
    if width <= length:
        raise InputError(f"width_d: a box {width:g} D wide is too narrow for one rod {length:g} D long lying flat")

    radius = bounding_radius(length, diameter, code)
    box = Box(length, diameter, code, width, False, radius, 0.0, length / 6.0)
    space = _make_space(pymunk, width, friction, restitution)
    rods = _grow(Rods(*[np.zeros(0)] * 7), n_rods or 4 * group_size)
    bodies = []
    groups = []
    steps_total = 0
    surface = 0.0
    stopped_because = "n_rods"
    bar = _progress_bar(progress, n_rods, height)
    while True:
        n_placed = len(bodies)
        count = group_size if n_rods is None else min(group_size, n_rods - n_placed)
        if count <= 0:
            break
        if n_placed + count > rods.x.size:
            rods = _grow(rods, 2 * (n_placed + count))
        pile_top = float((rods.y[:n_placed] + rods.hy[:n_placed]).max(initial=0.0))
        zone = pour_zone(pile_top, count, box, PROJECT_POUR)
        y_low, y_high = zone[2], zone[3]
        place_seed, _ = _group_seeds(seed, len(groups))
        if initial_angles == "uniform":
            cells = make_cells(rods.x, rods.y, rods.hx, rods.hy, n_placed, width, y_high, _cell_width(box), radius,
                               _rod_area(box))
            placed = place_rods(n_placed, count, zone, PLACEMENT_GAP_D, PLACEMENT_TRIES, np.zeros((0, 0)), (1.0, 0.0),
                                rods, box, cells, place_seed)
        else:
            placed = _place_aligned(n_placed, count, y_low, y_high, domain_rods, rods, box, place_seed)
        if placed < count:
            raise RuntimeError(f"could not place group {len(groups)}: only {placed} of {count} rods fitted the pour zone")
        surface_before = float(_column_tops(rods, n_placed, box, length).min()) if n_placed else 0.0
        for i in range(n_placed, n_placed + count):
            bodies.append(_add_rod(pymunk, space, rods.x[i], rods.y[i], rods.theta[i], length, shape, friction,
                                   restitution))
        moving = _freeze_deep(pymunk, space, bodies, rods, n_placed + count, box, surface_before)
        steps, rested = _settle_group(space, bodies, 0.5 * length)
        steps_total += steps
        _read_poses(bodies, rods, box)
        surface = float(_column_tops(rods, len(bodies), box, length).min())
        groups.append({"group": len(groups), "rods_poured": count, "moving_rods": moving, "steps": steps,
                       "settled_by": "rest" if rested else "max_time", "surface_min_d": surface})
        bar.update(count)
        if n_rods is None:
            bar.set_postfix_str(f"surface {surface:.0f} of {height:.0f} D")
        if height is not None and surface >= height:
            stopped_because = "height"
            break
    bar.close()

    n = len(bodies)
    table = pd.DataFrame({"x": rods.x[:n], "y": rods.y[:n], "angle_deg": normalize_angle_deg(np.rad2deg(rods.theta[:n])),
                          "length": length, "diameter": diameter})
    depths = overlap_depths_d(table, shape, width)
    if depths.max(initial=0.0) > OVERLAP_BOUND_D:
        warnings.warn(f"rigid pile: two rods overlap by {depths.max():.3g} D, more than {OVERLAP_BOUND_D} D", RuntimeWarning)
    meta = {
        "engine": "rigid",
        "alpha": alpha,
        "seed": int(seed),
        "shape": shape,
        "width_d": width,
        "height_d": height,
        "n_rods": n_rods,
        "group_size": group_size,
        "friction": friction,
        "restitution": restitution,
        "initial_angles": initial_angles,
        "domain_rods": domain_rods if initial_angles == "aligned" else None,
        "periodic": False,
        "time_step": TIME_STEP,
        "iterations": ITERATIONS,
        "collision_slop_d": COLLISION_SLOP,
        "rest_speed": REST_SPEED,
        "rest_time": REST_TIME,
        "max_group_time": MAX_GROUP_TIME,
        "active_depth_l": ACTIVE_DEPTH_L,
        "box_width": width,
        "rod_length": length,
        "rod_diameter": diameter,
        "rods": n,
        "stopped_because": stopped_because,
        "surface_min_d": surface,
        "steps": int(steps_total),
        "max_overlap_d": float(depths.max(initial=0.0)),
        "overlap_bound_d": OVERLAP_BOUND_D,
        "wall_time_s": time.perf_counter() - started,
        "groups": groups,
        "version": __version__,
        "pymunk_version": pymunk.version,
    }
    return Pile(table=table, meta=meta)


def overlap_depths_d(table, shape, box_width):
    """How deep each rod overlaps its deepest neighbour, the floor or a wall (D, 0 where none).

    Rectangles: the separating-axis overlap (the shortest push that frees them); spherocylinders:
    the mean diameter less the distance of the axes. The box: how far the rod's bounding box
    reaches below y = 0 or beyond a wall.
    """
    from scipy.spatial import cKDTree

    code = shape_code(shape)
    x, y = table.x.to_numpy(float), table.y.to_numpy(float)
    theta = np.deg2rad(table.angle_deg.to_numpy(float))
    length, diameter = float(table.length.iloc[0]), float(table.diameter.iloc[0])
    depths = np.zeros(len(table))
    for i in range(len(table)):
        hx, hy = half_extents(theta[i], length, diameter, code)
        depths[i] = max(0.0, -box_clearance_extents(x[i], y[i], hx, hy, box_width, False))
    reach = 2 * bounding_radius(length, diameter, code)
    for i, j in cKDTree(np.column_stack([x, y])).query_pairs(reach):
        depth = -rod_separation_cs(x[i], y[i], np.cos(theta[i]), np.sin(theta[i]), length, diameter,
                                   x[j], y[j], np.cos(theta[j]), np.sin(theta[j]), length, diameter, code)
        depths[i], depths[j] = max(depths[i], depth), max(depths[j], depth)
    return depths


def bundle_sizes(table, shape="rectangle", max_angle_deg=5.0, contact_gap_d=0.1):
    """Sizes of the aligned bundles of a pile, largest first (single rods count as bundles of 1).

    A bundle is a chain of rods each side by side with the next: angles within
    ``max_angle_deg``, a gap below ``contact_gap_d`` (D) and centres at least D/2 apart across
    their axis (rods touching end to end are not side by side).
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    code = shape_code(shape)
    x, y = table.x.to_numpy(float), table.y.to_numpy(float)
    angle_deg = table.angle_deg.to_numpy(float)
    theta = np.deg2rad(angle_deg)
    length, diameter = float(table.length.iloc[0]), float(table.diameter.iloc[0])
    reach = 2 * bounding_radius(length, diameter, code) + contact_gap_d
    links = []
    for i, j in cKDTree(np.column_stack([x, y])).query_pairs(reach):
        turn = abs(angle_deg[i] - angle_deg[j]) % 180.0
        if min(turn, 180.0 - turn) > max_angle_deg:
            continue
        across = abs(-np.sin(theta[i]) * (x[j] - x[i]) + np.cos(theta[i]) * (y[j] - y[i]))
        if across < 0.5 * diameter:
            continue
        if rod_gap(x[i], y[i], theta[i], length, diameter, x[j], y[j], theta[j], length, diameter, code) < contact_gap_d:
            links.append((i, j))
    n = len(table)
    pairs = np.array(links, dtype=np.int64).reshape(-1, 2)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    return np.sort(np.bincount(labels))[::-1]
