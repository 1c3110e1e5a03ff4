"""The CoCo stage game (SPEC §6): players, candidate positions, payoffs and their expectations.

A :class:`StageGame` is data: each player's candidate positions and feasibility, the RSS field of
every candidate over the ROI cells, the neighbourhoods, and the pairwise RSS tables. The
mean-field solver (:mod:`cocogames.game.reference`) takes a game and returns marginals.

Payoff of player i at a joint action x (all RSS in dBm)::

    M_i(x) = alpha_a * sum_r max(psi_R(c_i(x_i), r), max_{j in N_i} psi_R(c_j(x_j), r)) p(r)
           + alpha_b * sum_{j in N_i} psi_R(c_i(x_i), c_j(x_j))  [- effort_weight |a|², settle="effort"]

With a coverage horizon h (``[game] horizon``, :meth:`GameParams.horizon_m`; "bounded": each game's
own, :func:`~cocogames.game.horizon.bounded_horizon_m`) the coverage
sum of player i runs over the cells within h of at least one of i's candidate points (3D
distance from the evaluation point of a feasible or the coasting action to the receiver at the
UE height): a cell farther from all of them contributes nothing to i's terms. ``h = inf``
("none") is the paper's game.

Coverage modes: ``expected`` takes the exact expectation of the max over independent
neighbour marginals; ``fixed`` holds the neighbours at their coasting (zero-acceleration)
predictions inside the max, so coverage depends on the player's own action only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cocogames.config.sections import (
    COVERAGE_MODES,
    COVERAGE_NORMS,
    DEFAULT_CHANNEL,
    PAIRWISE_NORMS,
    SETTLE_MODES,
    ChannelParams,
    GameParams,
    choice,
)
from cocogames.models.channel import coverage_horizon_m, rss_between_dbm, ue_rss_between_dbm
from cocogames.models.dynamics import acceleration_grid, braking_point, feasible_actions, predict
from cocogames.models.graph import neighbourhoods
from cocogames.models.roi import Roi

from .horizon import bounded_horizon_m, horizon_drops_cells, payoff_within_horizon

__all__ = ["StageGame", "candidate_points", "reach_scale", "pair_scale", "neighbourhoods",
           "expected_max_coverage", "horizon_mask", "payoff_at_positions"]

_DEFAULT = GameParams()


def expected_max_coverage(own: np.ndarray, others: np.ndarray, probs: np.ndarray,
                          weights: np.ndarray) -> np.ndarray:
    """``sum_r E[max(own[a, r], max_j Y_j(r))] p(r)`` with independent discrete ``Y_j``.

    Per cell the CDF of the max is the product of the neighbours' CDFs; with the support of the
    max sorted, ``E[max(u, M)] = u F(u^-) + E[M] - S(u^-)`` where ``S`` is the partial mean.

    Parameters
    ----------
    own : ``[A, R]`` dBm, the player's RSS field per action
    others : ``[m, B, R]`` dBm, each neighbour's field per action (m >= 1)
    probs : ``[m, B]``, each neighbour's marginal (rows sum to 1)
    weights : ``[R]``, cell weights p(r)

    Returns
    -------
    ``[A]``, the expected coverage of each action (dBm).
    """
    m, b, r = others.shape
    if r == 0:
        return np.zeros(own.shape[0])
    values = others.transpose(2, 0, 1).reshape(r, m * b)            # [R, K]
    owner = np.repeat(np.arange(m), b)                               # [K]
    q = np.broadcast_to(probs.reshape(1, m * b), (r, m * b))
    order = np.argsort(values, axis=1, kind="stable")
    v_sorted = np.take_along_axis(values, order, axis=1)
    q_sorted = np.take_along_axis(q, order, axis=1)
    own_sorted = owner[order]                                        # [R, K]
    # per-neighbour CDF after each sorted support point, then the CDF of the max
    onehot = (own_sorted[..., None] == np.arange(m)) * q_sorted[..., None]   # [R, K, m]
    cdf_max = np.prod(np.cumsum(onehot, axis=1), axis=2)             # [R, K]
    pmf = np.diff(cdf_max, axis=1, prepend=0.0)
    partial = np.cumsum(pmf * v_sorted, axis=1)                      # S after each point
    mean_max = partial[:, -1]
    # count support points strictly below each own value, per cell (rows offset apart)
    span = float(max(v_sorted.max(), own.max()) - min(v_sorted.min(), own.min())) + 1.0
    offs = np.arange(r) * span
    flat = (v_sorted + offs[:, None]).ravel()
    idx = np.searchsorted(flat, (own + offs[None, :]).ravel(), side="left").reshape(own.shape)
    idx = idx - (np.arange(r) * (m * b))[None, :]                    # [A, R] in 0..K
    below_cdf = np.where(idx > 0, np.take_along_axis(
        cdf_max, np.maximum(idx - 1, 0).T, axis=1).T, 0.0)
    below_sum = np.where(idx > 0, np.take_along_axis(
        partial, np.maximum(idx - 1, 0).T, axis=1).T, 0.0)
    e = own * below_cdf + (mean_max[None, :] - below_sum)
    return e @ weights


def payoff_at_positions(pos: np.ndarray, roi: Roi, neighbours: list[np.ndarray],
                        alpha_a: float = _DEFAULT.alpha_a, alpha_b: float = _DEFAULT.alpha_b,
                        ue_height: float = 1.5,
                        channel: ChannelParams = DEFAULT_CHANNEL,
                        horizon: float = math.inf) -> np.ndarray:
    """``M_i`` of every UAV when the swarm stands at ``pos`` (``[n, 3]`` m); ``[n]`` dBm.

    The metric ``mean_payoff`` uses this for every controller, at the planned positions and
    with the neighbourhoods of the decision, under the scenario's coverage horizon
    (``horizon`` m, :meth:`GameParams.horizon_m`; ``inf``: none): the coverage of i sums over
    the cells within the horizon (3D) of at least one member of ``{i} ∪ N_i``, where the max
    is taken (a cell none of them can be heard from adds nothing). Where that drops no cell
    (:func:`~cocogames.game.horizon.horizon_drops_cells`, e.g. the paper's configurations)
    this is the plain ``n x R`` evaluation, the same floats as without a horizon; otherwise
    :func:`~cocogames.game.horizon.payoff_within_horizon` reads only the cells within reach.
    """
    pos = np.asarray(pos, dtype=float)
    if horizon_drops_cells(pos, roi, neighbours, ue_height, horizon):
        return payoff_within_horizon(pos, roi, neighbours, alpha_a, alpha_b, ue_height,
                                     channel, horizon)
    cells = roi.cells_3d(ue_height)
    field_ = ue_rss_between_dbm(pos[:, None, :], cells[None, :, :], channel)   # [n, R]
    pair = rss_between_dbm(pos[:, None, :], pos[None, :, :], channel)
    out = np.empty(pos.shape[0])
    for i, nb in enumerate(neighbours):
        group = np.concatenate([[i], nb]).astype(int)
        out[i] = (alpha_a * field_[group].max(axis=0) @ roi.weights
                  + alpha_b * pair[i, nb].sum())
    return out


def _csr(neighbours: list) -> tuple[np.ndarray, np.ndarray]:
    """Neighbour lists (local indices) in CSR form ``(ptr [P + 1], idx [E])``."""
    ptr = np.zeros(len(neighbours) + 1, dtype=np.int64)
    np.cumsum([len(nb) for nb in neighbours], out=ptr[1:])
    idx = (np.concatenate(neighbours).astype(np.int64) if len(neighbours)
           else np.zeros(0, np.int64))
    return ptr, idx


def _horizon_of(game: GameParams, channel: ChannelParams, roi: Roi, evalp, feasible,
                coast: int, nb_csr, ue_height: float) -> float:
    """The coverage horizon (m) of one game: ``[game] horizon = "bounded"``'s distance for
    these players and neighbourhoods (:func:`~cocogames.game.horizon.bounded_horizon_m`), else
    :func:`~cocogames.models.channel.coverage_horizon_m`."""
    if game.horizon == "bounded":
        return bounded_horizon_m(roi, evalp, feasible, coast, *nb_csr, game, ue_height,
                                 channel)
    return coverage_horizon_m(game, channel, height_gap(evalp, ue_height))


def height_gap(points, ue_height: float) -> float:
    """The largest height difference (m) between UAV points ``[..., 3]`` and the UEs' height:
    where the air-to-ground UE channel reaches farthest (its coverage horizon)."""
    z = np.asarray(points, dtype=float)[..., 2]
    return float(np.abs(z - ue_height).max()) if z.size else 0.0


def horizon_mask(eval_positions, feasible, coast: int, cells_3d: np.ndarray,
                 horizon: float) -> np.ndarray | None:
    """``[P, R]`` bool: the cells within ``horizon`` m (3D) of at least one of each player's
    candidate points, the evaluation points ``[P, A, 3]`` of its feasible actions
    (``feasible`` ``[P, A]``) and of the coasting action; None when ``horizon`` is infinite."""
    if not math.isfinite(horizon):
        return None
    evalp = np.asarray(eval_positions, dtype=float)
    use = np.array(feasible, dtype=bool, copy=True)
    use[:, coast] = True
    h2 = float(horizon) ** 2
    out = np.zeros((evalp.shape[0], cells_3d.shape[0]), dtype=bool)
    for i in range(evalp.shape[0]):
        diff = evalp[i][use[i]][:, None, :] - cells_3d[None, :, :]
        out[i] = ((diff * diff).sum(-1) <= h2).any(axis=0)
    return out


def reach_scale(in_horizon: np.ndarray | None, weights, coverage_norm: str = "roi"
                ) -> np.ndarray | None:
    """``coverage_norm = "reach"``'s factor per player, ``[P]``: 1 / (the ROI weight of the
    cells within its horizon, ``in_horizon`` ``[P, R]`` of :func:`horizon_mask`), exactly 1
    where it reaches every cell or none; None (every factor 1) with "roi" or without a
    horizon."""
    if coverage_norm != "reach" or in_horizon is None:
        return None
    w = np.asarray(weights, dtype=float)
    out = np.ones(in_horizon.shape[0])
    for i, row in enumerate(in_horizon):
        if 0 < row.sum() < row.size:
            mass = float(w[row].sum())
            if mass > 0.0:
                out[i] = 1.0 / mass
    return out


def pair_scale(n_neighbours, pairwise_norm: str = "sum") -> np.ndarray | None:
    """``pairwise_norm = "mean"``'s factor on each player's pairwise sum, ``[P]``:
    1 / |N_i| from ``n_neighbours`` ``[P]``, each player's number of neighbours in the game
    (1 where it has none); None (every factor 1, the paper's sum) with "sum". Both solvers
    use it."""
    if pairwise_norm != "mean":
        return None
    return 1.0 / np.maximum(np.asarray(n_neighbours, dtype=float), 1.0)


def candidate_points(uav_pos, uav_vel, accelerations, tau: float, settle: str,
                     a_brake: float | None = None):
    """Every UAV's one-stage predictions for every action, and where payoffs are evaluated.

    Parameters
    ----------
    uav_pos, uav_vel : ``[n, 3]`` m, m/s
    accelerations : ``[A, 2]`` m/s² (``[A, 3]`` with altitude decisions)
    settle : a mode of :data:`SETTLE_MODES`; with "braking" the evaluation points are the
        braking points of the predicted states, at ``a_brake`` (default max |a|; the z axis
        of 3D actions brakes at the largest vertical step)

    Returns
    -------
    (candidates ``[n, A, 3]``, velocities ``[n, A, 3]``, eval_points ``[n, A, 3]``,
    index of the coasting (zero) action)
    """
    choice(settle, SETTLE_MODES, "game.settle")
    pos = np.asarray(uav_pos, dtype=float)
    vel = np.asarray(uav_vel, dtype=float)
    coast = int(np.argmin(np.einsum("ak,ak->a", accelerations, accelerations)))
    cand, vnext = predict(pos[:, None, :], vel[:, None, :], accelerations[None, :, :], tau)
    if "braking" in settle:
        planar = accelerations[:, :2]
        a_b = float(np.abs(planar).max()) if a_brake is None else float(a_brake)
        a_z = None
        if accelerations.shape[1] == 3:
            a_z = float(np.abs(accelerations[:, 2]).max()) or None
        return cand, vnext, braking_point(cand, vnext, a_b, a_z), coast
    return cand, vnext, cand, coast


@dataclass
class StageGame:
    """One stage game over ``n_players`` UAVs.

    Attributes
    ----------
    players : ``[P]`` int
        Global indices of the players (the members of a local game, or all UAVs).
    accelerations : ``[A, 2]`` m/s²
        The action set, shared by all players.
    candidates : list of ``[A, 3]``, metres
        Per player, the predicted position after one stage for each action.
    velocities : list of ``[A, 3]``, m/s
        Per player, the predicted velocity after one stage for each action.
    eval_positions : list of ``[A, 3]``, metres
        Per player, where the payoff of each action is evaluated: the candidates, or their
        braking points when ``settle == "braking"``.
    feasible : list of ``[A]`` bool
        Per player, the actions that respect the speed limit.
    neighbours : list of int arrays
        Per player, local indices of ``N_i``.
    fields : ``[P, A, R]`` dBm
        ``psi_R(eval_i(a), r)`` for every player, action and ROI cell.
    in_horizon : ``[P, R]`` bool or None
        The cells within the coverage horizon of each player (:func:`horizon_mask`), the only
        ones its coverage sums over; None: every cell (no horizon).
    """

    players: np.ndarray
    accelerations: np.ndarray
    candidates: list
    velocities: list
    eval_positions: list
    feasible: list
    neighbours: list
    fields: np.ndarray
    weights: np.ndarray
    coverage: str
    alpha_a: float
    alpha_b: float
    effort: np.ndarray
    coast_action: int
    channel: ChannelParams = DEFAULT_CHANNEL
    in_horizon: np.ndarray | None = None
    #: ``[P, A]`` dB, the energy term per player and action (None: none; docs/energy.md)
    energy: np.ndarray | None = None
    #: ``[P]``, each player's coverage factor (``coverage_norm = "reach"``,
    #: :func:`reach_scale`; None: 1, the paper's game)
    coverage_scale: np.ndarray | None = None
    #: ``[P]``, each player's factor on its pairwise sum (``pairwise_norm = "mean"``,
    #: :func:`pair_scale`; None: 1, the paper's game)
    pairwise_scale: np.ndarray | None = None
    _pair: dict = field(default_factory=dict, repr=False)
    _fixed_cov: dict = field(default_factory=dict, repr=False)

    @classmethod
    def build(cls, uav_pos, uav_vel, roi: Roi, hop_counts, coverage: str = _DEFAULT.coverage,
              *, hop_limit: int = _DEFAULT.hop_limit, alpha_a: float = _DEFAULT.alpha_a,
              alpha_b: float = _DEFAULT.alpha_b, accelerations: np.ndarray | None = None,
              tau: float = 1.0, v_max: float = 5.0, settle: str = _DEFAULT.settle,
              effort_weight: float = _DEFAULT.effort_weight, a_brake: float | None = None,
              ue_height: float = 1.5, channel: ChannelParams = DEFAULT_CHANNEL,
              players=None, horizon: str | float = _DEFAULT.horizon,
              speed_limit: str = "axis", vertical=None,
              horizon_error_db: float = _DEFAULT.horizon_error_db,
              coverage_norm: str = "roi", pairwise_norm: str = "sum") -> StageGame:
        """Build the stage game from the swarm state; the defaults are the scenario's
        (:class:`~cocogames.config.sections.GameParams`), ``settle="none"``,
        ``effort_weight=0`` give the paper's plain game.

        Parameters
        ----------
        uav_pos, uav_vel : ``[n, 3]`` m, m/s
        roi : Roi
        hop_counts : ``[n, n]`` float, hop counts (``inf`` = unreachable)
        coverage : {"fixed", "expected"}
        hop_limit : k, the hop limit of a neighbourhood
        accelerations : ``[A, 2]`` m/s², default the 7 x 7 grid on [-3, 3]
        settle : {"braking", "effort", "braking+effort", "none"}, see
            :class:`cocogames.config.sections.GameParams`
        a_brake : braking deceleration for ``settle="braking"`` (m/s²), default max |a|
        players : ``[n]`` int, global indices to record (default ``arange(n)``)
        horizon : the coverage horizon, "auto", "none" (the paper's game), "bounded" (with
            ``horizon_error_db`` dB, :func:`~cocogames.game.horizon.bounded_horizon_m`) or
            metres, as ``[game] horizon`` (:meth:`GameParams.horizon_m`, with ``channel``)
        coverage_norm : "roi" (the paper's weights) or "reach" (each player's weights
            renormalised over the cells within its horizon, :func:`reach_scale`)
        pairwise_norm : "sum" (the paper's) or "mean" (each player's pairwise term divided
            by its number of neighbours, :func:`pair_scale`)
        """
        choice(coverage, COVERAGE_MODES, "game.coverage")
        choice(coverage_norm, COVERAGE_NORMS, "game.coverage_norm")
        choice(pairwise_norm, PAIRWISE_NORMS, "game.pairwise_norm")
        pos = np.asarray(uav_pos, dtype=float)
        vel = np.asarray(uav_vel, dtype=float)
        n = pos.shape[0]
        accels = acceleration_grid() if accelerations is None else np.asarray(accelerations, float)
        cand, vnext, evalp, coast = candidate_points(pos, vel, accels, tau, settle, a_brake)
        feas = [feasible_actions(vel[i], accels, tau, v_max, speed_limit, pos[i], vertical)
                for i in range(n)]
        cells = roi.cells_3d(ue_height)
        fields = ue_rss_between_dbm(evalp[:, :, None, :], cells[None, None, :, :], channel)
        effort = (effort_weight * np.einsum("ak,ak->a", accels, accels) if "effort" in settle
                  else np.zeros(len(accels)))
        nbs = neighbourhoods(hop_counts, hop_limit)
        mask = horizon_mask(evalp, np.array(feas), coast, cells,
                            _horizon_of(GameParams(horizon=horizon, coverage=coverage,
                                                   alpha_a=alpha_a,
                                                   horizon_error_db=horizon_error_db),
                                        channel, roi, evalp, np.array(feas), coast,
                                        _csr(nbs), ue_height))
        return cls(players=np.arange(n) if players is None else np.asarray(players),
                   accelerations=accels, candidates=list(cand), velocities=list(vnext),
                   eval_positions=list(evalp),
                   feasible=feas, neighbours=nbs, fields=fields,
                   weights=np.asarray(roi.weights, float), coverage=coverage,
                   alpha_a=float(alpha_a), alpha_b=float(alpha_b), effort=effort,
                   coast_action=coast, channel=channel,
                   in_horizon=mask,
                   coverage_scale=reach_scale(mask, roi.weights, coverage_norm),
                   pairwise_scale=pair_scale([len(nb) for nb in nbs], pairwise_norm))

    @classmethod
    def from_local(cls, game) -> StageGame:
        """The game of a :class:`~cocogames.game.solver.LocalGame` (the reference solver's
        input), from the stage's shared predictions."""
        t, p = game.tables, game.params
        evalp = game.eval_positions
        cells = t.roi.cells_3d(t.ue_height)
        mask = horizon_mask(evalp, game.feasible, t.coast_action, cells,
                            _horizon_of(p, t.channel, t.roi, evalp, game.feasible,
                                        t.coast_action, game.neighbour_lists(), t.ue_height))
        fields = ue_rss_between_dbm(evalp[:, :, None, :], cells[None, None, :, :], t.channel)
        nbs = neighbourhoods(game.hop_counts, p.hop_limit)
        return cls(players=game.members, accelerations=t.accelerations,
                   candidates=list(t.candidates[game.members]), velocities=list(game.velocities),
                   eval_positions=list(evalp), feasible=list(game.feasible),
                   neighbours=nbs, fields=fields,
                   weights=np.asarray(t.roi.weights, float), coverage=p.coverage,
                   alpha_a=float(p.alpha_a), alpha_b=float(p.alpha_b), effort=t.effort,
                   coast_action=t.coast_action, channel=t.channel,
                   in_horizon=mask, coverage_scale=reach_scale(mask, t.roi.weights,
                                                               p.coverage_norm or "roi"),
                   pairwise_scale=pair_scale([len(nb) for nb in nbs], p.pairwise_norm or "sum"),
                   energy=None if t.energy is None else t.energy[game.members])

    @property
    def n_players(self) -> int:
        return len(self.candidates)

    @property
    def n_actions(self) -> int:
        return int(self.accelerations.shape[0])

    # --- tables ----------------------------------------------------------------------------

    def pair_table(self, i: int, j: int) -> np.ndarray:
        """``psi_R(eval_i(a), eval_j(b))``, ``[A, A]`` dBm (cached)."""
        key = (i, j)
        if key not in self._pair:
            if (j, i) in self._pair:
                self._pair[key] = self._pair[(j, i)].T
            else:
                self._pair[key] = rss_between_dbm(self.eval_positions[i][:, None, :],
                                                  self.eval_positions[j][None, :, :],
                                                  self.channel)
        return self._pair[key]

    def _cells(self, i: int):
        """The cells player i's coverage sums over: a slice or mask of the ROI's."""
        if self.in_horizon is None or self.in_horizon[i].all():
            return slice(None)
        return self.in_horizon[i]

    def fixed_coverage(self, i: int) -> np.ndarray:
        """``psi_C,i(a)`` with neighbours coasting, ``[A]`` dBm (the ``fixed`` mode; cached)."""
        if i not in self._fixed_cov:
            r = self._cells(i)
            own = self.fields[i][:, r]
            nb = self.neighbours[i]
            if len(nb):
                own = np.maximum(own, self.fields[nb, self.coast_action][:, r].max(axis=0))
            self._fixed_cov[i] = own @ self.weights[r] * self._scale(i)
        return self._fixed_cov[i]

    def _scale(self, i: int) -> float:
        """Player i's coverage factor (1 but with ``coverage_norm = "reach"``)."""
        return 1.0 if self.coverage_scale is None else float(self.coverage_scale[i])

    def _pair_scale(self, i: int) -> float:
        """Player i's factor on its pairwise sum (1 but with ``pairwise_norm = "mean"``)."""
        return 1.0 if self.pairwise_scale is None else float(self.pairwise_scale[i])

    # --- payoffs ---------------------------------------------------------------------------

    def payoff(self, i: int, joint_actions) -> float:
        """``M_i`` at a joint action (one action index per player)."""
        x = np.asarray(joint_actions, dtype=int)
        a = x[i]
        nb = self.neighbours[i]
        if self.coverage == "fixed" or len(nb) == 0:
            cov = self.fixed_coverage(i)[a]
        else:
            r = self._cells(i)
            best = np.maximum(self.fields[i, a][r], self.fields[nb, x[nb]][:, r].max(axis=0))
            cov = best @ self.weights[r] * self._scale(i)
        pair = sum(self.pair_table(i, j)[a, x[j]] for j in nb) * self._pair_scale(i)
        energy = 0.0 if self.energy is None else self.energy[i, a]
        return float(self.alpha_a * cov + self.alpha_b * pair - self.effort[a] - energy)

    def expected_coverage(self, i: int, marginals) -> np.ndarray:
        """``E_{Q_-i}[psi_C,i(a, x_-i)]``, ``[A]`` dBm."""
        nb = self.neighbours[i]
        if self.coverage == "fixed" or len(nb) == 0:
            return self.fixed_coverage(i)
        probs = np.stack([marginals[j] for j in nb])
        r = self._cells(i)
        return expected_max_coverage(self.fields[i][:, r], self.fields[nb][:, :, r], probs,
                                     self.weights[r]) * self._scale(i)

    def expected_pairwise(self, i: int, marginals) -> np.ndarray:
        """``sum_{j in N_i} E_{Q_j}[psi_R(c_i(a), c_j(x_j))]``, ``[A]`` dBm (divided by |N_i|
        with ``pairwise_norm = "mean"``)."""
        out = np.zeros(self.n_actions)
        for j in self.neighbours[i]:
            out += self.pair_table(i, j) @ marginals[j]
        return out if self.pairwise_scale is None else out * self._pair_scale(i)

    def expected_payoffs(self, i: int, marginals) -> np.ndarray:
        """``E_{Q_-i}[M_i(a, x_-i)]`` for every action a of player i, ``[A]``.

        Parameters
        ----------
        marginals : sequence of ``[A]`` arrays, one per player (only neighbours' are read)
        """
        out = (self.alpha_a * self.expected_coverage(i, marginals)
               + self.alpha_b * self.expected_pairwise(i, marginals) - self.effort)
        return out if self.energy is None else out - self.energy[i]
