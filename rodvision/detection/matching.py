"""Match detected rods to ground-truth rods one to one, and score a detection.

A detected rod matches a truth rod when, in the truth rod's own frame, its centre lies within
0.75 D across the rod and 0.25 L along it (D and L being the truth rod's ``diameter_px`` and
``length_px``) and its angle differs by at most 5 degrees (angles wrap at 180 degrees). Among the
allowed pairs the assignment is one to one and chosen by the Hungarian method
(:func:`scipy.optimize.linear_sum_assignment`): the most pairs first, then the smallest cost,
where the cost of a pair is the sum of its three squared offsets, each divided by its tolerance.

All positions are pixel columns of the rod table (``x_px``, ``y_px``, y down); ``angle_deg`` is
the angle as seen, counter-clockwise from horizontal.
"""

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.optimize import linear_sum_assignment
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from rodsim.errors import InputError
from rodvision.measures.order import order_parameter_of_angles

ACROSS_TOL_D = 0.75
ALONG_TOL_L = 0.25
ANGLE_TOL_DEG = 5.0

DETECTED_COLUMNS = ("x_px", "y_px", "angle_deg", "length_px")
TRUTH_COLUMNS = ("x_px", "y_px", "angle_deg", "length_px", "diameter_px")


@dataclass(frozen=True)
class Matching:
    """A one-to-one matching of detected rods to truth rods.

    Attributes
    ----------
    detected_index, truth_index : numpy.ndarray of int
        Row positions (not labels) of the matched pairs, pair ``k`` being
        ``(detected_index[k], truth_index[k])``; sorted by ``truth_index``.
    n_detected, n_truth : int
        Rows in the two tables.
    angle_error_deg : numpy.ndarray
        Detected minus truth angle of each pair, wrapped into [-90, 90).
    along_error_d, across_error_d : numpy.ndarray
        Detected minus truth centre of each pair, along and across the truth rod, in truth
        diameters (along is positive towards the rod's ``angle_deg`` direction as seen).
    length_error : numpy.ndarray
        Relative, signed: (detected length - truth length) / truth length.
    """

    detected_index: np.ndarray
    truth_index: np.ndarray
    n_detected: int
    n_truth: int
    angle_error_deg: np.ndarray
    along_error_d: np.ndarray
    across_error_d: np.ndarray
    length_error: np.ndarray

    @property
    def n_matched(self):
        """Number of matched pairs."""
        return len(self.truth_index)

    @property
    def unmatched_detected(self):
        """Row positions of detections that match no truth rod (false positives)."""
        return np.setdiff1d(np.arange(self.n_detected), self.detected_index)

    @property
    def unmatched_truth(self):
        """Row positions of truth rods that no detection matches (misses)."""
        return np.setdiff1d(np.arange(self.n_truth), self.truth_index)


def _columns(table, names, source):
    """Return the named columns of ``table`` as float arrays, or raise naming what is missing."""
    if not isinstance(table, pd.DataFrame):
        raise InputError(f"{source}: expected a pandas DataFrame, got {type(table).__name__}")
    missing = [name for name in names if name not in table.columns]
    if missing:
        raise InputError(f"{source}: missing column(s) {', '.join(missing)}")
    values = {name: table[name].to_numpy(dtype=float) for name in names}
    for name, column in values.items():
        if not np.isfinite(column).all():
            raise InputError(f"{source}: column {name} has a non-finite value")
    return values


def _wrap_angle_deg(delta_deg):
    """Wrap angle differences (degrees) into [-90, 90): rods have no head or tail."""
    return np.mod(np.asarray(delta_deg) + 90.0, 180.0) - 90.0


def _pair_offsets(det, tru, det_rows, tru_rows):
    """Offsets of detected from truth rods for the given pairs, in the truth rods' frames.

    Returns the along and across offsets in pixels and the wrapped angle difference in degrees.
    """
    theta = np.deg2rad(tru["angle_deg"][tru_rows])
    dx = det["x_px"][det_rows] - tru["x_px"][tru_rows]
    dy = det["y_px"][det_rows] - tru["y_px"][tru_rows]
    # The rod's direction as seen is (cos, sin) with y up, so (cos, -sin) in pixels (y down).
    along_px = dx * np.cos(theta) - dy * np.sin(theta)
    across_px = dx * np.sin(theta) + dy * np.cos(theta)
    angle_error_deg = _wrap_angle_deg(det["angle_deg"][det_rows] - tru["angle_deg"][tru_rows])
    return along_px, across_px, angle_error_deg


def _candidate_pairs(det, tru):
    """All allowed (detected, truth) pairs and their costs, found through a KD-tree."""
    reach_px = np.hypot(ALONG_TOL_L * tru["length_px"], ACROSS_TOL_D * tru["diameter_px"]).max()
    tree_truth = cKDTree(np.column_stack([tru["x_px"], tru["y_px"]]))
    tree_det = cKDTree(np.column_stack([det["x_px"], det["y_px"]]))
    near = tree_det.sparse_distance_matrix(tree_truth, reach_px, output_type="ndarray")
    det_rows = near["i"].astype(np.intp)
    tru_rows = near["j"].astype(np.intp)
    along_px, across_px, angle_error_deg = _pair_offsets(det, tru, det_rows, tru_rows)
    along_rel = along_px / (ALONG_TOL_L * tru["length_px"][tru_rows])
    across_rel = across_px / (ACROSS_TOL_D * tru["diameter_px"][tru_rows])
    angle_rel = angle_error_deg / ANGLE_TOL_DEG
    allowed = (np.abs(along_rel) <= 1.0) & (np.abs(across_rel) <= 1.0) & (np.abs(angle_rel) <= 1.0)
    cost = along_rel**2 + across_rel**2 + angle_rel**2
    return det_rows[allowed], tru_rows[allowed], cost[allowed]


def _assign(det_rows, tru_rows, cost, n_detected, n_truth):
    """One-to-one assignment with the most pairs, then the least cost, component by component.

    The graph of allowed pairs falls apart into small connected components; each is solved on
    its own dense cost matrix, where a pair that is not allowed costs more than all allowed
    pairs of the component together (so the assignment first maximises the number of pairs).
    """
    n_nodes = n_detected + n_truth
    graph = coo_matrix((np.ones(len(cost)), (det_rows, n_detected + tru_rows)), shape=(n_nodes, n_nodes))
    _, label = connected_components(graph, directed=False)
    component = label[det_rows]
    order = np.argsort(component, kind="stable")
    bounds = np.flatnonzero(np.diff(component[order])) + 1
    matched_det, matched_tru = [], []
    for group in np.split(order, bounds):
        if len(group) == 0:
            continue
        rows, row_of = np.unique(det_rows[group], return_inverse=True)
        cols, col_of = np.unique(tru_rows[group], return_inverse=True)
        forbidden = 3.0 * len(group) + 1.0
        dense = np.full((len(rows), len(cols)), forbidden)
        dense[row_of, col_of] = cost[group]
        pick_row, pick_col = linear_sum_assignment(dense)
        real = dense[pick_row, pick_col] < forbidden
        matched_det.append(rows[pick_row[real]])
        matched_tru.append(cols[pick_col[real]])
    if not matched_det:
        return np.empty(0, np.intp), np.empty(0, np.intp)
    matched_det = np.concatenate(matched_det)
    matched_tru = np.concatenate(matched_tru)
    by_truth = np.argsort(matched_tru)
    return matched_det[by_truth], matched_tru[by_truth]


def match_rods(detected, truth):
    """Match detected rods to truth rods one to one.

    Parameters
    ----------
    detected : pandas.DataFrame
        Detections with ``x_px``, ``y_px``, ``angle_deg``, ``length_px``.
    truth : pandas.DataFrame
        Ground truth with ``x_px``, ``y_px``, ``angle_deg``, ``length_px``, ``diameter_px``.

    Returns
    -------
    Matching
        The pairs (row positions) and their errors.

    Raises
    ------
    InputError
        A table is not a DataFrame, lacks a column, or holds a non-finite value.
    """
    det = _columns(detected, DETECTED_COLUMNS, "detected rods")
    tru = _columns(truth, TRUTH_COLUMNS, "truth rods")
    n_detected, n_truth = len(detected), len(truth)
    if n_detected and n_truth:
        det_rows, tru_rows = _assign(*_candidate_pairs(det, tru), n_detected, n_truth)
    else:
        det_rows = tru_rows = np.empty(0, np.intp)
    along_px, across_px, angle_error_deg = _pair_offsets(det, tru, det_rows, tru_rows)
    diameter_px = tru["diameter_px"][tru_rows]
    return Matching(
        detected_index=det_rows,
        truth_index=tru_rows,
        n_detected=n_detected,
        n_truth=n_truth,
        angle_error_deg=angle_error_deg,
        along_error_d=along_px / diameter_px,
        across_error_d=across_px / diameter_px,
        length_error=det["length_px"][det_rows] / tru["length_px"][tru_rows] - 1.0,
    )


def _rms(values):
    return float(np.sqrt(np.mean(np.square(values)))) if len(values) else float("nan")


def detection_scores(detected, truth, matching=None):
    """Score a detection against ground truth.

    Parameters
    ----------
    detected, truth : pandas.DataFrame
        As for :func:`match_rods`.
    matching : Matching, optional
        A matching of these two tables already computed; computed here if not given.

    Returns
    -------
    dict
        ``n_detected``, ``n_truth``, ``n_matched``;
        ``precision`` (matched / detected; NaN with no detections),
        ``recall`` (matched / truth; NaN with no truth rods),
        ``f1`` (2 matched / (detected + truth), their harmonic mean; NaN when both are empty);
        over the matched pairs: ``angle_rmse_deg``, ``centre_rmse_d`` (centre distance in truth
        diameters), ``median_length_error`` (relative and **signed**: median of
        detected / truth length - 1) and ``median_abs_length_error`` (median of its absolute
        value); and ``q_error``: Q = <cos 2 theta> of all detections minus that of all truth rods.
        Figures over an empty set are NaN.
    """
    if matching is None:
        matching = match_rods(detected, truth)
    n_det, n_tru, n_match = matching.n_detected, matching.n_truth, matching.n_matched
    has_pairs = n_match > 0
    return {
        "n_detected": n_det,
        "n_truth": n_tru,
        "n_matched": n_match,
        "precision": n_match / n_det if n_det else float("nan"),
        "recall": n_match / n_tru if n_tru else float("nan"),
        "f1": 2.0 * n_match / (n_det + n_tru) if n_det + n_tru else float("nan"),
        "angle_rmse_deg": _rms(matching.angle_error_deg),
        "centre_rmse_d": _rms(np.hypot(matching.along_error_d, matching.across_error_d)),
        "median_length_error": float(np.median(matching.length_error)) if has_pairs else float("nan"),
        "median_abs_length_error": float(np.median(np.abs(matching.length_error))) if has_pairs else float("nan"),
        "q_error": order_parameter_of_angles(detected["angle_deg"])[0] - order_parameter_of_angles(truth["angle_deg"])[0],
    }
