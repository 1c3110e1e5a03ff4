"""The ``adaptive`` and ``lloyd`` baselines of SPEC §8 (issue 4).

``adaptive`` is the decentralized adaptive coverage controller of Schwager, Rus, Slotine,
"Decentralized, adaptive coverage control for networked robots", IJRR 28(3), 2009, in full:

* control ``u_i = K (C_hat_i - p_i)`` toward the centroid of robot i's Voronoi cell (on the ROI
  grid) under its own estimate ``phi_hat_i(q) = K(q)^T a_hat_i`` (Gaussian basis functions);
* data integrals ``Lambda_i_dot = w(t) K_i K_i^T``, ``lambda_i_dot = w(t) K_i phi_i`` with
  ``K_i = K(p_i)`` and ``phi_i`` the density measured at the robot;
* ``a_pre_i = -F_i a_hat_i - gamma (Lambda_i a_hat_i - lambda_i)
  - zeta sum_j l_ij (a_hat_i - a_hat_j)`` with the ``F_i`` term, consensus between Voronoi
  neighbours weighted by the length ``l_ij`` of their shared edge;
* projection ``a_hat_i_dot = Gamma (a_pre_i - I_proj_i a_pre_i)`` onto ``a_hat >= a_min``.

``lloyd`` is the same Voronoi controller with the true density known (no adaptation): the
classic centroidal-Voronoi (Lloyd / Cortés et al. 2004) baseline.

Both are **single integrators, speed-limited** (per axis, ``v_max``), as in their paper, which
ignores the vehicles' dynamics: each stage they return a velocity held for the stage, which the
simulator clips to ``v_max``.

Modelling choices (documented in ``docs/baselines.md``):

* True density: the unnormalised Gaussian ``exp(-1/2 (q - mu)^T Sigma^-1 (q - mu))`` with the
  ROI's mean and covariance (peak 1, dimensionless), the density the ROI weights ``p(r)`` are
  proportional to.
* The region ``Q`` is the ROI: integrals are sums over its cells times the cell area; the
  consensus weights ``l_ij`` are edges of the geometric Voronoi diagram clipped to the ROI's
  ellipse, in metres.
* Basis functions: ``basis_per_axis²`` Gaussians on a regular grid over the bounding box of the
  ROI ellipse, rebuilt every stage from that stage's ROI; they keep their place relative to the
  ellipse, so the parameters (and the data integrals) keep their meaning as the ROI moves. In the
  stationary scenario the basis is fixed.
* Time: the controller runs once per stage (``tau``); within the stage it integrates the
  adaptation law with the scenario's ``dt`` sub-steps along the positions the held velocity
  predicts (exact for the single integrator), measuring the density at each sub-step's position
  and recomputing the Voronoi partition, ``F_i`` and ``l_ij`` there.
"""

from __future__ import annotations

import time

import numpy as np

from cocogames.config import AdaptiveParams, Scenario
from cocogames.models import coverage_control as cc

from .base import Controller, Decision, Observation

__all__ = ["AdaptiveController", "LloydController"]

_DEFAULT_DT = Scenario.__dataclass_fields__["dt"].default  # the scenario's integration step


def _true_density(roi, q: np.ndarray) -> np.ndarray:
    """The density the robots sense: the ROI's Gaussian with peak 1, at ``q [..., 2]``."""
    return cc.gaussian_density(q, roi.mean, roi.cov)


def _velocity_to(targets: np.ndarray, pos: np.ndarray, gain: float, v_max: float) -> np.ndarray:
    """``K (C - p)`` per axis-clipped to ``v_max``; zero where the target is NaN (empty cell)."""
    u = gain * (targets - pos)
    u = np.where(np.isfinite(u), u, 0.0)
    return np.clip(u, -v_max, v_max)


class LloydController(Controller):
    """Move each UAV toward the centroid of its Voronoi cell under the true density.

    Single integrator, speed-limited: ``u_i = K (C_i - p_i)`` held for the stage and clipped to
    ``v_max`` per axis. A UAV whose grid Voronoi cell holds no ROI cell holds still (its centroid
    is undefined; it gains cells as its neighbours move away).

    Parameters
    ----------
    gain : float
        ``K``, 1/s. With ``gain * tau = 1`` an unclipped stage moves each UAV onto its centroid
        (one step of Lloyd's algorithm); any ``0 < gain * tau < 2`` lowers the locational cost
        every stage.
    """

    name = "lloyd"

    def __init__(self, gain: float = AdaptiveParams().gain):
        AdaptiveParams(gain=gain)  # the one validation of the gain
        self.gain = float(gain)
        self.centroids: np.ndarray | None = None
        self.masses: np.ndarray | None = None

    @classmethod
    def from_scenario(cls, scenario) -> LloydController:
        return cls(gain=scenario.adaptive.gain)

    def act(self, obs: Observation) -> Decision:
        t0 = time.perf_counter()
        roi = obs.roi
        pos = np.asarray(obs.uav_pos, dtype=float)[:, :2]
        phi = _true_density(roi, roi.cells)
        owner = cc.voronoi_assign(roi.cells, pos)
        M, _, C = cc.cell_moments(roi.cells, phi, owner, obs.n_uavs, roi.cell_size ** 2)
        self.centroids, self.masses = C, M
        u = _velocity_to(C, pos, self.gain, obs.v_max)
        return Decision.velocities(u, obs, coverage_time_s=time.perf_counter() - t0)


class AdaptiveController(Controller):
    """Schwager-Rus-Slotine decentralized adaptive coverage (IJRR 2009), in full.

    Each UAV ``i`` keeps a parameter estimate ``a_hat_i`` (``[m]``) of the density
    ``phi(q) ~ K(q)^T a`` and its data integrals ``Lambda_i`` (``[m, m]``, s) and ``lambda_i``
    (``[m]``, s). Each stage it commands ``u_i = K (C_hat_i - p_i)`` (single integrator,
    clipped to ``v_max``), then integrates the adaptation law over the stage in ``dt`` sub-steps
    along its predicted path (see the module docstring).

    Parameters
    ----------
    params : AdaptiveParams
        Gains and basis (units in :class:`~cocogames.config.AdaptiveParams`).
    dt : float
        Sub-step of the adaptation law within a stage, s (the scenario's ``dt``).

    Attributes (after a stage)
    --------------------------
    a_hat : ``[n, m]`` estimates at the end of the stage (what the next stage uses)
    Lam, lam : ``[n, m, m]``, ``[n, m]`` data integrals, s
    basis : GaussianBasis of the last stage
    centroids, masses : ``[n, 2]`` m, ``[n]`` m²: ``C_hat_i``, ``M_hat_i`` the command was built on
    edge_lengths : ``[n, n]`` m, ``l_ij`` at the stage start
    substeps : number of explicit sub-steps the last stage's adaptation took
    """

    name = "adaptive"

    def __init__(self, params: AdaptiveParams | None = None, dt: float | None = None):
        self.params = params if params is not None else AdaptiveParams()
        dt = _DEFAULT_DT if dt is None else dt
        if not (dt > 0):
            raise ValueError(f"dt must be > 0 s, got {dt}")
        self.dt = float(dt)
        self.a_hat: np.ndarray | None = None
        self.Lam: np.ndarray | None = None
        self.lam: np.ndarray | None = None
        self.basis: cc.GaussianBasis | None = None
        self.centroids: np.ndarray | None = None
        self.masses: np.ndarray | None = None
        self.edge_lengths: np.ndarray | None = None
        self.substeps = 0

    @classmethod
    def from_scenario(cls, scenario) -> AdaptiveController:
        return cls(params=scenario.adaptive, dt=scenario.dt)

    def reset(self, n_uavs: int, seed: int) -> None:
        """Start every estimate at ``a_init`` and every data integral at zero."""
        m = self.params.basis_per_axis ** 2
        self.a_hat = np.full((n_uavs, m), float(self.params.a_init))
        self.Lam = np.zeros((n_uavs, m, m))
        self.lam = np.zeros((n_uavs, m))

    def data_weight(self, t: float) -> float:
        """``w(t)``: ``data_weight`` before ``data_window`` (always, when it is None), then 0."""
        window = self.params.data_window
        return self.params.data_weight if window is None or t < window else 0.0

    def estimate(self, q: np.ndarray, basis: cc.GaussianBasis | None = None) -> np.ndarray:
        """Every UAV's estimated density at points ``q [..., 2]``: ``[n, ...]``."""
        basis = basis if basis is not None else self.basis
        return np.einsum("...j,ij->i...", basis(q), self.a_hat)

    def act(self, obs: Observation) -> Decision:
        t0 = time.perf_counter()
        n = obs.n_uavs
        if self.a_hat is None or self.a_hat.shape[0] != n:
            self.reset(n, 0)
        par = self.params
        roi = obs.roi
        area = roi.cell_size ** 2
        basis = cc.GaussianBasis.for_roi(roi, par.basis_per_axis, par.basis_width)
        self.basis = basis
        k_cells = basis(roi.cells)                                    # [R, m]
        region = cc.EllipseRegion.of_roi(roi)
        pos = np.asarray(obs.uav_pos, dtype=float)[:, :2]

        # the command: toward each UAV's estimated centroid, held for the stage
        owner = cc.voronoi_assign(roi.cells, pos)
        F, M_hat, C_hat = cc.adaptation_terms(roi.cells, k_cells, pos, self.a_hat, owner,
                                              area, par.gain)
        self.centroids, self.masses = C_hat, M_hat
        u = _velocity_to(C_hat, pos, par.gain, obs.v_max)

        # the adaptation law over the stage, along the predicted path
        steps = max(1, int(round(obs.tau / self.dt)))
        h = obs.tau / steps
        substeps = 0
        for s in range(steps):
            q = pos + u * (s * h)
            if s > 0:
                owner = cc.voronoi_assign(roi.cells, q)
                F, _, _ = cc.adaptation_terms(roi.cells, k_cells, q, self.a_hat, owner,
                                              area, par.gain)
            lengths = cc.shared_edge_lengths(q, region) if par.consensus else None
            if s == 0:
                self.edge_lengths = lengths
            self.a_hat, used = cc.integrate_adaptation(
                self.a_hat, F, self.Lam, self.lam, lengths, gamma=par.gamma, zeta=par.zeta,
                adapt_gain=par.adapt_gain, a_min=par.a_min, h=h)
            substeps += used
            w = self.data_weight(obs.t + s * h)
            if w > 0:
                k_i = basis(q)                                        # [n, m]
                phi_i = _true_density(roi, q)                         # [n], the measurement
                self.Lam += h * w * k_i[:, :, None] * k_i[:, None, :]
                self.lam += h * w * k_i * phi_i[:, None]
        self.substeps = substeps
        return Decision.velocities(u, obs, coverage_time_s=time.perf_counter() - t0)
