"""ROI: invariants of the discretised concentration ellipse."""

import numpy as np
import pytest
from scipy.stats import chi2

from cocogames.models.roi import Roi


def test_weights_sum_to_one_and_cells_inside(small_roi):
    """Invariants: p(r) sums to 1, and every cell centre satisfies the ellipse inequality."""
    roi = small_roi
    assert roi.weights.sum() == pytest.approx(1.0)
    assert (roi.weights > 0).all()
    d = roi.cells - roi.mean
    maha = np.einsum("ri,ij,rj->r", d, np.linalg.inv(roi.cov), d)
    assert (maha <= chi2.ppf(0.95, 2) + 1e-9).all()
    assert roi.contains(roi.cells).all()


def test_covariance_is_sample_plus_floor():
    """Oracle: Sigma = sample covariance + sigma_min² I, computed with numpy directly."""
    ue = np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 20.0], [5.0, 5.0]])
    roi = Roi.from_ue_positions(ue, sigma_min=10.0)
    np.testing.assert_allclose(roi.cov, np.cov(ue.T) + 100.0 * np.eye(2))
    np.testing.assert_allclose(roi.mean, ue.mean(axis=0))


def test_cell_count_approximates_ellipse_area():
    """Oracle: the number of cells times the cell area approaches the ellipse area
    pi * chi2 * sqrt(det Sigma) (within 5% for an ellipse much larger than a cell)."""
    ue = np.random.default_rng(3).normal(size=(200, 2)) * [80.0, 40.0]
    roi = Roi.from_ue_positions(ue, cell_size=5.0)
    area = np.pi * chi2.ppf(0.95, 2) * np.sqrt(np.linalg.det(roi.cov))
    assert roi.n_cells * 25.0 == pytest.approx(area, rel=0.05)


def test_cells_lie_on_the_global_grid():
    """Invariant: centres sit at (k + 1/2) * cell_size, so ROIs of different stages align."""
    roi = Roi.from_ue_positions(np.array([[3.3, -7.1], [40.0, 12.0]]), cell_size=10.0)
    np.testing.assert_allclose((roi.cells / 10.0 - 0.5) % 1.0, 0.0, atol=1e-9)


def test_weights_peak_at_the_mean():
    """Oracle: p(r) ∝ N(r; mu, Sigma) is largest at the cell nearest the mean."""
    roi = Roi.from_ue_positions(np.array([[0.0, 0.0], [30.0, 10.0], [-20.0, 5.0]]))
    nearest = np.argmin(np.linalg.norm(roi.cells - roi.mean, axis=1))
    assert np.argmax(roi.weights) == nearest


@pytest.mark.parametrize("bad", [np.zeros((0, 2)), np.array([[np.nan, 0.0]])])
def test_bad_ue_positions_are_refused(bad):
    """Oracle: no UEs or NaN coordinates raise a ValueError."""
    with pytest.raises(ValueError):
        Roi.from_ue_positions(bad)
