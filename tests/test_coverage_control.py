"""Tests of the coverage-control numerics (``cocogames.models.coverage_control``).

Each test names its oracle: a closed form, a hand-computed layout, an independent library
(``scipy.spatial.Voronoi``), or an identity of the paper's Lyapunov proof.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import Voronoi

from cocogames.models import coverage_control as cc


def square_grid(side: float, h: float, origin=(0.0, 0.0)) -> np.ndarray:
    """Centres of the ``h``-cells tiling the square ``origin + [0, side]^2``."""
    c = (np.arange(int(round(side / h))) + 0.5) * h
    gx, gy = np.meshgrid(c, c, indexing="xy")
    return np.column_stack([gx.ravel(), gy.ravel()]) + np.asarray(origin)


# --- masses, centroids, cost -----------------------------------------------------------------

def test_uniform_square_mass_is_area_and_centroid_is_centre():
    """Oracle: for a uniform density 1 on a square, M = area and C = the square's centre."""
    cells = square_grid(20.0, 2.0)
    owner = cc.voronoi_assign(cells, np.array([[3.0, 17.0]]))
    M, L, C = cc.cell_moments(cells, np.ones(len(cells)), owner, 1, 4.0)
    assert M[0] == pytest.approx(400.0)
    np.testing.assert_allclose(C[0], [10.0, 10.0], atol=1e-12)
    np.testing.assert_allclose(L[0], [4000.0, 4000.0], rtol=1e-12)


def test_two_robots_split_a_uniform_square_into_halves():
    """Oracle: two robots mirrored about x = 10 own the halves: M = 200 m², C = half centres."""
    cells = square_grid(20.0, 2.0)
    robots = np.array([[4.0, 12.0], [16.0, 12.0]])
    owner = cc.voronoi_assign(cells, robots)
    M, _, C = cc.cell_moments(cells, np.ones(len(cells)), owner, 2, 4.0)
    np.testing.assert_allclose(M, [200.0, 200.0])
    np.testing.assert_allclose(C, [[5.0, 10.0], [15.0, 10.0]], atol=1e-12)


def test_empty_cell_has_zero_mass_and_nan_centroid():
    """Oracle: a robot nearer to no cell centre owns nothing (M = 0, C undefined)."""
    cells = square_grid(10.0, 1.0)
    robots = np.array([[5.0, 5.0], [100.0, 100.0]])
    owner = cc.voronoi_assign(cells, robots)
    M, _, C = cc.cell_moments(cells, np.ones(len(cells)), owner, 2, 1.0)
    assert M[1] == 0.0 and np.all(np.isnan(C[1]))


def test_per_robot_densities_use_each_robots_own_estimate():
    """Oracle: with row i of the densities = robot i's own, M_i only sees its row on V_i."""
    cells = square_grid(20.0, 2.0)
    robots = np.array([[4.0, 12.0], [16.0, 12.0]])
    owner = cc.voronoi_assign(cells, robots)
    dens = np.vstack([np.full(len(cells), 2.0), np.full(len(cells), 3.0)])
    M, _, _ = cc.cell_moments(cells, dens, owner, 2, 4.0)
    np.testing.assert_allclose(M, [400.0, 600.0])


def test_locational_cost_of_centred_robot_on_uniform_square_matches_midpoint_rule():
    """Oracle: closed form. For side a and cells h, the midpoint sum of 1/2 |q - c|^2 h^2 is
    1/2 (a^4 / 6 - a^2 h^2 / 6) (the exact a^4/6 less the midpoint rule's h^2/12 per axis)."""
    a, h = 20.0, 2.0
    cells = square_grid(a, h)
    H = cc.locational_cost(cells, np.ones(len(cells)), np.array([[10.0, 10.0, 20.0]]), h * h)
    assert H == pytest.approx(0.5 * (a ** 4 / 6 - a * a * h * h / 6), rel=1e-12)


def test_gaussian_density_peak_one_and_level():
    """Oracle: exp(-maha/2); peak 1 at the mean, exp(-1/2) one std along a principal axis."""
    mean, cov = np.array([3.0, -1.0]), np.diag([4.0, 9.0])
    q = np.array([[3.0, -1.0], [5.0, -1.0], [3.0, 2.0]])
    np.testing.assert_allclose(cc.gaussian_density(q, mean, cov),
                               [1.0, np.exp(-0.5), np.exp(-0.5)], rtol=1e-12)


# --- basis functions -------------------------------------------------------------------------

def test_basis_centres_span_the_box_with_width_times_spacing():
    """Oracle: the grid the docstring describes: corners on the box, sigma = width * spacing."""
    b = cc.GaussianBasis.over_box([0.0, 0.0], [40.0, 20.0], 5, 0.75)
    assert b.size == 25
    np.testing.assert_allclose(b.centres.min(axis=0), [0.0, 0.0])
    np.testing.assert_allclose(b.centres.max(axis=0), [40.0, 20.0])
    np.testing.assert_allclose(b.sigma, [7.5, 3.75])
    k = b(np.array([[0.0, 0.0], [7.5, 0.0]]))
    assert k[0, 0] == pytest.approx(1.0)
    assert k[1, 0] == pytest.approx(np.exp(-0.5))


def test_roi_basis_lies_on_the_principal_axes():
    """Oracle: the centre of the middle function is mu and the outer ones lie on the ellipse's
    principal axes at +- sqrt(chi2 lambda_k), so their Mahalanobis radius is chi2."""
    from cocogames.models.roi import Roi
    rng = np.random.default_rng(1)
    roi = Roi.from_ue_positions(rng.normal(size=(6, 2)) * [50.0, 20.0] + [10.0, -5.0])
    b = cc.GaussianBasis.for_roi(roi, 5, 0.75)
    np.testing.assert_allclose(b.centres[12], roi.mean, atol=1e-9)
    inv = np.linalg.inv(roi.cov)
    for j in (2, 10, 14, 22):  # axis ends of the middle row and column
        d = b.centres[j] - roi.mean
        assert d @ inv @ d == pytest.approx(roi.threshold, rel=1e-9)


# --- shared Voronoi edges --------------------------------------------------------------------

def test_two_robots_share_the_bisector_across_a_square():
    """Oracle (hand computed): robots at (-1, 0), (1, 0) in [-5, 5]^2 share x = 0: 10 m."""
    box = cc.BoxRegion(np.array([-5.0, -5.0]), np.array([5.0, 5.0]))
    L = cc.shared_edge_lengths(np.array([[-1.0, 0.0], [1.0, 0.0]]), box)
    np.testing.assert_allclose(L, [[0.0, 10.0], [10.0, 0.0]])


def test_offset_pair_bisector_is_clipped_by_the_square():
    """Oracle (hand computed): robots at (0, 0), (2, 2) in [-1, 3]^2: the bisector x + y = 2
    runs from (3, -1) to (-1, 3), length 4 sqrt 2."""
    box = cc.BoxRegion(np.array([-1.0, -1.0]), np.array([3.0, 3.0]))
    L = cc.shared_edge_lengths(np.array([[0.0, 0.0], [2.0, 2.0]]), box)
    assert L[0, 1] == pytest.approx(4.0 * np.sqrt(2.0))


def test_four_robots_on_a_square_share_half_sides_and_diagonals_share_nothing():
    """Oracle (hand computed): robots at (+-1, +-1) in [-2, 2]^2: the Voronoi cells are the four
    quadrants; side neighbours share 2 m, diagonal ones only the centre point (0 m)."""
    p = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    L = cc.shared_edge_lengths(p, cc.BoxRegion(np.array([-2.0, -2.0]), np.array([2.0, 2.0])))
    expect = np.array([[0, 2, 0, 2], [2, 0, 2, 0], [0, 2, 0, 2], [2, 0, 2, 0]], dtype=float)
    np.testing.assert_allclose(L, expect, atol=1e-12)


def test_collinear_robots_share_parallel_edges():
    """Oracle (hand computed; Qhull cannot build this diagram): three robots on a line in
    [-5, 5]^2 share two full-height edges; the outer two are not neighbours."""
    p = np.array([[-2.0, 0.0], [0.0, 0.0], [2.0, 0.0]])
    L = cc.shared_edge_lengths(p, cc.BoxRegion(np.array([-5.0, -5.0]), np.array([5.0, 5.0])))
    np.testing.assert_allclose(L, [[0, 10, 0], [10, 0, 10], [0, 10, 0]], atol=1e-12)


def test_bisector_clipped_to_an_ellipse():
    """Oracle (closed form): robots at (-1, 0), (1, 0); the ellipse x^2/16 + y^2/4 <= 5.991
    meets x = 0 over |y| <= 2 sqrt(5.991)."""
    region = cc.EllipseRegion(np.zeros(2), np.diag([16.0, 4.0]), 5.991)
    L = cc.shared_edge_lengths(np.array([[-1.0, 0.0], [1.0, 0.0]]), region)
    assert L[0, 1] == pytest.approx(4.0 * np.sqrt(5.991))


def test_edge_lengths_match_scipy_voronoi_for_interior_ridges():
    """Oracle: ``scipy.spatial.Voronoi`` (Qhull). For a robot ringed by others, its ridges are
    finite segments well inside a large box, so their lengths are the Voronoi edge lengths."""
    rng = np.random.default_rng(7)
    ang = np.sort(rng.uniform(0, 2 * np.pi, 7))
    ring = np.column_stack([np.cos(ang), np.sin(ang)]) * rng.uniform(8, 12, 7)[:, None]
    pts = np.vstack([[0.3, -0.2], ring])
    vor = Voronoi(pts)
    L = cc.shared_edge_lengths(pts, cc.BoxRegion(np.array([-1e3, -1e3]), np.array([1e3, 1e3])))
    checked = 0
    for (a, b), verts in zip(vor.ridge_points, vor.ridge_vertices):
        if 0 not in (a, b) or -1 in verts:
            continue
        va, vb = vor.vertices[verts]
        assert L[a, b] == pytest.approx(np.linalg.norm(va - vb), rel=1e-9)
        checked += 1
    assert checked >= 3
    assert np.allclose(L, L.T) and np.all(np.diag(L) == 0)


def test_coincident_robots_share_no_edge():
    """Oracle: the bisector of two coincident robots is undefined; the function reports 0."""
    L = cc.shared_edge_lengths(np.array([[1.0, 1.0], [1.0, 1.0]]),
                               cc.BoxRegion(np.array([0.0, 0.0]), np.array([2.0, 2.0])))
    assert L[0, 1] == 0.0


# --- the adaptation law ----------------------------------------------------------------------

def test_F_term_cancels_the_centroid_error_term():
    """Oracle: the paper's Lyapunov identity F_i a_i = G_i^T K (C_hat_i - p_i), with
    G_i = sum_{V_i} (q - p_i) K(q)^T A and C_hat_i computed here by direct sums."""
    rng = np.random.default_rng(3)
    cells = square_grid(60.0, 3.0, origin=(-30.0, -30.0))
    basis = cc.GaussianBasis.over_box([-30.0, -30.0], [30.0, 30.0], 3, 1.0)
    kc = basis(cells)
    robots = rng.uniform(-20, 20, size=(4, 2))
    a_hat = rng.uniform(0.1, 1.0, size=(4, basis.size))
    owner = cc.voronoi_assign(cells, robots)
    gain, area = 0.7, 9.0
    F, M_hat, C_hat = cc.adaptation_terms(cells, kc, robots, a_hat, owner, area, gain)
    for i in range(4):
        mine = owner == i
        phi = kc[mine] @ a_hat[i]
        C_direct = (cells[mine] * phi[:, None]).sum(0) / phi.sum()
        G = ((cells[mine] - robots[i])[:, :, None] * kc[mine][:, None, :]).sum(0) * area
        np.testing.assert_allclose(C_hat[i], C_direct, rtol=1e-10)
        assert M_hat[i] == pytest.approx(phi.sum() * area)
        np.testing.assert_allclose(F[i] @ a_hat[i], G.T @ (gain * (C_direct - robots[i])),
                                   rtol=1e-9, atol=1e-9)
        assert np.all(np.linalg.eigvalsh(F[i]) >= -1e-9 * np.abs(F[i]).max())  # PSD


def test_rate_has_every_term():
    """Oracle: the formula term by term, with hand-built F, Lambda, lambda and l."""
    a = np.array([[1.0, 2.0], [3.0, 5.0]])
    F = np.array([np.eye(2), 2 * np.eye(2)])
    Lam = np.array([[[1.0, 0.0], [0.0, 0.0]], [[0.0, 0.0], [0.0, 1.0]]])
    lam = np.array([[0.5, 0.0], [0.0, 1.0]])
    l = np.array([[0.0, 4.0], [4.0, 0.0]])
    got = cc.adaptation_rate_pre(a, F, Lam, lam, l, gamma=10.0, zeta=0.5)
    expect = np.array([
        -np.array([1.0, 2.0]) - 10.0 * (np.array([1.0, 0.0]) - [0.5, 0.0]) - 0.5 * 4 * (a[0] - a[1]),
        -np.array([6.0, 10.0]) - 10.0 * (np.array([0.0, 5.0]) - [0.0, 1.0]) - 0.5 * 4 * (a[1] - a[0]),
    ])
    np.testing.assert_allclose(got, expect)
    no_consensus = cc.adaptation_rate_pre(a, F, Lam, lam, None, gamma=10.0, zeta=0.5)
    np.testing.assert_allclose(no_consensus - got, 0.5 * 4 * np.array([a[0] - a[1], a[1] - a[0]]))


def test_projection_stops_only_components_at_the_floor_moving_down():
    """Oracle: the I_proj definition: zero the rate where a <= a_min and rate < 0 only."""
    a = np.array([[0.1, 0.1, 0.5, 0.5]])
    pre = np.array([[-1.0, 2.0, -3.0, 4.0]])
    np.testing.assert_allclose(cc.project_rate(a, pre, 0.1), [[0.0, 2.0, -3.0, 4.0]])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_integration_keeps_estimates_above_a_min(seed):
    """Oracle: the projection's invariant a_hat >= a_min, under a data term that pulls hard
    below it (lambda = negative measurements) and random consensus weights."""
    rng = np.random.default_rng(seed)
    n, m, a_min = 4, 6, 0.05
    a = rng.uniform(a_min, 1.0, size=(n, m))
    X = rng.normal(size=(n, m, m))
    F = np.einsum("ijk,ilk->ijl", X, X)
    Lam = np.einsum("ijk,ilk->ijl", X, X)
    lam = -10.0 * rng.uniform(1, 2, size=(n, m))
    l = rng.uniform(0, 3, size=(n, n))
    l = np.triu(l, 1) + np.triu(l, 1).T
    for _ in range(50):
        a, steps = cc.integrate_adaptation(a, F, Lam, lam, l, gamma=1.0, zeta=0.3,
                                           adapt_gain=0.5, a_min=a_min, h=0.1)
        assert a.min() >= a_min and steps >= 1
    assert np.isclose(a.min(), a_min)  # the floor was reached and held


def test_consensus_alone_decays_the_disagreement_exponentially():
    """Oracle (closed form): with F = Lambda = 0, two robots sharing an edge l obey
    d(a_1 - a_2)/dt = -2 Gamma zeta l (a_1 - a_2), so the difference decays as
    exp(-2 Gamma zeta l t) and the mean is conserved."""
    a0 = np.array([[2.0, 1.0], [1.0, 3.0]])
    zeros = np.zeros((2, 2, 2))
    l = np.array([[0.0, 5.0], [5.0, 0.0]])
    gamma_, zeta, T, h = 0.04, 0.1, 2.0, 0.001
    adapt_gain = 1.0                               # decay rate 2 * 1 * 0.1 * 5 = 1 / s
    a = a0.copy()
    for _ in range(int(round(T / h))):
        a, _ = cc.integrate_adaptation(a, zeros, zeros, np.zeros((2, 2)), l, gamma=gamma_,
                                       zeta=zeta, adapt_gain=adapt_gain, a_min=0.01, h=h)
    rate = 2 * adapt_gain * zeta * 5.0
    # explicit Euler with h * rate = 1e-3 over 2000 steps: relative error ~ T rate^2 h / 2 = 1e-3
    np.testing.assert_allclose(a[0] - a[1], (a0[0] - a0[1]) * np.exp(-rate * T), rtol=3e-3)
    np.testing.assert_allclose(a.mean(axis=0), a0.mean(axis=0), rtol=1e-12)


def test_data_term_alone_converges_to_the_least_squares_fit():
    """Oracle: with F = 0 and no consensus the law is a_dot = -Gamma gamma (Lambda a - lambda),
    whose rest point (Lambda positive definite, fit above a_min) is Lambda^-1 lambda."""
    rng = np.random.default_rng(5)
    X = rng.normal(size=(1, 3, 3))
    Lam = np.einsum("ijk,ilk->ijl", X, X) + np.eye(3)
    a_true = np.array([[0.4, 0.7, 0.9]])
    lam = np.einsum("ijk,ik->ij", Lam, a_true)
    a = np.full((1, 3), 0.01)
    for _ in range(400):
        a, _ = cc.integrate_adaptation(a, np.zeros((1, 3, 3)), Lam, lam, None, gamma=1.0,
                                       zeta=0.0, adapt_gain=1.0, a_min=0.01, h=0.1)
    np.testing.assert_allclose(a, a_true, atol=1e-6)


def test_the_first_points_cell_is_voronoi_assigns_bit_for_bit():
    """Oracle: :func:`voronoi_assign` (the ``[R, n]`` argmin). The cells of point 0 are the
    same, ties included: points on a lattice of the cells' pitch, so that many cells are
    equidistant from two or four points (ties go to point 0), points on top of each other, one
    point alone (every cell), random layouts in 2D and 3D positions, and layouts where the
    kernel stops trying points at twice a cell's distance (a tie exactly there; rings)."""
    rng = np.random.default_rng(3)
    g = np.arange(-20.0, 20.0, 1.0) + 0.5
    cells = np.column_stack([a.ravel() for a in np.meshgrid(g, g)])
    cases = [np.array([[0.0, 0.0]]),
             np.array([[0.0, 0.0], [0.0, 0.0], [3.0, 0.0]]),
             np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 2.0], [-2.0, 0.0], [0.0, -2.0]]),
             np.array([[1.0, 1.0], [3.0, 1.0], [1.0, 3.0], [3.0, 3.0], [-1.0, -1.0]])]
    cases += [rng.integers(-10, 10, (int(k), 2)).astype(float) for k in rng.integers(2, 40, 20)]
    cases += [rng.normal(0, 8, (int(k), 3)) for k in rng.integers(2, 40, 20)]
    # the cut at twice a cell's distance: a point exactly 2 d from point 0 behind a cell at
    # d (a tie: the cell stays point 0's), and rings of far points, past which the cells
    # near point 0 stop being tried
    cases += [np.array([[0.5, 0.5], [4.5, 0.5], [0.5, 8.5], [-7.5, -7.5]])]
    ring = np.linspace(0, 2 * np.pi, 60, endpoint=False)
    cases += [np.vstack([[c], c + r * np.column_stack([np.cos(ring), np.sin(ring)])])
              for c, r in ((np.array([0.0, 0.0]), 30.0), (np.array([3.25, -2.5]), 12.0),
                           (np.array([19.5, 19.5]), 5.0))]
    ties = 0
    for pts in cases:
        want = cc.voronoi_assign(cells, pts) == 0
        np.testing.assert_array_equal(cc.voronoi_cell_of_first(cells, pts), want)
        d2 = ((cells[:, None, :] - pts[None, :, :2]) ** 2).sum(-1)
        ties += int(((d2[:, 1:] == d2[:, :1]) & want[:, None]).any(axis=1).sum())
    assert ties > 0  # the lattice cases hold cells that point 0 wins on a tie
    assert cc.voronoi_cell_of_first(cells, cases[0]).all()


@pytest.mark.golden
def test_masked_moments_are_numpys_floats_bit_for_bit():
    """Oracle: numpy itself. masked_moments gives exactly ``density[mask].sum()`` and
    ``(cells[mask] * density[mask, None]).sum(axis=0)`` (numpy's pairwise sum and its running
    sums per axis), over masks from empty to 60 000 cells (past numpy's 8-term and 128-term
    blocks) and densities over 30 decades, so Lloyd's centroids from it are the same."""
    rng = np.random.default_rng(11)
    sizes = [0, 1, 7, 8, 9, 127, 128, 129, 255, 256, 1000, 8191, 8192, 8193, 60_000]
    for trial in range(400):
        R = sizes[trial] if trial < len(sizes) else int(rng.integers(1, 20_000))
        cells = rng.normal(0.0, 1000.0, (R, 2)) * rng.choice([1e-3, 1.0, 1e3])
        phi = rng.random(R) ** rng.choice([1, 8]) * 10.0 ** rng.integers(-30, 1)
        mask = (np.ones(R, bool) if trial < len(sizes) else rng.random(R) < rng.random())
        total, lx, ly = cc.masked_moments(cells, phi, mask)
        want = (cells[mask] * phi[mask, None]).sum(axis=0)
        assert (total, lx, ly) == (phi[mask].sum(), want[0], want[1]), (trial, R)
