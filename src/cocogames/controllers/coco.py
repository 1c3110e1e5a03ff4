"""The CoCo controller: every UAV plays its local stage game and executes its own action.

``distributed`` (the paper's setting): UAV i builds the game on ``V_i = {i} ∪ N_i`` from what
it knows (members' states, hop counts among them), solves it by mean field and executes its own
argmax. ``centralized``: one game over all UAVs. The ``disk`` baseline is the same controller
with neighbourhoods from a fixed radius instead of routing tables.

The games are solved by a :class:`~cocogames.game.solver.StageSolver` (``[game] solver``).
"""

from __future__ import annotations

import dataclasses
import os
import time

import numpy as np

from cocogames.config.sections import (
    DEFAULT_CHANNEL,
    ChannelParams,
    DiskParams,
    GameParams,
    InformationParams,
    SwarmParams,
    UeParams,
)
from cocogames.game import StageSolver, StageTables, make_solver
from cocogames.models.dynamics import braking_point, predict_intent, swarm_actions, vertical_of
from cocogames.models.graph import (
    HopCounts,
    disk_hop_counts,
    hop_counts_from_links,
    neighbourhoods,
)
from cocogames.models.links import keep_link_actions, lmst_neighbours, physical_range_m

from .base import Controller, Decision, Observation
from .executor import GameExecutor, ThreadExecutor, make_executor

__all__ = ["CocoController", "DiskController", "disk_hop_counts"]


def default_game() -> GameParams:
    """The default scenario's game, its preset-decided keys resolved (``rest_rule``), so that
    a controller built without arguments plays the default run's game."""
    from cocogames.config.scenario import Scenario
    return Scenario().game


def keep_lmst_links(tables: StageTables, pos: np.ndarray, vel: np.ndarray, players,
                    channel: ChannelParams, margin_db: float) -> np.ndarray:
    """Connectivity keeping (``keep_connected = "lmst"``, docs/connectivity.md), in place on
    ``tables.feasible``.

    Each of ``players`` p, from the positions ``pos`` and velocities ``vel`` ``[n, 3]`` (m,
    m/s) it believes now: its local
    minimum spanning tree over the UAVs within the physical range of it
    (:func:`~cocogames.models.links.physical_range_m` at 0 dB;
    :func:`~cocogames.models.links.lmst_neighbours`); of its tree's neighbours j, those whose
    own tree (as p computes it from the same beliefs) has p too: the links of Li, Hou and
    Sha's symmetric topology G0-, which connects what the range graph connects. Each such
    link is judged at the *braking points* (where a UAV comes to rest braking at the largest
    acceleration, :func:`~cocogames.models.dynamics.braking_point`): p keeps its braking
    point after its action within half the keep range (at ``margin_db``) of the midpoint of
    the two ends' braking points now (:func:`~cocogames.models.links.keep_link_actions`), and
    j, running the same rule, keeps the other half, so the two are within the keep range
    whatever each does. Braking at the largest acceleration leaves a braking point where it
    is, so an end whose links were kept can keep every one of them again (the rule looks
    past one stage: a swarm flying apart has to start braking before the link is at its
    edge).

    Returns
    -------
    ``[len(players), 2]`` int: per player, its kept links and how many its actions keep.
    """
    from scipy.spatial import cKDTree

    radius = physical_range_m(channel, 0.0)
    reach = physical_range_m(channel, margin_db)
    cand, feas = tables.candidates, tables.feasible
    a_brake = float(np.abs(tables.accelerations[:, :2]).max()) or 1.0
    pos = np.asarray(pos, dtype=float)
    now = braking_point(pos, np.asarray(vel, dtype=float), a_brake)  # [n, 3]
    tree = cKDTree(pos)

    trees: dict[int, np.ndarray] = {}  # each UAV's tree once (it is asked again as a neighbour)

    def tree_neighbours(u):
        if u not in trees:
            near = np.asarray(tree.query_ball_point(pos[u], radius * (1 + 1e-9)), np.int64)
            order = np.concatenate([[u], np.sort(near[near != u])])
            trees[u] = order[lmst_neighbours(pos[order], radius)]
        return trees[u]

    out = np.zeros((len(players), 2), dtype=np.int64)
    for k, p in enumerate(players):
        nb = np.array([j for j in tree_neighbours(p) if p in tree_neighbours(j)], np.int64)
        if not len(nb):
            continue
        own = braking_point(cand[p], tables.velocities[p], a_brake)
        targets = 0.5 * (now[p][None, :] + now[nb])
        feas[p], kept = keep_link_actions(own, feas[p], targets, reach)
        out[k] = len(nb), kept
    return out


class CocoController(Controller):
    """CoCo graphical-game controller (accelerations, double integrator).

    Parameters
    ----------
    game : GameParams, default the scenario default
        Hop limit, coverage mode, weights, settling, stopping rule, solver and threads.
    swarm : SwarmParams, default the scenario default
        The action grid (``accel_max``, ``accel_step``).
    channel : ChannelParams; ue_height : float (m)
    solver : StageSolver, optional
        Overrides ``game.solver`` (an instance, e.g. a solver under test).

    The local games are solved through :attr:`executor` (a
    :class:`~cocogames.controllers.executor.GameExecutor`; ``coco run --ray`` sets one that
    spreads them over a Ray cluster). The default, a
    :class:`~cocogames.controllers.executor.ThreadExecutor`: ``game.threads`` > 1 (0 = one per
    core) solves them in a thread pool when there are at least :attr:`MIN_GAMES_FOR_THREADS` of
    them (the compiled kernels release the GIL; the games are independent, so the answers do
    not depend on it). Measured on the 2-core machine with the other core idle: a 256-UAV stage
    of the ``scale`` preset takes 0.69 s with 2 threads against 1.20 s with 1.
    """

    #: below this many local games a stage is too short for a thread pool to pay
    MIN_GAMES_FOR_THREADS = 32

    name = "coco"

    def __init__(self, game: GameParams | None = None, *, swarm: SwarmParams | None = None,
                 channel: ChannelParams = DEFAULT_CHANNEL, ue_height: float | None = None,
                 solver: StageSolver | None = None, airframe=None,
                 information: InformationParams | None = None):
        self.game = default_game() if game is None else game
        self.airframe = airframe  # of the payoff's energy term (None: Zeng et al.'s)
        swarm = SwarmParams() if swarm is None else swarm
        self.accelerations = swarm_actions(swarm)  # [A, 2], or [A, 3] with altitude decisions
        self.vertical = vertical_of(swarm)
        self.channel = channel
        self.ue_height = UeParams().height if ue_height is None else float(ue_height)
        self.solver = solver if solver is not None else make_solver(self.game.solver)
        self.threads = max(1, self.game.threads or os.cpu_count() or 1)
        #: where the local games are solved (see :mod:`cocogames.controllers.executor`)
        self.executor: GameExecutor = make_executor(self.game.executor,
                                                    self.threads, self.MIN_GAMES_FOR_THREADS)
        info = InformationParams() if information is None else information
        #: ``[information] intentions``: beacons carry the executed command, receivers predict
        #: along it (:func:`~cocogames.models.dynamics.predict_intended`)
        self.intentions = bool(info.intentions)
        #: ``[information] negotiation_rounds``: rounds of distributed mean field per stage
        self.negotiation_rounds = int(info.negotiation_rounds)
        #: ``[information] negotiation_message``: "marginal" (Q_i) or "action" (a point mass)
        self.negotiation_message = info.negotiation_message
        #: the last decision's accelerations ``[n, 2]`` and the time it holds until
        self._intent: tuple[np.ndarray, float] | None = None
        #: the marginals heard in this stage's negotiation (see :meth:`negotiate`)
        self._heard = None

    def __getstate__(self):
        # a controller sent to a worker (with a stage's shared inputs) solves there in turn
        state = dict(self.__dict__)
        state["executor"] = ThreadExecutor(1)
        return state

    @classmethod
    def from_scenario(cls, scenario) -> CocoController:
        return cls(scenario.game, swarm=scenario.swarm, channel=scenario.channel,
                   ue_height=scenario.ues.height, airframe=scenario.airframe,
                   information=scenario.information)

    @property
    def hop_limit(self) -> int:
        return self.game.hop_limit

    def reset(self, n_uavs: int, seed: int, rng: np.random.Generator | None = None) -> None:
        """Warm up: solve a tiny stage (two UAVs, a few cells) with this controller's settings,
        so that compiling (or loading) the solver's kernels happens here, before the first
        timed stage, and never counts as ``stage_time_s``."""
        super().reset(n_uavs, seed, rng)
        from cocogames.models.roi import Roi
        roi = Roi.from_ue_positions([[0.0, 0.0], [20.0, 5.0], [-10.0, 15.0]])
        pos = np.array([[0.0, 0.0, 20.0], [15.0, 0.0, 20.0]])
        hops = np.array([[0.0, 1.0], [1.0, 0.0]])
        self.act(Observation(t=0.0, uav_pos=pos, uav_vel=np.zeros_like(pos), roi=roi,
                             hop_counts=hops, tau=1.0, v_max=5.0))
        self.solver.warm_up()
        self._intent = self._heard = None

    def beacon_payload(self) -> np.ndarray | None:
        """With ``[information] intentions``: each UAV's executed acceleration this stage and
        the time it holds until, ``[n, 3]`` (``ax, ay`` m/s², ``t_end`` s); else nothing."""
        if not self.intentions or self._intent is None:
            return None
        accel, until = self._intent
        return np.column_stack([accel, np.full(len(accel), until)])

    def view(self, obs: Observation, i: int):
        """UAV i's :class:`~cocogames.world.beliefs.LocalView`, its beliefs predicted along the
        intentions their messages carried (``[information] intentions``; at constant velocity
        otherwise, and for a message without one)."""
        view = obs.view(i)
        pay = view.payload
        if not self.intentions or pay is None or pay.shape[1] < 3 or len(view.ids) < 2:
            return view
        age = view.age[1:]
        sent_pos = view.pos[1:] - view.vel[1:] * age[:, None]  # the state the message carried
        pos, vel = predict_intent(sent_pos, view.vel[1:], age, obs.t - age, pay[1:])
        return dataclasses.replace(view, pos=np.vstack([view.pos[:1], pos]),
                                   vel=np.vstack([view.vel[:1], vel]))

    def neighbourhood_hop_counts(self, obs: Observation) -> np.ndarray:
        """The hop counts the games are built on: the routing view."""
        return obs.hop_counts

    def act(self, obs: Observation) -> Decision:
        if not obs.perfect and self.game.solve == "distributed":
            decision = self._act_from_beliefs(obs)
        else:
            decision = self._act_perfect(obs)
        self._heard = None
        return decision

    def flying(self, decision: Decision, until: float) -> None:
        """Keep the flown command for the beacons' intentions (an acceleration; a velocity
        decision's receivers predict at the held velocity: NaN)."""
        command = np.asarray(decision.command, dtype=float)[:, :2]  # x, y (z: constant vz)
        accel = command if decision.kind == "acceleration" else np.full(command.shape, np.nan)
        self._intent = (accel, float(until))

    # --- decisions from beliefs (network information) --------------------------------------

    def local_members(self, obs: Observation, i: int):
        """UAV i's game from its own view: ``(ids, pos, vel, hop_counts)`` of ``{i} ∪ N_i``,
        i first.

        ``N_i``: every UAV i holds a fresh belief of (a state message from it reached i within
        ``max_age``). Such a message is itself evidence of k-hop adjacency: its sender
        addressed it to the UAVs within ``hop_limit`` hops of its own routing view, and it
        crossed the network. i's routing table row is not required on top: with per-packet
        fading, routes to UAVs at the edge of the range come and go from one table read to
        the next (docs/ns3.md, "Why the swarm did not settle"), while the belief stays. A UAV
        in i's routing table of which i holds no fresh state cannot be a member (i does not
        know where it is). Positions and velocities are i's predictions; hop counts among the
        other members come from the neighbour lists they sent (and i's own); i's own row is
        its routing-table hop count where it has a route within ``hop_limit``, else the hop
        count over those lists capped at ``hop_limit``, so that i's neighbours in the game
        are exactly ``N_i``. Hop counts among the others are searched up to ``hop_limit``
        only (``inf`` beyond: a game reads only whether a count is within the limit)."""
        view = self.view(obs, i)
        k = self.game.hop_limit
        ids = view.ids  # i first, then every UAV with a fresh belief
        hops = hop_counts_from_links(view.links, max_hops=k)  # only <= k is read
        row = obs.hop_counts[i, ids]
        row = np.where(row <= k, row, np.minimum(hops[0], k))
        row[0] = 0.0
        hops[0, :] = hops[:, 0] = row  # N_i: exactly the members
        return ids, view.pos, view.vel, hops

    def local_rows(self, obs: Observation, i: int, view) -> np.ndarray:
        """The rows of UAV i's ``view`` that are members of its game, i first: every row (i,
        then every UAV i holds a fresh belief of; see :meth:`local_members`). The env's
        neighbourhoods use this rule too."""
        return np.arange(len(view.ids))

    def _solve_views(self, obs: Observation) -> list:
        """Every UAV's game from its own view, solved: ``(ids, pinned, result)`` per UAV.
        Members whose marginal UAV i heard in the stage's negotiation (:meth:`hear`) are pinned
        to it (renormalised over the actions i's game deems feasible for them; left free where
        it puts no mass there)."""
        heard = self._heard
        self.solver.plan_for(obs.n_uavs)

        def solve(shared, i):  # a function of its arguments only: executors may ship it
            self, obs, heard = shared
            ids, pos, vel, hops = self.local_members(obs, i)
            tables = StageTables.build(pos, vel, obs.roi, hops, self.game,
                                       accelerations=self.accelerations, tau=obs.tau,
                                       v_max=obs.v_max, speed_limit=obs.speed_limit,
                                       vertical=self.vertical, airframe=self.airframe,
                                       ue_height=self.ue_height, channel=self.channel)
            if self.game.keep_connected == "lmst":
                # every member's actions, as i predicts the rule from i's beliefs: i's own
                # row is what i flies; the others' rows are what i expects its neighbours
                # to be allowed (left free, i's game would plan against actions they cannot
                # take, and disagree with what they do: docs/connectivity.md)
                keep_lmst_links(tables, pos, vel, range(len(ids)), self.channel,
                                self.game.keep_margin_db)
            game = tables.local_game(np.arange(len(ids)))
            pinned = None
            if heard is not None and len(heard):
                at = heard.lookup(i, ids[1:])
                got = at >= 0
                if got.any():
                    qq = np.zeros((len(ids), len(self.accelerations)))
                    rows = np.flatnonzero(got) + 1
                    qq[rows] = np.where(tables.feasible[rows], heard.q[at[got]], 0.0)
                    mass = qq.sum(axis=1)
                    pinned = np.zeros(len(ids), bool)
                    pinned[rows] = mass[rows] > 1e-12
                    qq[pinned] /= mass[pinned, None]
                    game = dataclasses.replace(game, pinned=pinned, pinned_q=qq)
            res = self.solver.solve(game, self.solver.prepare(tables))
            return ids, pinned, res

        return self.executor.map(solve, (self, obs, heard), range(obs.n_uavs))

    def negotiate(self, obs: Observation, heard) -> np.ndarray:
        """One round of negotiation: every UAV solves its game from its view with the marginals
        it has heard pinned, and sends its own marginal ``Q_i`` ``[n, A]`` (or, with
        ``negotiation_message = "action"``, the action its game chose, as a point mass)."""
        self._heard = heard
        solved = self._solve_views(obs)
        if self.negotiation_message == "action":
            sent = np.zeros((obs.n_uavs, len(self.accelerations)))
            sent[np.arange(obs.n_uavs), [res.actions[0] for _, _, res in solved]] = 1.0
            return sent
        return np.array([res.marginals[0] for _, _, res in solved])

    def hear(self, heard) -> None:
        self._heard = heard

    def _act_from_beliefs(self, obs: Observation) -> Decision:
        t0 = time.perf_counter()
        solved = self._solve_views(obs)
        actions = np.array([res.actions[0] for _, _, res in solved], dtype=int)
        # decision agreement: over the members whose action i's game computed (not pinned)
        agree = []
        for ids, pinned, res in solved:
            own = np.ones(len(ids), bool) if pinned is None else ~pinned
            own[0] = False
            agree.append(res.actions[own] == actions[ids[own]])
        agree = np.concatenate(agree) if agree else np.zeros(0, bool)
        return Decision.accelerations(
            self.accelerations[actions], obs, neighbourhoods=[ids[1:] for ids, _, _ in solved],
            sweeps=max(res.sweeps for _, _, res in solved),
            converged=all(res.converged for _, _, res in solved),
            residual=max(res.residual for _, _, res in solved),
            best_response_gap=max(res.best_response_gap for _, _, res in solved),
            coverage_time_s=sum(res.build_time_s for _, _, res in solved),
            mean_field_time_s=sum(res.solve_time_s for _, _, res in solved),
            decision_agreement=float(agree.mean()) if len(agree) else float("nan"),
            stage_solve_time_s=time.perf_counter() - t0)

    # --- decisions from the truth (perfect information) ------------------------------------

    def _act_perfect(self, obs: Observation) -> Decision:
        hop_counts = self.neighbourhood_hop_counts(obs)
        n = obs.n_uavs
        k = self.game.hop_limit
        centralized = self.game.solve == "centralized"
        if centralized:
            groups = [np.arange(n)]
        else:
            groups = [np.concatenate([[i], nb])
                      for i, nb in enumerate(neighbourhoods(hop_counts, k))]
        t0 = time.perf_counter()
        tables = StageTables.build(obs.uav_pos, obs.uav_vel, obs.roi, hop_counts, self.game,
                                   accelerations=self.accelerations, tau=obs.tau,
                                   v_max=obs.v_max, speed_limit=obs.speed_limit,
                                   vertical=self.vertical, airframe=self.airframe,
                                   ue_height=self.ue_height, channel=self.channel)
        if self.game.keep_connected == "lmst":  # every UAV's own actions, from the truth
            keep_lmst_links(tables, obs.uav_pos, obs.uav_vel, range(n), self.channel,
                            self.game.keep_margin_db)
        prepared = self.solver.prepare(tables)
        t_build = time.perf_counter() - t0

        def solve(shared, members):  # a function of its arguments only: executors may ship it
            solver, tables, prepared = shared
            return solver.solve(tables.local_game(members), prepared)

        solved = self.executor.map(solve, (self.solver, tables, prepared), groups)
        actions = np.zeros(n, dtype=int)
        sweeps, converged, residual, gap, t_solve = 0, True, 0.0, 0.0, 0.0
        chosen = []  # (the members' actions in each game) for the decision agreement
        for gi, res in enumerate(solved):
            chosen.append((groups[gi], res.actions))
            t_build += res.build_time_s
            t_solve += res.solve_time_s
            if centralized:
                actions[:] = res.actions
            else:
                actions[gi] = res.actions[0]
            sweeps = max(sweeps, res.sweeps)
            converged = converged and res.converged
            residual = max(residual, res.residual)
            gap = max(gap, res.best_response_gap)
        agree = np.concatenate([acts[1:] == actions[ids[1:]] for ids, acts in chosen]) \
            if not centralized else np.zeros(0, bool)
        return Decision.accelerations(
            self.accelerations[actions], obs, hop_counts=hop_counts, hop_limit=k,
            sweeps=sweeps, converged=converged, residual=residual, best_response_gap=gap,
            coverage_time_s=t_build, mean_field_time_s=t_solve,
            decision_agreement=float(agree.mean()) if len(agree) else float("nan"))


class DiskController(CocoController):
    """The disk-model baseline: the CoCo game with ``N_i`` = the UAVs within ``radius`` m
    (``[disk] radius``), one hop, no routing and no fading."""

    name = "disk"

    def __init__(self, game: GameParams | None = None, *, radius: float | None = None,
                 keep_connected: str | None = None, **kwargs):
        game = default_game() if game is None else game
        keep = DiskParams().keep_connected if keep_connected is None else keep_connected
        super().__init__(dataclasses.replace(game, hop_limit=1, keep_connected=keep), **kwargs)
        self.radius = DiskParams().radius if radius is None else float(radius)

    @classmethod
    def from_scenario(cls, scenario) -> DiskController:
        return cls(scenario.game, radius=scenario.disk.radius,
                   keep_connected=scenario.disk.keep_connected, swarm=scenario.swarm,
                   channel=scenario.channel, ue_height=scenario.ues.height,
                   airframe=scenario.airframe, information=scenario.information)

    def neighbourhood_hop_counts(self, obs: Observation) -> HopCounts:
        return disk_hop_counts(obs.uav_pos, self.radius, self.hop_limit)

    def local_members(self, obs: Observation, i: int):
        """UAV i's disk game from its own view: the UAVs it *believes* are within the radius
        (fresh beliefs only: it knows of them only through messages that arrived), one hop
        apart wherever their believed positions are within the radius of each other."""
        view = self.view(obs, i)
        d = np.linalg.norm(view.pos - view.pos[0], axis=1)
        sel = np.flatnonzero(d <= self.radius)                    # includes i itself
        sel = sel[np.argsort(sel != 0, kind="stable")]
        return view.ids[sel], view.pos[sel], view.vel[sel], disk_hop_counts(view.pos[sel],
                                                                            self.radius)
