"""A cell list for the simulator: which rods can a moving rod possibly touch?

The box is cut into square-ish cells at least L + D wide (and at least the largest centre
distance at which two rods can touch, ``2 * bounding_radius``). A moving rod looks only in the
cells that meet the region where the centre of a rod it could touch must lie (its bounding box
along the path, grown by one bounding radius): a handful of cells. Long rods pack denser in
units of L, so a cell holds more of them at large alpha; narrower or wider cells were slower
(docs/decisions.md, "Cell width of the simulator's cell list").

Cells are numbered ``row * n_cols + col``, rows counted up from the floor. Each cell holds at
most ``capacity`` rods (:func:`cell_capacity` bounds it by area, since rods never overlap).
"""

from collections import namedtuple

import numpy as np
from numba import njit

# Kernels that update the cell list in the move loop: no allocation, so compiled without numba's
# (atomic) reference counting of the arrays they are handed (see rodsim.settle).
no_refcount_kernel = njit(cache=True, _nrt=False)

Grid = namedtuple("Grid", "width_x width_y n_cols n_rows")
Grid.__doc__ = "Cell width and height (D) and the number of cell columns and rows."

Cells = namedtuple("Cells", "grid counts members boxes rod_cell rod_slot")
Cells.__doc__ = """The cell list: its :data:`Grid` and the member arrays.

counts[c] rods live in cell c, listed in members[c, :counts[c]]; rod i lives in cell rod_cell[i]
at position rod_slot[i] of that list (-1 for rods not in the list yet). boxes[c, k] is the
bounding box of rod members[c, k]: centre x, y and half extents hx, hy (D), kept beside the
member so that a lookup reads one contiguous row (written when a rod joins the list and kept up
to date by :func:`move_rod`).
"""


def cell_capacity(cell_width_x, cell_width_y, rod_radius, rod_area, n_rods):
    """Most rods whose centres can lie in one cell without overlapping (an area bound)."""
    reach_area = (cell_width_x + 2 * rod_radius) * (cell_width_y + 2 * rod_radius)
    return int(min(n_rods, np.ceil(reach_area / rod_area) + 1))


def make_cells(x, y, hx, hy, n_placed, box_width, y_top, min_width, rod_radius, rod_area):
    """Build the cell list of the first ``n_placed`` rods.

    Parameters
    ----------
    x, y, hx, hy : ndarray
        Rod centres and bounding-box half extents (D); the arrays may be longer than
        ``n_placed`` (room for rods to come).
    n_placed : int
        Rods 0 .. n_placed - 1 go into the list.
    box_width : float
        The box spans 0 .. box_width in x.
    y_top : float
        No rod centre will lie higher than this while the list is in use.
    min_width : float
        The smallest allowed cell width (D).
    rod_radius, rod_area : float
        Bounding radius and area of one rod, for the capacity bound.
    """
    n_cols = max(1, int(box_width // min_width))
    width_x = box_width / n_cols
    n_rows = int(y_top // min_width) + 1
    capacity = cell_capacity(width_x, min_width, rod_radius, rod_area, x.size)
    cells = Cells(
        Grid(width_x, float(min_width), n_cols, n_rows),
        np.zeros(n_cols * n_rows, dtype=np.int64),
        np.empty((n_cols * n_rows, capacity), dtype=np.int64),
        np.empty((n_cols * n_rows, capacity, 4)),
        np.full(x.size, -1, dtype=np.int64),
        np.full(x.size, -1, dtype=np.int64),
    )
    fill_cells(x, y, hx, hy, n_placed, cells)
    return cells


@njit(cache=True)
def fill_cells(x, y, hx, hy, n_placed, cells):
    """Put rods 0 .. n_placed - 1 (centres, half extents) into an empty cell list."""
    for i in range(n_placed):
        move_rod(i, x[i], y[i], hx[i], hy[i], cells)


@no_refcount_kernel
def cell_of(x, y, grid):
    """Index of the cell holding the point (x, y); points outside are clamped to the edge cells."""
    col = min(max(int(np.floor(x / grid.width_x)), 0), grid.n_cols - 1)
    row = min(max(int(np.floor(y / grid.width_y)), 0), grid.n_rows - 1)
    return row * grid.n_cols + col


@njit(cache=True, inline="always")
def _set_box(cell, slot, x, y, hx, hy, cells):
    """Write one bounding box into ``cells.boxes[cell, slot]``."""
    cells.boxes[cell, slot, 0] = x
    cells.boxes[cell, slot, 1] = y
    cells.boxes[cell, slot, 2] = hx
    cells.boxes[cell, slot, 3] = hy


@no_refcount_kernel
def insert_rod(i, cell, cells):
    """Put rod ``i`` into ``cell``."""
    slot = cells.counts[cell]
    if slot >= cells.members.shape[1]:
        raise RuntimeError("cell list capacity exceeded (rods overlap?)")
    cells.members[cell, slot] = i
    cells.counts[cell] = slot + 1
    cells.rod_cell[i] = cell
    cells.rod_slot[i] = slot


@no_refcount_kernel
def remove_rod(i, cells):
    """Take rod ``i`` out of its cell (the cell's last member fills its slot)."""
    cell = cells.rod_cell[i]
    slot = cells.rod_slot[i]
    last = cells.counts[cell] - 1
    moved = cells.members[cell, last]
    cells.members[cell, slot] = moved
    for m in range(4):
        cells.boxes[cell, slot, m] = cells.boxes[cell, last, m]
    cells.rod_slot[moved] = slot
    cells.counts[cell] = last
    cells.rod_cell[i] = -1
    cells.rod_slot[i] = -1


@no_refcount_kernel
def move_rod(i, x, y, hx, hy, cells):
    """Update the cell and bounding box of rod ``i`` after it moved to centre (x, y), half extents (hx, hy)
    (a rod not listed yet joins the list)."""
    cell = cell_of(x, y, cells.grid)
    if cell != cells.rod_cell[i]:
        if cells.rod_cell[i] >= 0:
            remove_rod(i, cells)
        insert_rod(i, cell, cells)
    _set_box(cell, cells.rod_slot[i], x, y, hx, hy, cells)


@no_refcount_kernel
def cells_in_range(x_low, x_high, y_low, y_high, grid, periodic, out):
    """Write the distinct cells that meet the rectangle [x_low, x_high] x [y_low, y_high] into
    ``out`` (room for every cell); return how many.

    With periodic sides the range wraps around in x; otherwise it stops at the walls.
    """
    col_low = int(np.floor(x_low / grid.width_x))
    col_high = int(np.floor(x_high / grid.width_x))
    if periodic and col_high - col_low + 1 >= grid.n_cols:
        col_low, col_high = 0, grid.n_cols - 1
    elif not periodic:
        col_low = max(col_low, 0)
        col_high = min(col_high, grid.n_cols - 1)
    row_low = max(int(np.floor(y_low / grid.width_y)), 0)
    row_high = min(int(np.floor(y_high / grid.width_y)), grid.n_rows - 1)
    first_col = col_low % grid.n_cols  # the one division: the columns are then counted on, wrapping
    count = 0
    for row in range(row_low, row_high + 1):
        col = first_col
        for _ in range(col_high - col_low + 1):
            out[count] = row * grid.n_cols + col
            count += 1
            col += 1
            if col == grid.n_cols:
                col = 0
    return count
