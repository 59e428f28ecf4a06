"""Pile measures of any rod table (a simulated pile or the rods found in a photo).

:func:`measure_pile` computes every measure of Stokely, Diacou & Franklin (2003) at once; each is
also its own public function of a rod table (units and conventions in their docstrings):

- order: :func:`order_parameter`, :func:`angle_distribution`, :func:`order_vs_height`,
  :func:`q_infinity`, :func:`q_squared_check`
- correlation: :func:`orientational_correlation`; analytic: :func:`analytic_correlation`
- contacts: :func:`contacts`, :func:`contact_numbers`, :func:`contact_distribution`,
  :func:`contact_numbers_vs_gap`
- density: :func:`packing_fraction`, :func:`number_density`, :func:`excluded_area`,
  :func:`rcm_number_density`
- region: :func:`box_width`, :func:`free_surface`, :func:`bulk_window`; repose:
  :func:`angle_of_repose`, :func:`surface_profile`
- voids: :func:`voids_from_table`, :func:`voids_from_image` (with :func:`cell_mask` and
  :func:`opening_radius_px`), :func:`void_distribution`
- power law: :func:`fit_power_law`

Each of those functions of a rod table also takes the table's
:class:`~rodvision.measures.rods.RodArrays` (from :func:`~rodvision.measures.rods.rod_arrays`),
as :func:`measure_pile` gives them so that the table is checked once (:func:`measure_pile`
itself needs the table: its default gap tolerance reads the pixel columns).
"""

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from rodsim.errors import InputError
from rodsim.files import atomic_output, write_json
from rodsim.rodtable import pile_cell
from rodvision.measures.analytic import analytic_correlation, touching_range
from rodvision.measures.contacts import CONTACT_GAPS_D, contact_distribution, contact_numbers, contact_numbers_vs_gap, contacts
from rodvision.measures.correlation import orientational_correlation
from rodvision.measures.density import excluded_area, number_density, packing_fraction, packing_fractions, rcm_number_density
from rodvision.measures.order import (
    angle_distribution,
    order_parameter,
    order_parameter_of_angles,
    order_vs_height,
    q_infinity,
    q_squared_check,
)
from rodvision.measures.powerlaw import PowerLawFit, fit_power_law
from rodvision.measures.region import Window, box_width, bulk_window, free_surface
from rodvision.measures.repose import angle_of_repose, surface_profile
from rodvision.measures.rods import rod_arrays
from rodvision.measures.voids import cell_mask, opening_radius_px, void_distribution, voids_from_image, voids_from_table

__all__ = [
    "PileMeasures", "PowerLawFit", "Window", "analytic_correlation", "angle_distribution", "angle_of_repose", "box_width",
    "bulk_window", "cell_mask", "contact_distribution", "contact_numbers", "contact_numbers_vs_gap", "contacts", "default_gap_tol_d",
    "excluded_area", "fit_power_law", "free_surface", "measure_pile", "measure_simulated", "number_density",
    "opening_radius_px", "order_parameter", "order_parameter_of_angles", "order_vs_height", "orientational_correlation", "packing_fraction",
    "q_infinity", "q_squared_check", "rcm_number_density", "surface_profile", "touching_range", "void_distribution", "voids_from_image",
    "voids_from_table",
]

SIMULATION_GAP_TOL_D = 0.05
PHOTO_GAP_TOL_PX = 2.0


def default_gap_tol_d(table):
    """The contact and void gap tolerance used when none is given, in D.

    0.05 D for a table without pixel columns (a simulated pile); for a table from a photo the
    larger of that and 2 pixels (``diameter_px / diameter`` pixels per D).
    """
    if "diameter_px" in table.columns and "diameter" in table.columns:
        px_per_d = float(np.median(table["diameter_px"] / table["diameter"]))
        if np.isfinite(px_per_d) and px_per_d > 0:
            return max(SIMULATION_GAP_TOL_D, PHOTO_GAP_TOL_PX / px_per_d)
    return SIMULATION_GAP_TOL_D


@dataclass
class PileMeasures:
    """All measures of one pile.

    Attributes
    ----------
    scalars : dict
        Single numbers and every parameter used (keys as in :func:`measure_pile`).
    curves : dict of pandas.DataFrame
        ``angle_distribution``, ``order_vs_height``, ``orientational_correlation``,
        ``void_distribution``, ``contact_distribution``, ``contacts_vs_gap``, ``free_surface``.
    voids : pandas.DataFrame
        One row a void (``area_d2``, ``area_L2``, ``x``, ``y``), largest first.
    """

    scalars: dict
    curves: dict = field(default_factory=dict)
    voids: pd.DataFrame = field(default_factory=pd.DataFrame)

    def write(self, out_dir):
        """Write ``measures.json``, one ``<curve>.csv`` per curve and ``voids.csv`` into ``out_dir``.

        In ``measures.json`` a measure that could not be computed (NaN) is ``null``.

        Returns
        -------
        list of Path
            The files written.
        """
        out_dir = Path(out_dir)
        written = []
        for name, frame in [*self.curves.items(), ("voids", self.voids)]:
            path = out_dir / f"{name}.csv"
            with atomic_output(path) as tmp:
                frame.to_csv(tmp, index=False, float_format="%.10g")
            written.append(path)
        write_json(out_dir / "measures.json", {key: _json_value(value) for key, value in self.scalars.items()})
        return [out_dir / "measures.json", *written]


def _json_value(value):
    """NaN and infinities as JSON null (strict JSON has no NaN)."""
    if isinstance(value, (float, np.floating)) and not np.isfinite(value):
        return None
    return value


def _void_fit(area_L2, n_bootstrap, seed, min_tail, progress):
    """The power-law fit of the void areas, or NaNs when there are too few voids to fit."""
    try:
        return fit_power_law(area_L2, n_bootstrap=n_bootstrap, seed=seed, min_tail=min_tail, progress=progress).to_dict("void_")
    except InputError:
        names = PowerLawFit.__dataclass_fields__
        blank = {f"void_{name}": np.nan for name in names}
        blank.update(void_n_tail=0, void_n_total=int(np.size(area_L2)), void_n_bootstrap=int(n_bootstrap), void_seed=int(seed))
        return blank


def measure_pile(
    table,
    *,
    box_width_d=None,
    gap_tol_d=None,
    shape="rectangle",
    margin_L=1.0,
    angle_bins=36,
    dh_L=0.25,
    r_max_L=3.0,
    dr_L=0.05,
    void_bins_per_decade=5,
    n_bootstrap=200,
    seed=0,
    min_tail=10,
    progress=False,
    with_curves=True,
    contact_gaps_d=CONTACT_GAPS_D,
    repose_bin_L=0.5,
):
    """Every measure of a pile, from its rod table.

    Parameters
    ----------
    table : pandas.DataFrame
        A rod table (D, y up, floor y = 0, left wall x = 0).
    box_width_d : float, optional
        Right wall position in D (``box_width`` of the pile's JSON); else the rods' extent.
    gap_tol_d : float, optional
        Gap tolerance in D for contacts and voids; default :func:`default_gap_tol_d`.
    shape : {"rectangle", "spherocylinder"}
        Rod shape (``shape`` of the pile's JSON).
    margin_L : float
        Bulk window margin from walls, floor and free surface, in L.
    angle_bins, dh_L, r_max_L, dr_L, void_bins_per_decade
        Bins of P(theta), Q_h(h), Q~(r) and V(A) (see the curve functions).
    n_bootstrap, seed, min_tail
        Of the void power-law fit (:func:`fit_power_law`, on ``area_L2``).
    progress : bool
        Progress bar over the bootstrap.
    with_curves : bool
        Also the curves; without them (``curves`` empty) the scalars and voids alone, as
        ``rodvision analyze`` writes them.
    contact_gaps_d : sequence of float
        Gaps (D) of the ``contacts_vs_gap`` curve (:func:`contact_numbers_vs_gap`, bulk rods).
    repose_bin_L : float
        Bin width (L) of the free surface the angle of repose is fitted on (:func:`angle_of_repose`).

    Returns
    -------
    PileMeasures
        ``scalars`` keys: ``n_rods``, ``alpha``, ``length_d``, ``diameter_d``, ``shape``,
        ``box_width_d``, ``gap_tol_d``, ``margin_L``, the window (``window_x_min`` ...,
        ``window_area_d2``, ``n_rods_bulk``), ``Q``, ``Q_err``, ``Q_inf``, ``Q_bulk``,
        ``Q_bulk_err`` (rods whose centres lie in the bulk window), ``Q_squared``, ``S``,
        ``S_err``, ``Q2_plus_S2`` (:func:`q_squared_check`: Q~_inf = Q^2 + S^2 without bins),
        ``packing_fraction`` (bulk window), ``packing_fraction_whole`` (under the free surface),
        ``contact_number`` (mean over bulk rods), ``contact_number_no_rattlers`` (over the bulk
        rods with at least 2 contacts), ``rattler_fraction`` (of the bulk rods, fewer than 2),
        the angle of repose (``repose_deg``, ``repose_left_deg``, ``repose_right_deg`` and
        their ``_err_deg``, ``repose_top_x_d``, ``repose_bin_L``: :func:`angle_of_repose`),
        ``number_density`` (bulk rods per D^2),
        ``number_density_L2``, ``rcm_number_density`` (Balberg), ``rcm_number_density_rectangle``,
        ``rcm_number_density_spherocylinder`` (per D^2), ``void_count`` and the
        ``void_*`` fields of :class:`PowerLawFit` (``void_exponent``, ``void_exponent_err``,
        ``void_xmin`` in L^2, ``void_ks_pvalue``, ...), and the bin parameters. Bulk measures
        are NaN when the pile is too small for a bulk window.

    Examples
    --------
    >>> from rodsim.pile import build_pile
    >>> pile = build_pile(8, seed=1, n_rods=200)
    >>> measures = measure_pile(pile.table, box_width_d=pile.meta["box_width"], n_bootstrap=0)
    >>> measures.scalars["n_rods"], -1.0 <= measures.scalars["Q"] <= 1.0
    (200, True)
    """
    rods = rod_arrays(table)
    if gap_tol_d is None:
        gap_tol_d = default_gap_tol_d(table)
    length_d, diameter_d = rods.mean_length, float(rods.diameter.mean())
    width_d = box_width(rods, shape, box_width_d)
    surface = free_surface(rods, width_d, shape)
    window = bulk_window(surface, length_d, margin_L)
    in_bulk = window.contains(rods.x, rods.y)

    q, q_err = order_parameter(rods)
    angles = angle_distribution(rods, bins=angle_bins)
    q_inf = q_infinity(angles)

    # the contacts out to the widest gap of the curve, from which those at gap_tol_d are taken
    touching_wide = contacts(rods, max(float(np.max(contact_gaps_d)), gap_tol_d), shape)
    touching = touching_wide[touching_wide["gap_d"] <= gap_tol_d].reset_index(drop=True)
    at_tolerance = contact_numbers_vs_gap(rods, [gap_tol_d], shape, counted=in_bulk, touching=touching).iloc[0]
    numbers = contact_numbers(rods.n, touching)[in_bulk]
    contact_number = float(numbers.mean()) if numbers.size else np.nan
    density = number_density(rods, window)

    voids = voids_from_table(rods, gap_tol_d, shape)
    overlapping = touching[touching["gap_d"] <= 0.0]  # the contacts at gap 0
    if window.is_empty:
        phi_bulk, (phi_whole,) = np.nan, packing_fractions(rods, [surface.region()], shape, overlapping)
    else:
        phi_bulk, phi_whole = packing_fractions(rods, [window.polygon(), surface.region()], shape, overlapping)
    scalars = {
        "n_rods": rods.n,
        "alpha": length_d / diameter_d,
        "length_d": length_d,
        "diameter_d": diameter_d,
        "shape": shape,
        "box_width_d": width_d,
        "gap_tol_d": float(gap_tol_d),
        "margin_L": float(margin_L),
        **window.to_dict(),
        "window_area_d2": window.area_d2,
        "n_rods_bulk": int(in_bulk.sum()),
        "free_surface_min_d": float(surface.height_d.min()),
        "free_surface_max_d": float(surface.height_d.max()),
        "Q": q,
        "Q_err": q_err,
        "Q_inf": q_inf,
        **dict(zip(("Q_bulk", "Q_bulk_err"), order_parameter_of_angles(np.rad2deg(rods.theta_rad[in_bulk])))),
        **q_squared_check(rods),
        "packing_fraction": phi_bulk,
        "packing_fraction_whole": phi_whole,
        "contact_number": contact_number,
        "contact_number_no_rattlers": float(at_tolerance["contact_number_no_rattlers"]),
        "rattler_fraction": float(at_tolerance["rattler_fraction"]),
        **angle_of_repose(rods, shape, width_d, bin_L=repose_bin_L),
        "number_density": density,
        "number_density_L2": density * length_d**2,
        "rcm_number_density": rcm_number_density(contact_number, length_d),
        "rcm_number_density_rectangle": rcm_number_density(contact_number, length_d, diameter_d, "rectangle"),
        "rcm_number_density_spherocylinder": rcm_number_density(contact_number, length_d, diameter_d, "spherocylinder"),
        "void_count": len(voids),
        **_void_fit(voids["area_L2"].to_numpy(), n_bootstrap, seed, min_tail, progress),
        "angle_bins": int(angle_bins),
        "dh_L": float(dh_L),
        "r_max_L": float(r_max_L),
        "dr_L": float(dr_L),
        "void_bins_per_decade": int(void_bins_per_decade),
    }
    curves = {}
    if with_curves:
        correlation = orientational_correlation(rods, r_max_L=r_max_L, dr_L=dr_L, q_inf=q_inf)
        correlation["Q_tilde_analytic"] = analytic_correlation(correlation["r_L"], alpha=length_d / diameter_d, shape=shape)
        curves = {
            "angle_distribution": angles,
            "order_vs_height": order_vs_height(rods, dh_L=dh_L),
            "orientational_correlation": correlation,
            "void_distribution": void_distribution(voids["area_L2"], bins_per_decade=void_bins_per_decade),
            "contact_distribution": contact_distribution(numbers),
            "contacts_vs_gap": contact_numbers_vs_gap(rods, contact_gaps_d, shape, counted=in_bulk, touching=touching_wide),
            "free_surface": pd.DataFrame(dict(zip(("x_d", "height_d"), surface_profile(rods, shape, width_d, repose_bin_L)))),
        }
    return PileMeasures(scalars=scalars, curves=curves, voids=voids)


def measure_simulated(table, meta, source="pile JSON"):
    """:func:`measure_pile` of a simulated pile, with its box and rod shape: the measuring step
    of ``rodsim sweep`` and ``rodsim study`` (``--measure rodvision.measures:measure_simulated``).

    Parameters
    ----------
    table : pandas.DataFrame
        The pile's rod table.
    meta : dict
        Its parameters (``pile.json``): the cell by :func:`rodsim.rodtable.pile_cell`.
    source : str
        What to name if the parameters are bad (the JSON's path).

    Returns
    -------
    PileMeasures
    """
    box_width_d, shape = pile_cell(meta, source)
    return measure_pile(table, box_width_d=box_width_d, shape=shape)
