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

What each UAV knows (``[information] mode``):

* ``"perfect"``: every UAV reads every UAV's true state and (``adaptive``) estimate; the
  partition, ``F_i`` and ``l_ij`` come from the true positions and the consensus couples the
  estimates of all UAVs within each sub-step (the original centralised computation of the
  decentralized law).
* ``"network"`` (the default): UAV ``i`` decides from :meth:`Observation.view` ``(i)`` only: its
  own exact position and its beliefs of the UAVs it knows (predicted to now). ``lloyd``: the
  Voronoi partition of the ROI cells from those positions, and ``i`` moves toward the centroid
  of its own cell (a UAV that knows nobody owns the whole ROI). ``adaptive``: the same partition
  for ``C_hat_i`` and ``F_i``, the shared edges ``l_ij`` from i's believed positions, and, in the
  consensus term, the estimates its Voronoi neighbours sent in their beacons
  (:meth:`AdaptiveController.beacon_payload`), held constant over the stage (zero-order hold of
  the last received value); a neighbour whose estimate never reached i is left out of the sum.
  Over the stage's sub-steps i predicts the others at their believed velocities. The data
  integrals and the projection are i's own.

  Each decision reports, per UAV, the ids it used (``Decision.neighbourhoods``): its Voronoi
  neighbours among the UAVs it knows, i.e. the known UAVs whose shared edge with i inside the
  ROI ellipse has positive length at the stage start, by i's beliefs (the UAVs that shaped its
  cell; the others did not change its decision).
"""

from __future__ import annotations

import time

import numpy as np

from cocogames.config import AdaptiveParams, Scenario
from cocogames.models import coverage_control as cc
from cocogames.models.dynamics import limit_speed

from .base import Controller, Decision, Observation

__all__ = ["AdaptiveController", "LloydController"]

_DEFAULT_DT = Scenario.__dataclass_fields__["dt"].default  # the scenario's integration step


def _true_density(roi, q: np.ndarray) -> np.ndarray:
    """The density the robots sense: the ROI's Gaussian with peak 1, at ``q [..., 2]`` (a
    union of teams' ellipses, the ``city`` preset's: its mixture density, :meth:`Roi.density`)."""
    if roi.teams:
        return roi.density(q)
    return cc.gaussian_density(q, roi.mean, roi.cov)


def _velocity_to(targets: np.ndarray, pos: np.ndarray, gain: float, v_max: float,
                 speed_limit: str = "axis") -> np.ndarray:
    """``K (C - p)`` limited to ``v_max`` (per axis unless ``speed_limit`` is "norm"); zero
    where the target is NaN (empty cell)."""
    u = gain * (targets - pos)
    u = np.where(np.isfinite(u), u, 0.0)
    return limit_speed(u, v_max, speed_limit)


def _edges_of_first(points: np.ndarray, region) -> np.ndarray:
    """``l_0j``: the lengths of the Voronoi edges that point 0 shares with every other point
    inside ``region``, ``[m]`` metres (0 for point 0 itself).

    Row 0 of :func:`~cocogames.models.coverage_control.shared_edge_lengths` in ``O(m^2)``
    instead of ``O(m^3)`` (the same geometry: the part of the bisector of 0 and ``j`` that is no
    closer to any third point, clipped to the region)."""
    p = np.asarray(points, dtype=float)[:, :2]
    m = p.shape[0]
    out = np.zeros(m)
    if m < 2:
        return out
    J = np.arange(1, m)
    e = p[J] - p[0]                                                   # [P, 2]
    dist = np.hypot(e[:, 0], e[:, 1])
    ok = dist > 1e-12
    safe = np.where(ok, dist, 1.0)
    mid = 0.5 * (p[0] + p[J])
    d = np.column_stack([-e[:, 1], e[:, 0]]) / safe[:, None]          # unit, along the bisector
    s_lo, s_hi = region.line_interval(mid, d)
    # closer to 0 than to k:  2 (p_k - p_0) . x <= |p_k|^2 - |p_0|^2,  with x = mid + s d
    sq = (p ** 2).sum(axis=1)
    g = 2.0 * (p - p[0])                                              # [m, 2]
    alpha = d @ g.T                                                   # [P, m]
    beta = (sq - sq[0])[None, :] - mid @ g.T
    third = np.ones((J.size, m), dtype=bool)
    third[:, 0] = False
    third[np.arange(J.size), J] = False
    tiny = np.abs(alpha) < 1e-12 * np.maximum(1.0, np.abs(g).max(axis=-1))[None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = beta / alpha
    upper = np.where(third & ~tiny & (alpha > 0), bound, np.inf).min(axis=1)
    lower = np.where(third & ~tiny & (alpha < 0), bound, -np.inf).max(axis=1)
    blocked = (third & tiny & (beta < 0)).any(axis=1)
    span = np.minimum(s_hi, upper) - np.maximum(s_lo, lower)
    out[J] = np.where(ok & ~blocked & np.isfinite(span), np.maximum(span, 0.0), 0.0)
    return out


def _integrate_own(a_hat: np.ndarray, F: np.ndarray, Lam: np.ndarray, lam: np.ndarray,
                   degree: np.ndarray, pull: np.ndarray, *, gamma: float, zeta: float,
                   adapt_gain: float, a_min: float, h: float,
                   max_substeps: int = 10_000) -> tuple[np.ndarray, np.ndarray]:
    """Advance every UAV's own law by ``h`` s with its neighbours' estimates held:

    ``a_pre_i = -F_i a_i - gamma (Lambda_i a_i - lambda_i) - zeta (d_i a_i - sum_j l_ij a_j)``
    with ``d_i = sum_j l_ij`` (``degree``) and ``sum_j l_ij a_j`` (``pull``) over the neighbours
    whose estimate i holds; then ``a_dot_i = Gamma (a_pre_i - I_proj a_pre_i)``.

    Row i is i's own linear system ``-Gamma (A_i a - b_i)``, ``A_i = F_i + gamma Lambda_i +
    zeta d_i I`` (symmetric positive semidefinite), integrated with explicit Euler in
    ``ceil(h Gamma rho_i)`` sub-steps of its own, ``rho_i <= tr F_i + gamma tr Lambda_i +
    zeta d_i`` (monotone, no overshoot), clipped to ``a_min`` after each (as
    :func:`~cocogames.models.coverage_control.integrate_adaptation`). Vectorised over the UAVs;
    a UAV that has taken its sub-steps stands still while the others finish.

    Returns the estimates ``[n, m]`` and each UAV's number of sub-steps ``[n]``.
    """
    bound = np.einsum("ijj->i", F) + gamma * np.einsum("ijj->i", Lam) + zeta * degree
    rho = adapt_gain * bound
    steps = np.minimum(max_substeps, np.maximum(1, np.ceil(h * rho))).astype(int)
    dh = (h / steps)[:, None]
    a = np.maximum(np.array(a_hat, dtype=float), a_min)
    for k in range(int(steps.max(initial=1))):
        pre = cc.adaptation_rate_pre(a, F, Lam, lam, None, gamma, 0.0)
        pre -= zeta * (degree[:, None] * a - pull)
        nxt = np.maximum(a + dh * adapt_gain * cc.project_rate(a, pre, a_min), a_min)
        a = np.where((k < steps)[:, None], nxt, a)
    return a, steps


def _own_cell(cells: np.ndarray, points: np.ndarray) -> np.ndarray:
    """``[R]`` bool: the ROI cells nearest to point 0 of ``points`` (its grid Voronoi cell; ties
    go to point 0). With one point it is every cell."""
    return cc.voronoi_cell_of_first(cells, points)


def _centroid(cells: np.ndarray, phi: np.ndarray, area: float) -> tuple[float, np.ndarray]:
    """Mass (m²) and centroid (``[2]`` m, NaN when the mass is 0) of cells under density
    ``phi``."""
    return _mass_and_centroid(phi.sum(), (cells * phi[:, None]).sum(axis=0), area)


def _masked_centroid(cells: np.ndarray, phi: np.ndarray, mask: np.ndarray,
                     area: float) -> tuple[float, np.ndarray]:
    """:func:`_centroid` of the cells where ``mask`` holds, to the same floats, without
    copying them out (:func:`~cocogames.models.coverage_control.masked_moments`)."""
    total, lx, ly = cc.masked_moments(cells, phi, mask)
    return _mass_and_centroid(total, np.array([lx, ly]), area)


def _mass_and_centroid(total: float, first: np.ndarray, area: float) -> tuple[float, np.ndarray]:
    """Mass ``total * area`` and centroid ``first * area / mass`` (NaN when the mass is 0) from
    the sums of the density and of the density-weighted positions over the cells."""
    M = float(total * area)
    L = first * area
    C = L / M if M > 0 else np.full(2, np.nan)
    return M, C


def _voronoi_neighbours(view, edges: np.ndarray) -> np.ndarray:
    """The global ids of the UAVs in ``view`` whose shared edge with i is positive."""
    return view.ids[np.flatnonzero(edges > 0)].astype(int)


class LloydController(Controller):
    """Move each UAV toward the centroid of its Voronoi cell under the true density.

    Single integrator, speed-limited: ``u_i = K (C_i - p_i)`` held for the stage and clipped to
    ``v_max`` per axis. A UAV whose grid Voronoi cell holds no ROI cell holds still (its centroid
    is undefined; it gains cells as its neighbours move away). With network information UAV i's
    cell comes from its own position and its beliefs of the UAVs it knows (the whole ROI when
    it knows nobody).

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
        if not obs.perfect:
            return self._act_from_beliefs(obs)
        return self._act_perfect(obs)

    def _act_from_beliefs(self, obs: Observation) -> Decision:
        """Each UAV from its own view: the Voronoi partition of the ROI cells from its own
        position and its beliefs, toward the centroid of its own cell."""
        t0 = time.perf_counter()
        n = obs.n_uavs
        roi = obs.roi
        cells = roi.cells
        area = roi.cell_size ** 2
        phi = _true_density(roi, cells)
        region = cc.EllipseRegion.of_roi(roi)
        C = np.full((n, 2), np.nan)
        M = np.zeros(n)
        used = []
        for i in range(n):
            view = obs.view(i)
            p = np.asarray(view.pos, dtype=float)[:, :2]
            mine = _own_cell(cells, p)
            M[i], C[i] = _masked_centroid(cells, phi, mine, area)
            used.append(_voronoi_neighbours(view, _edges_of_first(p, region)))
        self.centroids, self.masses = C, M
        pos = np.asarray(obs.uav_pos, dtype=float)[:, :2]
        u = _velocity_to(C, pos, self.gain, obs.v_max, obs.speed_limit)
        return Decision.velocities(u, obs, neighbourhoods=used,
                                   coverage_time_s=time.perf_counter() - t0)

    def _act_perfect(self, obs: Observation) -> Decision:
        t0 = time.perf_counter()
        roi = obs.roi
        pos = np.asarray(obs.uav_pos, dtype=float)[:, :2]
        phi = _true_density(roi, roi.cells)
        owner = cc.voronoi_assign(roi.cells, pos)
        M, _, C = cc.cell_moments(roi.cells, phi, owner, obs.n_uavs, roi.cell_size ** 2)
        self.centroids, self.masses = C, M
        u = _velocity_to(C, pos, self.gain, obs.v_max, obs.speed_limit)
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
    edge_lengths : ``[n, n]`` m, ``l_ij`` at the stage start (from beliefs: row i holds i's own
        ``l_ij`` from its believed positions, 0 for the UAVs it does not know; not symmetric)
    substeps : number of explicit sub-steps the last stage's adaptation took (from beliefs,
        where each UAV takes its own: the largest count)

    :meth:`beacon_payload` puts ``a_hat`` in every UAV's state beacons; with network
    information each UAV's consensus uses the estimates that reached it (module docstring).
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

    def reset(self, n_uavs: int, seed: int, rng: np.random.Generator | None = None) -> None:
        """Start every estimate at ``a_init`` and every data integral at zero."""
        super().reset(n_uavs, seed, rng)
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

    def beacon_payload(self) -> np.ndarray | None:
        """Every UAV's current estimate ``a_hat`` ``[n, m]`` (the value it will steer by at the
        next stage), carried in its state beacons; None before the first stage."""
        return None if self.a_hat is None else self.a_hat.copy()

    def act(self, obs: Observation) -> Decision:
        n = obs.n_uavs
        if self.a_hat is None or self.a_hat.shape[0] != n:
            self.reset(n, 0)
        if not obs.perfect:
            return self._act_from_beliefs(obs)
        return self._act_perfect(obs)

    def _act_from_beliefs(self, obs: Observation) -> Decision:
        """Each UAV from its own view (the module docstring): its Voronoi cell, ``F_i`` and
        ``l_ij`` from its believed positions, consensus with the estimates its Voronoi
        neighbours sent (held over the stage), its own data and projection."""
        t0 = time.perf_counter()
        n = obs.n_uavs
        par = self.params
        roi = obs.roi
        cells = roi.cells
        area = roi.cell_size ** 2
        basis = cc.GaussianBasis.for_roi(roi, par.basis_per_axis, par.basis_width)
        self.basis = basis
        k_cells = basis(cells)                                        # [R, m]
        region = cc.EllipseRegion.of_roi(roi)
        m = k_cells.shape[1]
        a_hat = self.a_hat

        views = [obs.view(i) for i in range(n)]
        pts = [np.asarray(v.pos, dtype=float)[:, :2] for v in views]
        vels = [np.asarray(v.vel, dtype=float)[:, :2] for v in views]
        # the neighbours' estimates as received (NaN rows: never received; left out)
        held = []
        for v in views:
            rows = np.full((len(v.ids), m), np.nan)
            if v.payload is not None and v.payload.shape[1] == m:
                rows[1:] = v.payload[1:]
            held.append(rows)
        has_est = [np.isfinite(r).all(axis=1) for r in held]

        def own_terms(i, p):
            """F_i, M_hat_i, C_hat_i of UAV i's own cell, points ``p`` (i first)."""
            mine = _own_cell(cells, p)
            q, k = cells[mine], k_cells[mine]
            phi_hat = k @ a_hat[i]
            M_i, C_i = _centroid(q, phi_hat, area)
            G = ((q - p[0]) * area).T @ k                             # [2, m], m³
            F_i = G.T @ G * (par.gain / M_i) if M_i > 0 else np.zeros((m, m))
            return F_i, M_i, C_i

        # the command: toward each UAV's estimated centroid, held for the stage
        F = np.zeros((n, m, m))
        M_hat = np.zeros(n)
        C_hat = np.full((n, 2), np.nan)
        for i in range(n):
            F[i], M_hat[i], C_hat[i] = own_terms(i, pts[i])
        self.centroids, self.masses = C_hat, M_hat
        pos = np.asarray(obs.uav_pos, dtype=float)[:, :2]
        u = _velocity_to(C_hat, pos, par.gain, obs.v_max, obs.speed_limit)

        # the adaptation law over the stage: i's own path, the others at their believed
        # velocities, their estimates held
        steps = max(1, int(round(obs.tau / self.dt)))
        h = obs.tau / steps
        lengths = np.zeros((n, n))                                    # row i: i's own l_ij
        used: list[np.ndarray] = []
        substeps = np.zeros(n, dtype=int)
        for s in range(steps):
            degree = np.zeros(n)
            pull = np.zeros((n, m))                                   # sum_j l_ij a_hat_j
            for i in range(n):
                q = pts[i] + vels[i] * (s * h)
                q[0] = pos[i] + u[i] * (s * h)
                if s > 0:
                    F[i], _, _ = own_terms(i, q)
                if par.consensus or s == 0:
                    edges = _edges_of_first(q, region)
                if s == 0:
                    used.append(_voronoi_neighbours(views[i], edges))
                    lengths[i, views[i].ids] = edges
                if par.consensus:
                    w = np.where(has_est[i], edges, 0.0)
                    degree[i] = w.sum()
                    pull[i] = w[has_est[i]] @ held[i][has_est[i]]
            a_hat, used_steps = _integrate_own(
                a_hat, F, self.Lam, self.lam, degree, pull, gamma=par.gamma,
                zeta=par.zeta if par.consensus else 0.0, adapt_gain=par.adapt_gain,
                a_min=par.a_min, h=h)
            substeps += used_steps
            w = self.data_weight(obs.t + s * h)
            if w > 0:
                q_own = pos + u * (s * h)
                k_i = basis(q_own)                                    # [n, m]
                phi_i = _true_density(roi, q_own)                     # [n], the measurement
                self.Lam += h * w * k_i[:, :, None] * k_i[:, None, :]
                self.lam += h * w * k_i * phi_i[:, None]
        self.a_hat = a_hat
        self.edge_lengths = lengths
        self.substeps = int(substeps.max(initial=0))
        return Decision.velocities(u, obs, neighbourhoods=used,
                                   coverage_time_s=time.perf_counter() - t0)

    def _act_perfect(self, obs: Observation) -> Decision:
        t0 = time.perf_counter()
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
        u = _velocity_to(C_hat, pos, par.gain, obs.v_max, obs.speed_limit)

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
