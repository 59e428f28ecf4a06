"""Matching detections to truth: hand-built tables with known answers."""

import numpy as np
import pandas as pd
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import maximum_bipartite_matching

from rodsim.errors import InputError
from rodvision.detection.matching import detection_scores, match_rods

D_PX = 4.0
L_PX = 48.0


def _rods(x_px, y_px, angle_deg, length_px=L_PX, diameter_px=D_PX):
    n = len(x_px)
    return pd.DataFrame(
        {
            "x_px": np.asarray(x_px, float),
            "y_px": np.asarray(y_px, float),
            "angle_deg": np.broadcast_to(np.asarray(angle_deg, float), n).copy(),
            "length_px": np.broadcast_to(np.asarray(length_px, float), n).copy(),
            "diameter_px": np.broadcast_to(np.asarray(diameter_px, float), n).copy(),
        }
    )


def _shifted(rod, along_px, across_px, d_angle_deg=0.0):
    """A copy of a one-rod table moved along and across the rod's own axis (as seen)."""
    theta = np.deg2rad(rod["angle_deg"].iloc[0])
    along_dir = np.array([np.cos(theta), -np.sin(theta)])  # pixels, y down
    across_dir = np.array([np.sin(theta), np.cos(theta)])
    offset = along_px * along_dir + across_px * across_dir
    return rod.assign(
        x_px=rod["x_px"] + offset[0], y_px=rod["y_px"] + offset[1], angle_deg=rod["angle_deg"] + d_angle_deg
    )


def test_identical_tables_match_perfectly():
    truth = _rods([10, 100, 200], [50, 60, 70], [0.0, 45.0, -80.0])
    scores = detection_scores(truth, truth)
    assert (scores["n_matched"], scores["precision"], scores["recall"], scores["f1"]) == (3, 1.0, 1.0, 1.0)
    assert scores["angle_rmse_deg"] == 0.0 and scores["centre_rmse_d"] == 0.0 and scores["q_error"] == 0.0


@pytest.mark.parametrize("angle_deg", [0.0, 30.0, -60.0, 90.0])
@pytest.mark.parametrize(
    "along_l, across_d, d_angle_deg, matches",
    [
        (0.24, 0.0, 0.0, True),
        (0.26, 0.0, 0.0, False),
        (0.0, 0.74, 0.0, True),
        (0.0, 0.76, 0.0, False),
        (-0.2, -0.7, 4.9, True),
        (0.0, 0.0, 5.1, False),
        (0.0, 0.0, -5.1, False),
    ],
)
def test_tolerances_are_measured_in_the_truth_rods_frame(angle_deg, along_l, across_d, d_angle_deg, matches):
    truth = _rods([300.0], [200.0], angle_deg)
    detected = _shifted(truth, along_l * L_PX, across_d * D_PX, d_angle_deg)
    matching = match_rods(detected, truth)
    assert matching.n_matched == int(matches)
    if matches:
        np.testing.assert_allclose(matching.along_error_d, along_l * L_PX / D_PX, atol=1e-9)
        np.testing.assert_allclose(matching.across_error_d, across_d, atol=1e-9)


def test_along_means_along_the_rod_as_seen():
    """A rod at 90 degrees is vertical: a shift of 0.2 L in y is along it, 0.2 L in x is not."""
    truth = _rods([300.0], [200.0], 90.0)
    assert match_rods(truth.assign(y_px=200.0 + 0.2 * L_PX), truth).n_matched == 1
    assert match_rods(truth.assign(x_px=300.0 + 0.2 * L_PX), truth).n_matched == 0


def test_angles_wrap_at_180_degrees():
    truth = _rods([50.0], [50.0], 88.0)
    detected = truth.assign(angle_deg=-89.0)  # 3 degrees away through the vertical
    matching = match_rods(detected, truth)
    assert matching.n_matched == 1
    np.testing.assert_allclose(matching.angle_error_deg, 3.0)


def test_one_to_one_two_detections_of_one_rod_count_once():
    truth = _rods([100.0], [100.0], 0.0)
    detected = pd.concat([truth, _shifted(truth, 1.0, 0.5)], ignore_index=True)
    scores = detection_scores(detected, truth)
    assert (scores["n_matched"], scores["precision"], scores["recall"]) == (1, 0.5, 1.0)
    assert scores["centre_rmse_d"] == 0.0  # the exact copy is the cheaper pair


def test_assignment_maximises_pairs_where_greedy_nearest_would_not():
    """d0 is nearest to t0 but also fits t1; d1 fits only t0. The best matching pairs d0-t1, d1-t0."""
    truth = _rods([100.0, 100.0 + 0.4 * L_PX], [100.0, 100.0], 0.0)
    detected = _rods([100.0 + 0.15 * L_PX, 100.0 - 0.2 * L_PX], [100.0, 100.0], 0.0)
    matching = match_rods(detected, truth)
    assert matching.n_matched == 2
    assert dict(zip(matching.truth_index.tolist(), matching.detected_index.tolist())) == {0: 1, 1: 0}


def test_error_figures_have_their_known_values():
    truth = _rods(np.arange(10) * 100.0, np.full(10, 50.0), 0.0)
    detected = truth.assign(
        y_px=truth["y_px"] + 0.1 * D_PX,  # 0.1 D across every rod
        angle_deg=np.where(np.arange(10) % 2, 2.0, -2.0),  # 2 degrees off, alternating sign
        length_px=truth["length_px"] * 1.02,
    )
    scores = detection_scores(detected, truth)
    assert scores["n_matched"] == 10
    assert scores["centre_rmse_d"] == pytest.approx(0.1)
    assert scores["angle_rmse_deg"] == pytest.approx(2.0)
    assert scores["median_length_error"] == pytest.approx(0.02)
    assert scores["median_abs_length_error"] == pytest.approx(0.02)
    assert scores["q_error"] == pytest.approx(np.cos(np.deg2rad(4.0)) - 1.0)


def test_q_error_counts_unmatched_detections_too():
    truth = _rods([100.0, 300.0], [100.0, 100.0], 0.0)  # Q = 1
    detected = pd.concat([truth, _rods([500.0], [100.0], 90.0)], ignore_index=True)  # Q = (1 + 1 - 1) / 3
    scores = detection_scores(detected, truth)
    assert scores["precision"] == pytest.approx(2 / 3)
    assert scores["f1"] == pytest.approx(2 * 2 / 5)
    assert scores["q_error"] == pytest.approx(1 / 3 - 1)


def test_empty_tables_give_zero_counts_and_nan_figures():
    truth = _rods([100.0], [100.0], 0.0)
    scores = detection_scores(truth.iloc[:0], truth)
    assert (scores["n_detected"], scores["n_matched"], scores["recall"], scores["f1"]) == (0, 0, 0.0, 0.0)
    assert np.isnan(scores["precision"]) and np.isnan(scores["angle_rmse_deg"])
    assert match_rods(truth, truth.iloc[:0]).unmatched_detected.tolist() == [0]


def test_bad_tables_raise_input_errors():
    truth = _rods([100.0], [100.0], 0.0)
    with pytest.raises(InputError, match="detected rods: missing column"):
        match_rods(truth.drop(columns="angle_deg"), truth)
    with pytest.raises(InputError, match="truth rods: column x_px"):
        match_rods(truth, truth.assign(x_px=np.nan))
    with pytest.raises(InputError, match="DataFrame"):
        match_rods([1, 2], truth)


def test_random_crowd_pair_count_equals_an_independent_maximum_matching():
    """Dense random rods: the pair count equals scipy's maximum bipartite matching of a brute-force graph."""
    rng = np.random.default_rng(3)
    n = 300
    truth = _rods(rng.uniform(0, 100, n), rng.uniform(0, 100, n), rng.uniform(-10, 10, n))
    detected = _rods(rng.uniform(0, 100, n), rng.uniform(0, 100, n), rng.uniform(-10, 10, n))
    # The allowed-pair graph by brute force, offsets turned into each truth rod's frame with complex numbers (y up).
    offset = (detected["x_px"].to_numpy()[:, None] - truth["x_px"].to_numpy()[None, :]) - 1j * (
        detected["y_px"].to_numpy()[:, None] - truth["y_px"].to_numpy()[None, :]
    )
    in_frame = offset * np.exp(-1j * np.deg2rad(truth["angle_deg"].to_numpy()))[None, :]
    d_angle = np.abs((detected["angle_deg"].to_numpy()[:, None] - truth["angle_deg"].to_numpy()[None, :] + 90) % 180 - 90)
    allowed = (np.abs(in_frame.real) <= 0.25 * L_PX) & (np.abs(in_frame.imag) <= 0.75 * D_PX) & (d_angle <= 5.0)
    assert allowed.sum() > 1.5 * n  # the crowd is dense enough for real choices
    best = int((maximum_bipartite_matching(csr_matrix(allowed), perm_type="column") >= 0).sum())
    assert 0.5 * n < best < n
    matching = match_rods(detected, truth)
    assert matching.n_matched == best
    assert allowed[matching.detected_index, matching.truth_index].all()


def test_two_thousand_rods_match_their_jittered_copies():
    rng = np.random.default_rng(7)
    n = 2000
    truth = _rods(rng.uniform(0, 3000, n), rng.uniform(0, 3000, n), rng.uniform(-90, 90, n))
    detected = truth.assign(
        x_px=truth["x_px"] + rng.normal(0, 0.2, n),
        y_px=truth["y_px"] + rng.normal(0, 0.2, n),
        angle_deg=truth["angle_deg"] + rng.normal(0, 0.5, n),
    ).sample(frac=1.0, random_state=1)
    scores = detection_scores(detected, truth)
    assert scores["n_matched"] == n
    assert scores["centre_rmse_d"] == pytest.approx(0.2 * np.sqrt(2) / D_PX, rel=0.1)
