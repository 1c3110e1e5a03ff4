"""The stage-solver interface: one packed local game in, marginals, actions and diagnostics out.

A stage is solved in two steps. :class:`StageTables` holds what every local game of the stage
shares (each UAV's candidate accelerations, predicted positions and velocities, evaluation
points, feasibility, the ROI), built once. A :class:`LocalGame` is one UAV's game: a view of
the tables restricted to its members, with their hop counts and the game's settings
(:class:`~cocogames.config.sections.GameParams`). A :class:`StageSolver` may prepare stage-wide
work once (:meth:`StageSolver.prepare`) and then solves local games (:meth:`StageSolver.solve`).

The executed action (:func:`best_actions`, with its tie-break toward rest) and the equilibrium
diagnostics of SPEC §6 (:func:`equilibrium_diagnostics`) are computed here, once, for every
solver: a solver's job is the marginals and the expected payoffs at them.

A new solver (JAX, GPU, ...) is one module with a :class:`StageSolver` subclass, named in
``[game] solver`` as ``package.module:Class`` or published under the ``cocogames.solvers``
entry-point group.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numba import njit

from cocogames.config.sections import DEFAULT_CHANNEL, ChannelParams, GameParams
from cocogames.models.dynamics import acceleration_grid, feasible_actions, vertical_feasible
from cocogames.models.roi import Roi

from .stage import candidate_points

__all__ = ["StageTables", "LocalGame", "SolverResult", "StageSolver", "best_actions",
           "equilibrium_diagnostics"]


def _feasible_all(vel: np.ndarray, accels: np.ndarray, tau: float, v_max: float,
                  speed_limit: str = "axis", pos: np.ndarray | None = None,
                  vertical=None) -> np.ndarray:
    """:func:`~cocogames.models.dynamics.feasible_actions` of every UAV at once, ``[n, A]``
    bool (the same element-wise tests)."""
    v = vel[:, None, :2]
    v_next = v + accels[None, :, :2] * tau
    if speed_limit == "norm":
        speed, speed_next = np.linalg.norm(v, axis=2), np.linalg.norm(v_next, axis=2)
        feas = (speed_next <= v_max + 1e-9) | (speed_next < speed)
    else:
        ok = (np.abs(v_next) <= v_max + 1e-9) | (np.abs(v_next) < np.abs(v))
        feas = ok.all(axis=2)
    if accels.shape[1] == 3 and vertical is not None:
        for u in range(len(vel)):
            feas[u] &= vertical_feasible(vel[u, 2], pos[u, 2], accels[:, 2], tau, vertical)
    for u in np.flatnonzero(~feas.any(axis=1)):  # the guard of feasible_actions
        feas[u] = feasible_actions(vel[u], accels, tau, v_max, speed_limit,
                                   None if pos is None else pos[u], vertical)
    return feas


@dataclass(frozen=True)
class StageTables:
    """Per-stage, per-UAV data shared by every local game that contains the UAV.

    Attributes
    ----------
    accelerations : ``[A, 2]`` m/s², the action set; coast_action: index of zero acceleration
    candidates, velocities, eval_positions : ``[n, A, 3]`` (m, m/s, m): each UAV's predicted
        position and velocity after one stage per action, and where each action's payoff is
        evaluated (the candidates, or their braking points with ``settle = "braking"``)
    feasible : ``[n, A]`` bool, the actions that respect the speed limit
    effort : ``[A]`` dB, the effort penalty per action (0 unless ``settle`` has "effort")
    roi : the region of interest; cells ``[R, 2]`` m and weights ``[R]`` come from it
    hop_counts : ``[n, n]`` float, the routing view the neighbourhoods come from
    game : the game's settings (hop limit, coverage mode, weights, stopping rule)
    ue_height : m; channel : the channel constants
    """

    accelerations: np.ndarray
    coast_action: int
    candidates: np.ndarray
    velocities: np.ndarray
    eval_positions: np.ndarray
    feasible: np.ndarray
    effort: np.ndarray
    roi: Roi
    hop_counts: np.ndarray
    game: GameParams = field(default_factory=GameParams)
    ue_height: float = 1.5
    channel: ChannelParams = DEFAULT_CHANNEL
    tau: float = 1.0
    v_max: float = 5.0
    #: ``[n, A]`` dB, ``energy_weight`` times each action's predicted energy (kJ), subtracted
    #: from the payoff; None when the weight is 0 (the paper's game; docs/energy.md)
    energy: np.ndarray | None = None

    @classmethod
    def build(cls, uav_pos, uav_vel, roi: Roi, hop_counts, game: GameParams | None = None, *,
              accelerations=None, tau: float = 1.0, v_max: float = 5.0,
              a_brake: float | None = None, ue_height: float = 1.5,
              channel: ChannelParams = DEFAULT_CHANNEL,
              speed_limit: str = "axis", vertical=None, airframe=None) -> StageTables:
        """Every UAV's predictions for every action (the same as
        :meth:`cocogames.game.stage.StageGame.build`, once per stage).

        Parameters
        ----------
        uav_pos, uav_vel : ``[n, 3]`` m, m/s
        roi : Roi
        hop_counts : ``[n, n]`` float (``inf`` = no route)
        game : GameParams (default: the scenario default)
        accelerations : ``[A, 2]`` m/s², default the 7 x 7 grid on [-3, 3]
        speed_limit : how ``v_max`` limits the candidates' velocities (``[swarm] speed_limit``)
        vertical : :class:`~cocogames.models.dynamics.Vertical` or None, the altitude band and
            vertical speed limit of 3D actions (``accelerations`` ``[A, 3]``)
        airframe : AirframeParams of the energy term (default Zeng et al.'s Table I)
        """
        game = GameParams() if game is None else game
        pos = np.asarray(uav_pos, dtype=float)
        vel = np.asarray(uav_vel, dtype=float)
        accels = acceleration_grid() if accelerations is None else np.asarray(accelerations, float)
        cand, vnext, evalp, coast = candidate_points(pos, vel, accels, tau, game.settle, a_brake)
        feas = _feasible_all(vel, accels, tau, v_max, speed_limit, pos, vertical)
        effort = (game.effort_weight * np.einsum("ak,ak->a", accels, accels)
                  if "effort" in game.settle else np.zeros(len(accels)))
        energy = None
        if game.energy_weight > 0:
            from cocogames.models.energy import DEFAULT_AIRFRAME, predicted_energy_j
            energy = game.energy_weight * 1e-3 * predicted_energy_j(
                vel, accels, tau, a=DEFAULT_AIRFRAME if airframe is None else airframe)
        return cls(accels, coast, cand, vnext, evalp, feas, effort, roi,
                   np.asarray(hop_counts, dtype=float), game, float(ue_height), channel,
                   float(tau), float(v_max), energy)

    @property
    def n_uavs(self) -> int:
        return int(self.candidates.shape[0])

    def local_game(self, members) -> LocalGame:
        """The game over ``members`` (global indices, the player first)."""
        members = np.asarray(members, dtype=int)
        return LocalGame(self, members, self.hop_counts[np.ix_(members, members)])


@dataclass(frozen=True)
class LocalGame:
    """One local stage game: the members of ``V_i = {i} ∪ N_i`` (player i first) over the
    stage's :class:`StageTables`.

    Attributes
    ----------
    tables : StageTables
    members : ``[P]`` int, global UAV indices in player order
    hop_counts : ``[P, P]`` float, the members' hop counts; a member's neighbours in the game are
        the members within ``tables.game.hop_limit`` hops
    pinned : ``[P]`` bool or None
        Members whose marginal is given (``pinned_q``) rather than solved for: negotiation
        pins the marginals that neighbours sent. The player (row 0) is never pinned.
    pinned_q : ``[P, A]`` or None, the given marginals (rows of unpinned members unused)
    """

    tables: StageTables
    members: np.ndarray
    hop_counts: np.ndarray
    pinned: np.ndarray | None = None
    pinned_q: np.ndarray | None = None

    def pins(self) -> tuple[np.ndarray, np.ndarray]:
        """``(pinned [P] bool, pinned_q [P, A])``, all unpinned when none are given."""
        P, A = self.n_players, len(self.tables.accelerations)
        if self.pinned is None:
            return np.zeros(P, dtype=bool), np.zeros((P, A))
        return (np.ascontiguousarray(self.pinned, dtype=bool),
                np.ascontiguousarray(self.pinned_q, dtype=float))

    @property
    def n_players(self) -> int:
        return int(self.members.shape[0])

    @property
    def params(self) -> GameParams:
        return self.tables.game

    @property
    def eval_positions(self) -> np.ndarray:
        """``[P, A, 3]`` m."""
        return self.tables.eval_positions[self.members]

    @property
    def velocities(self) -> np.ndarray:
        """``[P, A, 3]`` m/s."""
        return self.tables.velocities[self.members]

    @property
    def feasible(self) -> np.ndarray:
        """``[P, A]`` bool."""
        return self.tables.feasible[self.members]

    def neighbour_lists(self) -> tuple[np.ndarray, np.ndarray]:
        """The players' neighbourhoods in CSR form: ``(ptr [P + 1], idx [E])``, local indices,
        each row sorted."""
        near = self.hop_counts <= self.params.hop_limit
        np.fill_diagonal(near, False)
        src, idx = np.nonzero(near)
        ptr = np.zeros(self.n_players + 1, dtype=np.int64)
        np.cumsum(np.bincount(src, minlength=self.n_players), out=ptr[1:])
        return ptr, idx.astype(np.int64)


@dataclass(frozen=True)
class SolverResult:
    """Outcome of one local game.

    Attributes
    ----------
    marginals : ``[P, A]``, ``Q_i`` per player (zero on infeasible actions, rows sum to 1)
    actions : ``[P]`` int, the executed action of each player (:func:`best_actions`)
    sweeps : int, sweeps performed (an initialisation is not a sweep)
    converged : bool, whether the last sweep changed no marginal by ``tol`` or more
    residual : float, ``max_i max_a |log Q_i(a) - E[M_i(a)] + log Z_i|`` over feasible a
    best_response_gap : float, ``max_i (max_a E[M_i(a)] - E[M_i(actions_i)])``
    build_time_s, solve_time_s : float, time spent building the game and in the sweeps
    """

    marginals: np.ndarray
    actions: np.ndarray
    sweeps: int
    converged: bool
    residual: float
    best_response_gap: float
    build_time_s: float = 0.0
    solve_time_s: float = 0.0
    extra: dict = field(default_factory=dict, repr=False)


class StageSolver(ABC):
    """Solves local stage games. Subclasses set ``name`` and implement :meth:`solve`.

    ``StageSolver()`` with no arguments must solve the scenario's default game; everything a
    game needs travels in the :class:`LocalGame`.
    """

    name: str = ""

    @classmethod
    def from_scenario(cls, scenario) -> StageSolver:
        """The solver for ``scenario`` (the default takes no options)."""
        return cls()

    def warm_up(self) -> None:
        """Compile (or load) the compiled kernels whose use depends on the data, so that no
        stage of a run compiles anything (default: nothing to do). Called by the controller's
        ``reset``, after its warm-up game."""

    def plan_for(self, n_uavs: int) -> None:
        """Told the swarm's size before the games of a stage from the UAVs' own views, one
        per UAV (default: nothing to do; the fast solver sizes its cache of pair tables)."""

    def prepare(self, tables: StageTables) -> Any:
        """Stage-wide work shared by every local game of the stage (default: none). What it
        returns is passed to each :meth:`solve` call of the stage."""
        return None

    @abstractmethod
    def solve(self, game: LocalGame, prepared: Any = None) -> SolverResult:
        """Solve one local game by mean field (SPEC §6, the paper's Algorithm 1)."""

    @staticmethod
    def finish(game: LocalGame, q: np.ndarray, expected: np.ndarray, sweeps: int,
               converged: bool, build_time_s: float = 0.0, solve_time_s: float = 0.0,
               **extra) -> SolverResult:
        """The :class:`SolverResult` of final marginals ``q`` ``[P, A]`` and the expected
        payoffs ``expected`` ``[P, A]`` at them (up to a per-player constant): executed
        actions and diagnostics, the same for every solver."""
        q = np.asarray(q, dtype=float)
        actions = best_actions(q, game.velocities, game.tables.accelerations,
                               *game.params.rest_rule_args())
        free = ~game.pins()[0]  # the diagnostics of the players solved for
        residual, gap = equilibrium_diagnostics(expected[free], game.feasible[free], q[free],
                                                actions[free])
        return SolverResult(q, actions, int(sweeps), bool(converged), residual, gap,
                            build_time_s, solve_time_s, dict(extra))


def best_actions(q: np.ndarray, velocities: np.ndarray, accelerations: np.ndarray,
                 rest_tolerance: float = 0.0, rest_rule: str = "absolute") -> np.ndarray:
    """``argmax_a Q_i(a)`` per player, ties going toward rest.

    Actions whose ``log Q_i`` is within a tolerance of the maximum (that is, whose expected
    payoff is within that many dB of the best: ``log Q_i(a) = E[M_i(a)] - log Z_i``) count as
    tied; with tolerance 0 only exact ties (to 1e-12 in probability) do. The tolerance is
    ``rest_tolerance`` dB with ``rest_rule = "absolute"``; with ``"relative"`` it is
    ``rest_tolerance`` (a fraction) times player i's own payoff range, ``max_a E[M_i(a)] -
    min_a E[M_i(a)]`` over its feasible actions (those with ``Q_i(a) > 0``): what its own
    actions can change in its local game. The relative rule is invariant to a positive scale
    of the payoffs, so it means the same whether the ROI weights a UAV's cells as 1/5 or as
    1/10 000 of the whole. Among the tied actions the one with the smallest predicted speed
    ``|v'|`` wins, then the smallest ``|a|``, then the lowest index.

    Parameters
    ----------
    q : ``[P, A]`` marginals
    velocities : ``[P, A, 3]`` m/s, predicted velocity after the stage per action
    accelerations : ``[A, 2]`` m/s²
    rest_tolerance : dB (``"absolute"``) or a fraction of the payoff range (``"relative"``)
    rest_rule : "absolute" or "relative" (:data:`~cocogames.config.sections.REST_RULES`)
    """
    q = np.asarray(q, dtype=float)
    P, A = q.shape
    if rest_tolerance > 0:
        with np.errstate(divide="ignore"):
            logq = np.log(q)
        top = logq.max(axis=1, keepdims=True)
        if rest_rule == "relative":
            low = np.where(q > 0, logq, np.inf).min(axis=1, keepdims=True)
            ties = logq >= top - rest_tolerance * (top - low)
        else:
            ties = logq >= top - rest_tolerance
    else:
        ties = q >= q.max(axis=1, keepdims=True) - 1e-12
    effort = np.einsum("ak,ak->a", accelerations, accelerations)
    speed = np.round(np.einsum("pak,pak->pa", velocities, velocities), 9)
    return _first_toward_rest(ties, speed, effort).astype(int)


@njit(cache=True, nogil=True)
def _first_toward_rest(ties, speed, effort):
    """Per row of ``ties`` ``[P, A]``, the tied action of least ``speed`` ``[P, A]``, then
    least ``effort`` ``[A]``, then lowest index (a stable sort by (speed, effort) read in
    order)."""
    P, A = ties.shape
    out = np.zeros(P, dtype=np.int64)
    for p in range(P):
        best = -1
        for a in range(A):
            if not ties[p, a]:
                continue
            if best < 0 or speed[p, a] < speed[p, best] or (
                    speed[p, a] == speed[p, best] and effort[a] < effort[best]):
                best = a
        out[p] = max(best, 0)
    return out


def equilibrium_diagnostics(expected: np.ndarray, feasible: np.ndarray, q: np.ndarray,
                            actions: np.ndarray) -> tuple[float, float]:
    """SPEC §6's fixed-point residual and best-response gap; both are invariant to a
    per-player constant in ``expected`` ``[P, A]``."""
    ef = np.where(feasible, expected, -np.inf)
    top = ef.max(axis=1, keepdims=True)
    log_z = top + np.log(np.exp(ef - top).sum(axis=1, keepdims=True))
    with np.errstate(divide="ignore", invalid="ignore"):
        log_q = np.log(q)
        res = np.where(feasible, np.abs(log_q - (ef - log_z)), 0.0)
    gap = top[:, 0] - expected[np.arange(expected.shape[0]), actions]
    return float(res.max()), float(max(gap.max(), 0.0))
