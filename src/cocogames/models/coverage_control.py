"""Voronoi coverage control on a grid: the numerics of the ``lloyd`` and ``adaptive`` baselines.

Pure functions over arrays implementing Schwager, Rus, Slotine, "Decentralized, adaptive coverage
control for networked robots", IJRR 28(3), 2009 (SPEC §8), on the ROI's square cells:

* the Voronoi partition of the cells (:func:`voronoi_assign`), the mass ``M_i``, first moment
  ``L_i`` and centroid ``C_i`` of every cell (:func:`cell_moments`) and the locational cost
  ``H = sum_i int_{V_i} 1/2 |q - p_i|^2 phi(q) dq`` (:func:`locational_cost`);
* Gaussian basis functions ``K(q)`` over the ROI ellipse (principal frame) (:class:`GaussianBasis`);
* the lengths ``l_ij`` of the edges shared by Voronoi neighbours, from the geometric Voronoi
  diagram clipped to a convex region (:func:`shared_edge_lengths`);
* the adaptation law: ``F_i`` (:func:`adaptation_terms`), the pre-projection rate with the data
  term and the consensus term (:func:`adaptation_rate_pre`), the projection onto
  ``a >= a_min`` (:func:`project_rate`) and a stable explicit integrator
  (:func:`integrate_adaptation`).

Conventions: positions are metres in the ground plane, ``[.., 2]``; an integral over a Voronoi
cell ``V_i`` is the sum over the grid cells whose centre is nearest to robot ``i`` (ties go to
the lowest index), each weighted by the cell area ``A`` (m²). Densities ``phi`` are
dimensionless (the baselines use a Gaussian with peak 1). With these units
``M_i`` is in m², ``L_i`` in m³, ``H`` in m⁴.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

__all__ = [
    "gaussian_density",
    "voronoi_assign",
    "voronoi_cell_of_first",
    "masked_moments",
    "cell_moments",
    "locational_cost",
    "GaussianBasis",
    "BoxRegion",
    "EllipseRegion",
    "shared_edge_lengths",
    "adaptation_terms",
    "adaptation_rate_pre",
    "project_rate",
    "integrate_adaptation",
]


# --- densities and the Voronoi partition -----------------------------------------------------

def gaussian_density(q: np.ndarray, mean: np.ndarray, cov: np.ndarray) -> np.ndarray:
    """Unnormalised bivariate Gaussian ``exp(-1/2 (q - mu)^T Sigma^-1 (q - mu))`` (peak 1).

    Parameters
    ----------
    q : ``[..., 2]`` metres
    mean : ``[2]`` metres
    cov : ``[2, 2]`` m², symmetric positive definite

    Returns
    -------
    ``[...]`` dimensionless, in (0, 1].
    """
    d = np.asarray(q, dtype=float)[..., :2] - np.asarray(mean, dtype=float)
    inv = np.linalg.inv(np.asarray(cov, dtype=float))
    return np.exp(-0.5 * np.einsum("...i,ij,...j->...", d, inv, d))


def voronoi_assign(cells: np.ndarray, robots: np.ndarray) -> np.ndarray:
    """Index of the robot nearest to each cell centre (the grid Voronoi partition).

    Parameters
    ----------
    cells : ``[R, 2]`` metres
    robots : ``[n, 2]`` (or ``[n, 3]``; only x, y are used) metres

    Returns
    -------
    ``[R]`` int in ``0 .. n-1``; ties go to the lowest robot index.
    """
    c = np.asarray(cells, dtype=float)[:, :2]
    p = np.asarray(robots, dtype=float)[:, :2]
    d2 = ((c[:, None, :] - p[None, :, :]) ** 2).sum(axis=-1)
    return np.argmin(d2, axis=1)


def voronoi_cell_of_first(cells: np.ndarray, points: np.ndarray) -> np.ndarray:
    """``[R]`` bool: the cells of point 0's grid Voronoi cell, ``voronoi_assign(cells, points)
    == 0`` (ties go to point 0), without the ``[R, n]`` distance array: a cell is point 0's
    unless some other point is strictly nearer, and the other points are tried nearest to
    point 0 first, so a cell outside its Voronoi cell is usually ruled out by one of the first
    few (its Voronoi neighbours). A cell at distance ``d`` from point 0 stops being tried
    once the next point is ``2 d`` or more from point 0 (it is then at least ``d`` from the
    cell, so not strictly nearer; the cut is taken with a relative margin of 1e-6 on the
    squares, far above their rounding): a cell inside point 0's own cell costs its few
    Voronoi neighbours, not every point. The distances are the same floats as
    :func:`voronoi_assign`'s (``dx² + dy²``), so the cells are the same. With one point it is
    every cell."""
    c = np.ascontiguousarray(np.asarray(cells, dtype=float)[:, :2])
    p = np.ascontiguousarray(np.asarray(points, dtype=float)[:, :2])
    return _first_cell_kernel(c, p)


@njit(cache=True, nogil=True)
def _first_cell_kernel(cells, points):
    """:func:`voronoi_cell_of_first` on contiguous ``[R, 2]`` and ``[n, 2]`` arrays."""
    m = points.shape[0]
    x0, y0 = points[0, 0], points[0, 1]
    gap = np.empty(max(m - 1, 0))
    for j in range(1, m):
        gap[j - 1] = (points[j, 0] - x0) ** 2 + (points[j, 1] - y0) ** 2
    rank = np.argsort(gap, kind="mergesort")
    order = rank + 1
    reach = gap[rank]  # the squared distances from point 0, in the order tried
    out = np.ones(cells.shape[0], dtype=np.bool_)
    for r in range(cells.shape[0]):
        cx, cy = cells[r, 0], cells[r, 1]
        d0 = (cx - x0) ** 2 + (cy - y0) ** 2
        cut = 4.000004 * d0  # (2 d)^2 with the margin
        for k in range(order.shape[0]):
            if reach[k] > cut:
                break
            j = order[k]
            if (cx - points[j, 0]) ** 2 + (cy - points[j, 1]) ** 2 < d0:
                out[r] = False
                break
    return out


def masked_moments(cells: np.ndarray, density: np.ndarray,
                   mask: np.ndarray) -> tuple[float, float, float]:
    """``(sum phi, sum phi x, sum phi y)`` over the cells where ``mask`` holds, in one pass and
    without copying the cells out: the same floats as numpy's ``density[mask].sum()`` (numpy's
    own sum of the chosen densities, gathered in order) and ``(cells[mask] * density[mask,
    None]).sum(axis=0)`` (one running sum per axis, in cell order, as numpy reduces the
    leading axis), which ``tests/test_coverage_control.py`` checks bit for bit. Lloyd
    from beliefs takes one per UAV over the ROI's cells (n = 4000 in the city: 4000 masks of
    10^5 cells a stage), where the copies and numpy's calls were most of its stage."""
    c = np.ascontiguousarray(np.asarray(cells, dtype=float)[:, :2])
    phi = np.ascontiguousarray(np.asarray(density, dtype=float))
    chosen, lx, ly = _masked_moments_kernel(c, phi, np.ascontiguousarray(mask, dtype=np.bool_))
    return float(chosen.sum()), lx, ly


@njit(cache=True, nogil=True)
def _masked_moments_kernel(cells, phi, mask):
    """:func:`masked_moments` on contiguous ``[R, 2]``, ``[R]`` and ``[R]`` bool arrays: the
    chosen densities in order, and the two first moments."""
    k = 0
    for r in range(mask.shape[0]):
        if mask[r]:
            k += 1
    chosen = np.empty(k)
    lx = 0.0
    ly = 0.0
    j = 0
    for r in range(mask.shape[0]):
        if mask[r]:
            chosen[j] = phi[r]
            lx += cells[r, 0] * phi[r]
            ly += cells[r, 1] * phi[r]
            j += 1
    return chosen, lx, ly


def _own_density(density: np.ndarray, owner: np.ndarray) -> np.ndarray:
    """``phi_owner(r)(q_r)`` from a shared ``[R]`` density or per-robot ``[n, R]`` densities."""
    density = np.asarray(density, dtype=float)
    if density.ndim == 1:
        return density
    return density[owner, np.arange(owner.shape[0])]


def cell_moments(cells: np.ndarray, density: np.ndarray, owner: np.ndarray, n: int,
                 cell_area: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mass, first moment and centroid of every robot's Voronoi cell.

    ``M_i = int_{V_i} phi dq``, ``L_i = int_{V_i} q phi dq``, ``C_i = L_i / M_i``.

    Parameters
    ----------
    cells : ``[R, 2]`` metres
        Grid cell centres.
    density : ``[R]`` or ``[n, R]`` dimensionless
        One density for all robots, or robot ``i``'s own estimate in row ``i`` (the adaptive
        controller: each robot integrates its own ``phi_hat_i`` over its own cell).
    owner : ``[R]`` int
        The partition, from :func:`voronoi_assign`.
    n : int
        Number of robots.
    cell_area : float
        Area of one grid cell, m².

    Returns
    -------
    M : ``[n]`` m²
    L : ``[n, 2]`` m³
    C : ``[n, 2]`` metres; NaN for a robot whose cell holds no mass.
    """
    cells = np.asarray(cells, dtype=float)[:, :2]
    phi = _own_density(density, owner) * cell_area
    M = np.bincount(owner, weights=phi, minlength=n).astype(float)
    L = np.column_stack([np.bincount(owner, weights=phi * cells[:, k], minlength=n)
                         for k in range(2)])
    with np.errstate(invalid="ignore", divide="ignore"):
        C = np.where(M[:, None] > 0, L / M[:, None], np.nan)
    return M, L, C


def locational_cost(cells: np.ndarray, density: np.ndarray, robots: np.ndarray,
                    cell_area: float) -> float:
    """Locational cost ``H = sum_i int_{V_i} 1/2 |q - p_i|^2 phi(q) dq`` on the grid.

    Parameters
    ----------
    cells : ``[R, 2]`` metres
    density : ``[R]`` dimensionless
    robots : ``[n, 2]`` (or ``[n, 3]``) metres
    cell_area : float, m²

    Returns
    -------
    float, m⁴ (m² of area times m² of squared distance, for a dimensionless density).
    """
    c = np.asarray(cells, dtype=float)[:, :2]
    p = np.asarray(robots, dtype=float)[:, :2]
    d2 = ((c[:, None, :] - p[None, :, :]) ** 2).sum(axis=-1).min(axis=1)
    return float(0.5 * np.sum(d2 * np.asarray(density, dtype=float)) * cell_area)


# --- Gaussian basis functions ----------------------------------------------------------------

@dataclass(frozen=True)
class GaussianBasis:
    """Gaussian basis functions ``K_j(q) = exp(-1/2 sum_k ((R^T (q - c_j))_k / s_k)^2)`` (peak 1).

    The estimated density of robot ``i`` is ``phi_hat_i(q) = K(q)^T a_hat_i``. The functions
    share one frame ``R`` (axes as columns) and one standard deviation per axis of that frame.

    Attributes
    ----------
    centres : ``[m, 2]`` metres
    sigma : ``[2]`` metres
        Standard deviation along the frame's two axes.
    rotation : ``[2, 2]``
        Orthonormal frame (columns are the axes, in world coordinates); identity = x, y.
    """

    centres: np.ndarray
    sigma: np.ndarray
    rotation: np.ndarray = field(default_factory=lambda: np.eye(2))

    @classmethod
    def over_box(cls, lo, hi, per_axis: int, width: float, rotation=None,
                 origin=None) -> GaussianBasis:
        """``per_axis x per_axis`` centres on a regular grid spanning a box.

        Parameters
        ----------
        lo, hi : ``[2]`` metres
            Corners of the box in the frame's coordinates (relative to ``origin``); the outer
            centres lie on its edges.
        per_axis : int >= 1
            Centres per axis (``m = per_axis**2`` functions). With 1, the single centre is the
            box centre.
        width : float > 0
            ``sigma`` per axis as a multiple of the centre spacing on that axis (of the box
            side when ``per_axis == 1``).
        rotation : ``[2, 2]``, optional
            The frame (columns = axes); default the world x, y axes.
        origin : ``[2]`` metres, optional
            World position of the frame's origin; default (0, 0).
        """
        lo = np.asarray(lo, dtype=float)
        hi = np.asarray(hi, dtype=float)
        rot = np.eye(2) if rotation is None else np.asarray(rotation, dtype=float)
        origin = np.zeros(2) if origin is None else np.asarray(origin, dtype=float)
        if per_axis == 1:
            axes = [np.array([0.5 * (lo[k] + hi[k])]) for k in range(2)]
            spacing = hi - lo
        else:
            axes = [np.linspace(lo[k], hi[k], per_axis) for k in range(2)]
            spacing = (hi - lo) / (per_axis - 1)
        gu, gv = np.meshgrid(axes[0], axes[1], indexing="xy")
        local = np.column_stack([gu.ravel(), gv.ravel()])
        centres = origin + local @ rot.T
        sigma = np.maximum(width * spacing, 1e-9)
        return cls(centres=centres, sigma=sigma, rotation=rot)

    @classmethod
    def for_roi(cls, roi, per_axis: int, width: float) -> GaussianBasis:
        """Basis over the ROI ellipse's bounding rectangle in its principal frame.

        The frame is the eigenvectors of ``Sigma``; the rectangle spans
        ``+- sqrt(chi2 * lambda_k)`` along each principal axis around ``mu``. Rebuilt from each
        stage's ROI, the functions keep their place relative to the ellipse, so a parameter
        vector keeps its meaning while the ROI moves (SPEC §4: the ROI is rebuilt every stage).
        """
        vals, vecs = np.linalg.eigh(np.asarray(roi.cov, dtype=float))
        half = np.sqrt(roi.threshold * vals)
        return cls.over_box(-half, half, per_axis, width, rotation=vecs, origin=roi.mean)

    @property
    def size(self) -> int:
        """Number of functions ``m``."""
        return int(self.centres.shape[0])

    def __call__(self, q: np.ndarray) -> np.ndarray:
        """``K(q)``: ``[..., 2]`` metres -> ``[..., m]`` dimensionless."""
        q = np.asarray(q, dtype=float)[..., :2]
        z = ((q[..., None, :] - self.centres) @ self.rotation) / self.sigma
        return np.exp(-0.5 * (z ** 2).sum(axis=-1))


# --- shared Voronoi edges --------------------------------------------------------------------

@dataclass(frozen=True)
class BoxRegion:
    """The axis-aligned box ``lo <= q <= hi`` (metres), a convex region to clip edges to."""

    lo: np.ndarray
    hi: np.ndarray

    def line_interval(self, m: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Parameters ``s`` with ``m + s d`` in the box.

        Parameters
        ----------
        m, d : ``[..., 2]`` a point on each line (metres) and its direction

        Returns
        -------
        ``(s_lo, s_hi)``, each ``[...]``; empty where ``s_lo >= s_hi``.
        """
        m = np.asarray(m, dtype=float)
        d = np.asarray(d, dtype=float)
        lo = np.asarray(self.lo, dtype=float)
        hi = np.asarray(self.hi, dtype=float)
        flat = np.abs(d) < 1e-15
        with np.errstate(divide="ignore", invalid="ignore"):
            a = np.where(flat, -np.inf, (lo - m) / d)
            b = np.where(flat, np.inf, (hi - m) / d)
        s_lo = np.minimum(a, b).max(axis=-1)
        s_hi = np.maximum(a, b).min(axis=-1)
        outside = (flat & ((m < lo) | (m > hi))).any(axis=-1)
        return np.where(outside, 1.0, s_lo), np.where(outside, 0.0, s_hi)


@dataclass(frozen=True)
class EllipseRegion:
    """The ellipse ``(q - mu)^T Sigma^-1 (q - mu) <= threshold``: the ROI as a convex region.

    Attributes
    ----------
    mean : ``[2]`` metres; cov : ``[2, 2]`` m²; threshold : float (e.g. ``chi2_2(0.95)``).
    """

    mean: np.ndarray
    cov: np.ndarray
    threshold: float

    @classmethod
    def of_roi(cls, roi) -> EllipseRegion:
        return cls(np.asarray(roi.mean, float), np.asarray(roi.cov, float), float(roi.threshold))

    def line_interval(self, m: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Parameters ``s`` with ``m + s d`` in the ellipse (shapes as :meth:`BoxRegion.line_interval`)."""
        inv = np.linalg.inv(self.cov)
        r = np.asarray(m, dtype=float) - self.mean
        d = np.asarray(d, dtype=float)
        a = np.einsum("...i,ij,...j->...", d, inv, d)
        b = 2.0 * np.einsum("...i,ij,...j->...", d, inv, r)
        c = np.einsum("...i,ij,...j->...", r, inv, r) - self.threshold
        disc = b * b - 4.0 * a * c
        root = np.sqrt(np.maximum(disc, 0.0))
        with np.errstate(divide="ignore", invalid="ignore"):  # a = 0 only for d = 0
            s_lo = (-b - root) / (2.0 * a)
            s_hi = (-b + root) / (2.0 * a)
        miss = (disc < 0) | ~(a > 0)
        return np.where(miss, 1.0, s_lo), np.where(miss, 0.0, s_hi)


def shared_edge_lengths(points: np.ndarray, region) -> np.ndarray:
    """Lengths ``l_ij`` of the Voronoi edges shared by robots ``i`` and ``j`` inside a region.

    Exact geometry, not the grid: the edge between ``i`` and ``j`` is the part of their
    perpendicular bisector that is no closer to any third robot than to ``i`` (and ``j``) and
    lies inside the convex ``region``. Each constraint cuts an interval of the bisector's
    parameter, so this is the edge of the geometric Voronoi diagram (what
    ``scipy.spatial.Voronoi`` gives) clipped to the region, without Qhull's failure modes for two
    or collinear robots. ``O(n^3)`` work, vectorised.

    Parameters
    ----------
    points : ``[n, 2]`` (or ``[n, 3]``) metres
    region : :class:`EllipseRegion` or :class:`BoxRegion` (anything with a vectorised
        ``line_interval``)

    Returns
    -------
    ``[n, n]`` metres, symmetric, zero diagonal; zero for robots that are not Voronoi neighbours
    inside the region and for coincident robots (whose bisector is undefined).
    """
    p = np.asarray(points, dtype=float)[:, :2]
    n = p.shape[0]
    out = np.zeros((n, n))
    if n < 2:
        return out
    I, J = np.triu_indices(n, k=1)
    e = p[J] - p[I]                                                   # [P, 2]
    dist = np.hypot(e[:, 0], e[:, 1])
    ok = dist > 1e-12
    safe = np.where(ok, dist, 1.0)
    m = 0.5 * (p[I] + p[J])
    d = np.column_stack([-e[:, 1], e[:, 0]]) / safe[:, None]          # unit, along the bisector
    s_lo, s_hi = region.line_interval(m, d)
    # closer to i than to k:  2 (p_k - p_i) . x <= |p_k|^2 - |p_i|^2,  with x = m + s d
    sq = (p ** 2).sum(axis=1)
    g = 2.0 * (p[None, :, :] - p[I][:, None, :])                      # [P, n, 2]
    alpha = np.einsum("pkc,pc->pk", g, d)
    beta = (sq[None, :] - sq[I][:, None]) - np.einsum("pkc,pc->pk", g, m)
    third = np.ones((I.size, n), dtype=bool)
    third[np.arange(I.size), I] = False
    third[np.arange(I.size), J] = False
    tiny = np.abs(alpha) < 1e-12 * np.maximum(1.0, np.abs(g).max(axis=-1))
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = beta / alpha
    upper = np.where(third & ~tiny & (alpha > 0), bound, np.inf).min(axis=1)
    lower = np.where(third & ~tiny & (alpha < 0), bound, -np.inf).max(axis=1)
    blocked = (third & tiny & (beta < 0)).any(axis=1)
    s_hi = np.minimum(s_hi, upper)
    s_lo = np.maximum(s_lo, lower)
    span = s_hi - s_lo
    length = np.where(ok & ~blocked & np.isfinite(span), np.maximum(span, 0.0), 0.0)
    out[I, J] = length
    out[J, I] = length
    return out


# --- the adaptation law ----------------------------------------------------------------------

def adaptation_terms(cells: np.ndarray, basis_at_cells: np.ndarray, robots: np.ndarray,
                     a_hat: np.ndarray, owner: np.ndarray, cell_area: float, gain: float
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The cell integrals of the adaptive law for every robot.

    With ``G_i = int_{V_i} (q - p_i) K(q)^T dq`` (``[2, m]``, m³) and
    ``M_hat_i = int_{V_i} K^T a_hat_i dq``:

    ``F_i = G_i^T K G_i / M_hat_i``  (``[m, m]``, m⁴/s; ``K = gain * I``),

    so that ``F_i a_hat_i = G_i^T K (C_hat_i - p_i)``, the term that cancels the parameter error's
    effect on the cost's derivative in the Lyapunov proof.

    Parameters
    ----------
    cells : ``[R, 2]`` metres
    basis_at_cells : ``[R, m]`` dimensionless, ``K(q_r)``
    robots : ``[n, 2]`` metres
    a_hat : ``[n, m]`` dimensionless parameter estimates
    owner : ``[R]`` int, the grid Voronoi partition at ``robots``
    cell_area : float, m²
    gain : float, 1/s; the control gain ``K``

    Returns
    -------
    F : ``[n, m, m]`` m⁴/s (zero for a robot with an empty cell)
    M_hat : ``[n]`` m²
    C_hat : ``[n, 2]`` metres (NaN where ``M_hat == 0``)
    """
    cells = np.asarray(cells, dtype=float)[:, :2]
    p = np.asarray(robots, dtype=float)[:, :2]
    n, m = a_hat.shape
    phi_hat = np.einsum("rj,rj->r", basis_at_cells, a_hat[owner])  # own estimate, own cell
    M_hat, _, C_hat = cell_moments(cells, phi_hat, owner, n, cell_area)
    rel = cells - p[owner]                                            # [R, 2]
    onehot = owner[:, None] == np.arange(n)[None, :]                  # [R, n]
    G = np.einsum("ri,rk,rj->ikj", onehot, rel * cell_area, basis_at_cells)
    with np.errstate(invalid="ignore", divide="ignore"):
        scale = np.where(M_hat > 0, gain / M_hat, 0.0)
    F = np.einsum("ikj,ikl->ijl", G, G) * scale[:, None, None]
    return F, M_hat, C_hat


def adaptation_rate_pre(a_hat: np.ndarray, F: np.ndarray, Lam: np.ndarray, lam: np.ndarray,
                        lengths: np.ndarray | None, gamma: float, zeta: float) -> np.ndarray:
    """The pre-projection parameter rate of the adaptive law (before ``Gamma``).

    ``a_pre_i = -F_i a_hat_i - gamma (Lambda_i a_hat_i - lambda_i)
    - zeta sum_j l_ij (a_hat_i - a_hat_j)``.

    Parameters
    ----------
    a_hat : ``[n, m]`` dimensionless
    F : ``[n, m, m]`` m⁴/s, from :func:`adaptation_terms`
    Lam : ``[n, m, m]`` s; lam : ``[n, m]`` s
        Data integrals ``Lambda_i = int w K_i K_i^T dt``, ``lambda_i = int w K_i phi_i dt``.
    lengths : ``[n, n]`` metres or None
        Shared-edge lengths ``l_ij`` (:func:`shared_edge_lengths`); None switches consensus off.
    gamma : float, m⁴/s²
        Weight of the data term.
    zeta : float, m³/s
        Weight of the consensus term (per metre of shared edge).

    Returns
    -------
    ``[n, m]`` in m⁴/s (times ``Gamma`` in 1/m⁴ it is a rate in 1/s).
    """
    rate = -np.einsum("ijk,ik->ij", F, a_hat)
    rate -= gamma * (np.einsum("ijk,ik->ij", Lam, a_hat) - lam)
    if lengths is not None and zeta != 0.0:
        degree = lengths.sum(axis=1)
        rate -= zeta * (degree[:, None] * a_hat - lengths @ a_hat)
    return rate


def project_rate(a_hat: np.ndarray, rate_pre: np.ndarray, a_min: float) -> np.ndarray:
    """The projection of the adaptive law: ``a_pre - I_proj a_pre``.

    ``I_proj`` is diagonal with 1 for the components that sit at the bound (``a_hat <= a_min``)
    and would decrease further (``a_pre < 0``), 0 otherwise; so those components stop and
    every other component moves freely.

    Parameters
    ----------
    a_hat, rate_pre : ``[n, m]``
    a_min : float, the lower bound on every parameter (dimensionless)

    Returns
    -------
    ``[n, m]`` the projected rate (same units as ``rate_pre``).
    """
    blocked = (a_hat <= a_min) & (rate_pre < 0)
    return np.where(blocked, 0.0, rate_pre)


def integrate_adaptation(a_hat: np.ndarray, F: np.ndarray, Lam: np.ndarray, lam: np.ndarray,
                         lengths: np.ndarray | None, *, gamma: float, zeta: float,
                         adapt_gain: float, a_min: float, h: float,
                         max_substeps: int = 10_000) -> tuple[np.ndarray, int]:
    """Advance ``a_hat_dot = Gamma (a_pre - I_proj a_pre)`` by ``h`` seconds.

    ``F``, ``Lambda``, ``lambda`` and ``l_ij`` are held over ``h``. The unprojected law is linear,
    ``a_dot = -Gamma (A a - b)`` with ``A`` symmetric positive semidefinite, so explicit Euler is
    monotone (no overshoot) for sub-steps ``dh <= 1 / (Gamma rho(A))``; the sub-step count is chosen
    from the bound ``rho(A) <= max_i [tr F_i + gamma tr Lambda_i + 2 zeta sum_j l_ij]``. After
    each sub-step the estimate is clipped to ``a_min`` (a discrete step can cross the bound
    that the continuous projection stops at).

    Parameters
    ----------
    a_hat : ``[n, m]``; F, Lam, lam, lengths, gamma, zeta : see :func:`adaptation_rate_pre`
    adapt_gain : float, 1/m⁴; ``Gamma`` (a scalar times the identity)
    a_min : float; h : float, seconds
    max_substeps : int, cap on the sub-steps

    Returns
    -------
    a_hat after ``h`` (``[n, m]``, every entry ``>= a_min``) and the number of sub-steps used.
    """
    bound = np.einsum("ijj->i", F) + gamma * np.einsum("ijj->i", Lam)
    if lengths is not None and zeta != 0.0:
        bound = bound + 2.0 * zeta * lengths.sum(axis=1)
    rho = adapt_gain * float(bound.max(initial=0.0))
    steps = int(min(max_substeps, max(1, np.ceil(h * rho))))
    dh = h / steps
    a = np.maximum(np.array(a_hat, dtype=float), a_min)
    for _ in range(steps):
        pre = adaptation_rate_pre(a, F, Lam, lam, lengths, gamma, zeta)
        a = np.maximum(a + dh * adapt_gain * project_rate(a, pre, a_min), a_min)
    return a, steps
