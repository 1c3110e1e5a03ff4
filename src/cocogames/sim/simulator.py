"""The simulator: owns the clock, the state and the random streams; calls the pure maths.

Each stage at ``t = 0, tau, ..., duration``: rebuild the ROI from the UEs, step the network
backend, ask the controller, record one metrics row, one trajectory row per agent and one
``beliefs.parquet`` row per pair (i, j in N_i) the decision used, then (but after the last
stage) integrate the UAVs and UEs over the stage.

:meth:`Simulator.run` can be stopped (``stop``): before a stage, or inside one by the
controller's :class:`~cocogames.controllers.executor.GameExecutor` between its local games
(:class:`~cocogames.controllers.executor.StageCancelled`). The stage in progress is then
dropped whole: nothing of it is recorded, and the result holds the stages done, marked
partial.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import pandas as pd

from cocogames.config import Scenario
from cocogames.config.streams import CONTROLLER_STREAM, stream
from cocogames.controllers import Controller, Decision, Observation, make_controller
from cocogames.controllers.executor import GameExecutor, StageCancelled
from cocogames.game.stage import height_gap, payoff_at_positions
from cocogames.models.channel import coverage_horizon_m
from cocogames.models.dynamics import vertical_of
from cocogames.models.energy import propulsion_power_w, stage_energy_j
from cocogames.models.graph import HopCounts, LinkGraph, neighbourhoods
from cocogames.models.links import physical_links
from cocogames.models.roi import Roi
from cocogames.network import NetworkBackend, NetworkState, make_backend
from cocogames.world.swarm import initial_uav_state
from cocogames.world.ues import make_ue_motion, roi_of

from . import metrics as M
from .checks import check_decision
from .messages import MessageLayer
from .preflight import check_fits
from .result import SimulationResult

__all__ = ["Simulator", "simulate", "resolve_plugins", "compile_kernels"]

#: the settings whose kernels :func:`compile_kernels` has compiled in this process
_WARM: set = set()
#: the warm-up run's swarm and UE counts, and its stages
WARM_UP_UAVS, WARM_UP_UES, WARM_UP_STAGES = 5, 5, 3


def compile_kernels(scenario: Scenario, controller_cls: type) -> None:
    """Compile (or load from numba's cache) every compiled kernel a run of ``scenario`` uses,
    by flying a throwaway run of the same settings with a few UAVs for a few stages on the
    embedded network: the controller (its games, both information paths it takes), the
    message layer, the routing and the metrics. Numba compiles per argument types, not sizes,
    so the real run's stages then compile nothing, and compiling never counts as a stage's
    time. Once per process for each set of settings (the seed and the sizes aside); its
    random streams are its own, so the real run is unchanged. A controller that is not built
    in is never run here (its errors belong to its own run, and it may have side effects):
    the warm-up flies CoCo instead, which compiles the message layer, routing and metrics.
    """
    key = (controller_cls, scenario.controller, scenario.information, scenario.game,
           scenario.disk, scenario.adaptive, scenario.channel, scenario.ues.motion)
    if key in _WARM:
        return
    _WARM.add(key)  # first, so that the warm-up run does not warm up again
    sc = scenario.replace(duration=(WARM_UP_STAGES - 1) * scenario.stage_period,
                          backend="analytic", swarm__n_uavs=min(WARM_UP_UAVS,
                                                                scenario.swarm.n_uavs),
                          ues__n_ues=min(WARM_UP_UES, scenario.ues.n_ues))
    if not controller_cls.__module__.startswith("cocogames."):
        sc = sc.replace(controller="coco")
        controller_cls = type(make_controller(sc))
    Simulator(sc, controller=controller_cls.from_scenario(sc), warm_up=False).run()


def resolve_plugins(scenario: Scenario) -> dict[str, tuple[str, type]]:
    """Every plug-in ``scenario`` names, resolved and checked before anything is built.

    Returns scenario key -> (name, class) for ``scenario.controller``, ``scenario.backend`` and
    ``game.solver``. A name that is not a subclass of its interface raises a one-line
    :class:`~cocogames.config.ConfigError`, and nothing of it (nor of the other plug-ins) has
    been called yet; a ``package.module:Class`` name has imported its module, though, which
    runs that module's top-level code.
    """
    from cocogames import controllers, game, network
    return {key: (name, registry.resolve(name)) for key, name, registry in (
        ("scenario.controller", scenario.controller, controllers.REGISTRY),
        ("scenario.backend", scenario.backend, network.REGISTRY),
        ("game.solver", scenario.game.solver, game.REGISTRY))}


class Simulator:
    """One run of a scenario, stage by stage.

    Parameters
    ----------
    scenario : Scenario
    controller : Controller, optional (default: the one the scenario names)
    backend : NetworkBackend, optional (default: the one the scenario names)
    all_routes : bool
        Have the backend report every route (the environment's observations show far
        ones); by default only those within the scenario's hop limit, all the run reads
        (the disk baseline's 1 hop lies within it).
    warm_up : compile the compiled kernels the run will use before its first stage (see
        :func:`compile_kernels`), so that compiling never counts as a stage's time
    """

    def __init__(self, scenario: Scenario, controller: Controller | None = None,
                 backend: NetworkBackend | None = None, *, all_routes: bool = False,
                 warm_up: bool = True):
        check_fits(scenario)  # a run that cannot fit in memory is refused before it starts
        if controller is None or backend is None:
            resolve_plugins(scenario)  # every plug-in checked before any is built
        self.scenario = scenario
        self.controller = controller if controller is not None else make_controller(scenario)
        self.backend = backend if backend is not None else make_backend(scenario)
        self.uav_pos, self.uav_vel = initial_uav_state(scenario)
        self.ues = make_ue_motion(scenario)
        self.ue_vel = np.zeros((scenario.ues.n_ues, 2))
        self.stage = 0
        self.t = 0.0
        #: every UAV's propulsion energy since the start ``[n]`` J, and its mean power over the
        #: stage flown last ``[n]`` W (before the first stage: P of its start speed, hover at
        #: rest); :mod:`cocogames.models.energy`
        self.energy_j = np.zeros(scenario.swarm.n_uavs)
        self.power_w = propulsion_power_w(np.linalg.norm(self.uav_vel[:, :2], axis=1),
                                          scenario.airframe)
        self.controller.reset(scenario.swarm.n_uavs, scenario.seed,
                              rng=stream(scenario.seed, CONTROLLER_STREAM))
        if warm_up:
            compile_kernels(scenario, type(self.controller))
        self.rows: list[dict] = []
        self.traj = _Trajectory(scenario.swarm.n_uavs, scenario.ues.n_ues, scenario.n_stages)
        #: the first stage's ROI and the last one's (the others are a deterministic function
        #: of the recorded UE positions, ``roi_of``, as :func:`~cocogames.sim.result.read_run`
        #: rebuilds them; a city run of 4000 UAVs kept 2.3 MB a stage in them)
        self.rois: list[Roi] = []
        #: the last stage's instantaneous one-hop links (sparse)
        self.links = LinkGraph(scenario.swarm.n_uavs)
        #: per stage, the routing view's one-hop pairs ``[L, 2]`` (i < j); see ``links.parquet``
        self.routing_links: list[np.ndarray] = []
        #: per stage, what every UAV decided from (``beliefs.parquet``): ``(i, j, age_s, heard,
        #: hops)`` arrays over the pairs j in N_i
        self.used_beliefs: list[tuple] = []
        #: the last stage's wall time per part, s: roi, network (the backend's step), messages
        #: (beliefs in, the stage's round out), controller, metrics, recording
        self.timings: dict[str, float] = {}
        self.backend.reset(None if all_routes else max(1, int(scenario.game.hop_limit)))
        self._observed = None  # (obs, net, roi, roi time, network time) between the halves
        self.negotiation_s = 0.0
        #: the wall time (s) of the stages done before the checkpoint this run resumed from
        self.wall_before_s = 0.0
        self._cancelled = False  # a stage was dropped mid-way (StageCancelled): the run ended
        self.messages = (MessageLayer(scenario, self.backend,
                                      intentions=getattr(self.controller, "intentions", False))
                         if scenario.information.mode == "network" else None)
        if self.messages is not None:  # a first round at the start state, before stage 0
            self.messages.send_initial(self.uav_pos, self.uav_vel)

    @property
    def done(self) -> bool:
        return self.stage >= self.scenario.n_stages

    def step(self) -> dict:
        """Run one stage; returns its metrics row.

        If the controller's executor raises
        :class:`~cocogames.controllers.executor.StageCancelled` (a stop request between the
        stage's games), the stage is dropped: nothing of it is recorded (:meth:`result` holds
        the stages before it, the last one's links included), the exception propagates, and
        the run cannot go on (the network and the beliefs have moved into the dropped stage).
        """
        links = self.links
        obs = self.observe()
        t2 = time.perf_counter()
        try:
            decision = self.controller.act(obs)
        except StageCancelled:
            self._observed, self.links, self._cancelled = None, links, True
            raise
        return self.apply(decision, time.perf_counter() - t2 + self.negotiation_s)

    # --- the two halves of step(): an environment (cocogames.env) decides in between ---------

    def observe(self) -> Observation:
        """The first half of :meth:`step`: the stage's ROI, routing view and knowledge, as the
        controller sees them. Follow it with :meth:`apply` of a decision for this stage."""
        if self._observed is not None:
            raise RuntimeError("observe() twice: apply() a decision for this stage first")
        if self._cancelled:
            raise RuntimeError("this run was stopped inside a stage; start a new Simulator")
        sc = self.scenario
        t0 = time.perf_counter()
        roi = roi_of(sc, self.ues.pos[:, :2])
        t1 = time.perf_counter()
        net = self.backend.step(self.uav_pos, self.t)
        self.links = net.links
        #: the network's answer at the stage observed last (routing view, links, heard links)
        self.network_state = net
        t2 = time.perf_counter()
        knowledge = None
        if self.messages is not None:
            knowledge = self.messages.knowledge(self.t, net, self.uav_pos, self.uav_vel)
        obs = Observation(t=self.t, uav_pos=self.uav_pos.copy(), uav_vel=self.uav_vel.copy(),
                          roi=roi, hop_counts=net.hop_counts, tau=sc.stage_period,
                          v_max=sc.swarm.v_max, knowledge=knowledge,
                          speed_limit=sc.swarm.speed_limit)
        t3 = time.perf_counter()
        #: the last stage's negotiation wall time, s (the rounds' games and messages)
        self.negotiation_s = 0.0
        if knowledge is not None and getattr(self.controller, "negotiation_rounds", 0) > 0:
            self.controller.hear(self.messages.negotiate(self.t, self.controller, obs))
            self.negotiation_s = time.perf_counter() - t3
        self._observed = (obs, net, roi, t1 - t0, t2 - t1, t3 - t2)
        return obs

    def apply(self, decision: Decision, stage_time: float = float("nan")) -> dict:
        """The second half of :meth:`step`: record the stage observed last with ``decision``
        (its metrics row and trajectory rows) and, but at the last stage, fly it. ``stage_time``
        (s) is the time the decision took, the ``stage_time_s`` metric. Returns the row."""
        if self._observed is None:
            raise RuntimeError("apply() without observe(): observe the stage first")
        obs, net, roi, t_roi, t_net, t_msg = self._observed
        self._observed = None
        sc = self.scenario
        t3 = time.perf_counter()
        check_decision(decision, self.controller, self.stage, self.t, sc.swarm.n_uavs,
                       axes=3 if sc.swarm.altitude_decisions else 2)
        row = self._metrics_row(obs, net, decision, stage_time)
        t4 = time.perf_counter()
        self.rows.append(row)
        self.rois = [*self.rois[:1], roi]  # the first stage's, and this one
        self.routing_links.append(M.one_hop_pairs(net.hop_counts))
        self.traj.record(self.t, self.uav_pos, self.uav_vel, self.ues.pos, self.ue_vel)
        t5 = time.perf_counter()
        if self.stage < sc.n_stages - 1:
            if self.messages is not None:  # this stage's round, from the states along it
                self.controller.flying(decision, self.t + sc.stage_period)
                self.messages.send_stage(self.t, net, self.uav_pos, self.uav_vel, decision,
                                         self.controller.beacon_payload())
            t_msg += time.perf_counter() - t5
            self._advance(decision)
        self.timings = {"roi": t_roi, "network": t_net, "messages": t_msg,
                        "controller": stage_time, "metrics": t4 - t3, "recording": t5 - t4,
                        "negotiation": self.negotiation_s}
        self.stage += 1
        self.t = self.stage * sc.stage_period
        return row

    def _metrics_row(self, obs: Observation, net: NetworkState, decision: Decision,
                     stage_time: float) -> dict:
        """One stage's metrics, computed the same way for every controller: the payoff M_i at
        the planned positions over the decision's own neighbourhoods (a controller that plays
        no game is scored over the routing view with the scenario's hop limit), the network's
        structure from the routing view."""
        sc = self.scenario
        hop_counts = decision.hop_counts if decision.hop_counts is not None else net.hop_counts
        hop_limit = decision.hop_limit if decision.hop_limit is not None else sc.game.hop_limit
        used = (decision.neighbourhoods if decision.neighbourhoods is not None
                else neighbourhoods(hop_counts, hop_limit))
        gap = (height_gap(decision.planned_pos, sc.ues.height) if sc.swarm.altitude_decisions
               else sc.swarm.altitude - sc.ues.height)
        payoff = payoff_at_positions(decision.planned_pos, obs.roi, used, sc.game.alpha_a,
                                     sc.game.alpha_b, sc.ues.height, sc.channel,
                                     coverage_horizon_m(sc.game, sc.channel, gap))
        faded = self.backend.ue_best_rss_faded_dbm(self.uav_pos, self.ues.pos)
        self.used_beliefs.append(self._used_beliefs(used, net))
        info_metrics = (self.messages.metrics(decision, self.uav_pos, self.t)
                        if self.messages is not None else M.perfect_information_metrics())
        row = {
            **info_metrics,
            "t": float(self.t),
            "avg_ue_rss_dbm": M.avg_ue_rss_dbm(self.uav_pos, self.ues.pos, sc.channel),
            "avg_ue_rss_faded_dbm": float(np.asarray(faded).mean()),
            **M.sinr_metrics(self.uav_pos, self.ues.pos, sc.channel),
            "mean_payoff": float(payoff.mean()),
            **M.network_metrics(net.hop_counts),
            **M.connectivity_metrics(net.heard, physical_links(
                self.uav_pos, sc.channel, sc.network.physical_margin_db)),
            "mean_neighbourhood_size": float(np.mean([len(nb) for nb in used])),
        }
        info = decision.info
        for key in ("sweeps", "converged", "residual", "best_response_gap",
                    "coverage_time_s", "mean_field_time_s", "decision_agreement"):
            row[key] = info.get(key, np.nan)
        row["stage_time_s"] = stage_time
        row["mean_speed"] = M.mean_speed(self.uav_vel)
        row["power_w"] = float(self.power_w.mean())
        row["energy_j"] = float(self.energy_j.mean())
        return {c: row[c] for c in M.METRIC_COLUMNS}

    def _used_beliefs(self, used, net: NetworkState) -> tuple:
        """The stage's rows of ``beliefs.parquet``: per pair j in N_i, the age of i's belief of
        j and whether i heard j since the last decision (with perfect information every state
        is exact and known: age 0, heard), and the routing view's hop count from i to j."""
        sizes = [len(nb) for nb in used]
        i = np.repeat(np.arange(len(used), dtype=np.int32), sizes)
        j = (np.concatenate([np.asarray(nb) for nb in used]).astype(np.int32) if sum(sizes)
             else np.zeros(0, np.int32))
        if self.messages is not None:
            age, heard = self.messages.used_beliefs(used, self.t)
        else:
            age, heard = np.zeros(len(i)), np.ones(len(i), bool)
        hops = HopCounts.coerce(net.hop_counts).lookup(i, j).astype(np.float32)
        return i, j, age, heard, hops

    def _advance(self, decision) -> None:
        sc = self.scenario
        pos0, vel0 = self.uav_pos, self.uav_vel
        self.uav_pos, self.uav_vel = decision.integrate(pos0, vel0, sc.stage_period, sc.dt,
                                                        sc.swarm.v_max,
                                                        speed_limit=sc.swarm.speed_limit,
                                                        vertical=vertical_of(sc.swarm))
        self._account_energy(decision, pos0, vel0)
        before = self.ues.pos[:, :2].copy()
        self.ues.advance(self.t, sc.stage_period)
        self.ue_vel = (self.ues.pos[:, :2] - before) / sc.stage_period

    def _account_energy(self, decision, pos0: np.ndarray, vel0: np.ndarray) -> None:
        """The stage's propulsion energy from its ``dt`` sub-steps (the states the stage flew
        through, :func:`~cocogames.models.energy.stage_energy_j`): into :attr:`energy_j`,
        and its mean power into :attr:`power_w`."""
        sc = self.scenario
        _, vs = decision.integrate(pos0, vel0, sc.stage_period, sc.dt, sc.swarm.v_max,
                                   substeps=True, speed_limit=sc.swarm.speed_limit,
                                   vertical=vertical_of(sc.swarm))
        e = stage_energy_j(vs, self.uav_vel, self.uav_pos[:, 2] - pos0[:, 2],
                           sc.stage_period / len(vs), vel_start=vel0, a=sc.airframe)
        self.energy_j = self.energy_j + e
        self.power_w = e / sc.stage_period

    def run(self, progress: Callable[[int, int, dict], None] | None = None, stop=None,
            games: Callable[[int, int], None] | None = None,
            checkpoint=None) -> SimulationResult:
        """Run every remaining stage; returns the result.

        Parameters
        ----------
        progress : ``progress(done, total, row)``, called after each stage
        stop : anything with a ``requested`` attribute (a
            ``cocogames.sim.signals.StopRequest``). Once it is true the run ends: it is
            looked at before each stage and, through the controller's executor, between the
            local games of a stage (the stage in progress is then dropped; a controller
            without an executor, or an executor that ignores it, finishes the stage). The
            result then holds the stages done, with ``partial`` set.
        games : ``games(done, total)``, called as the controller's executor solves a stage's
            local games (nothing for a controller without an executor)
        checkpoint : a :class:`~cocogames.sim.checkpoint.Checkpointer`, told after each stage
            (it writes the run's state every so often, so that a killed run resumes; the
            result's wall time includes that of the stages done before the checkpoint this
            simulator was loaded from, :attr:`wall_before_s`)
        """
        start = time.perf_counter()
        executor = getattr(self.controller, "executor", None)
        watched = isinstance(executor, GameExecutor)
        if watched:
            executor.stop, executor.on_games = stop, games
        stopped = False
        try:
            while not self.done:
                if stop is not None and stop.requested:
                    stopped = True
                    break
                try:
                    row = self.step()
                except StageCancelled:
                    stopped = True
                    break
                if checkpoint is not None:
                    checkpoint.after_stage(self)
                if progress is not None:
                    progress(self.stage, self.scenario.n_stages, row)
        finally:
            if watched:
                executor.stop = executor.on_games = None
            self.backend.close()
        result = self.result(self.wall_before_s + time.perf_counter() - start)
        result.partial = stopped
        return result

    def result(self, wall_time_s: float = 0.0) -> SimulationResult:
        metrics = pd.DataFrame(self.rows, columns=list(M.METRIC_COLUMNS))
        metrics["converged"] = metrics["converged"].astype("boolean")
        return SimulationResult(self.scenario, metrics, self.traj.frame(), self.links.toarray(),
                                self.rois, wall_time_s,
                                links=M.links_frame(metrics["t"], self.routing_links),
                                beliefs=M.beliefs_frame(metrics["t"], self.used_beliefs))


#: the columns of the trajectory table, in order (``vz``: the vertical speed, 0 at fixed
#: altitude and for the UEs; issue 27)
TRAJECTORY_COLUMNS = ("t", "kind", "id", "x", "y", "z", "vx", "vy", "vz")


class _Trajectory:
    """The trajectory table, recorded into preallocated arrays: per stage the UAVs' rows
    (``kind`` "uav", ids in order) then the UEs'; grows if more stages are recorded."""

    _KINDS = np.array(["uav", "ue"], dtype=object)

    def __init__(self, n_uavs: int, n_ues: int, n_stages: int):
        self.per_stage = int(n_uavs) + int(n_ues)
        self.n_uavs = int(n_uavs)
        self.rows = 0
        self._values = np.zeros((max(1, n_stages) * self.per_stage, 7))  # x y z vx vy vz, t
        self._ids = np.concatenate([np.arange(n_uavs), np.arange(n_ues)]).astype(np.int64)
        self._kind = np.repeat(np.int8([0, 1]), [n_uavs, n_ues])

    def __getstate__(self):  # a checkpoint holds the rows recorded, not the room for more
        state = dict(self.__dict__)
        state["_values"] = self._values[:self.rows].copy()
        state["_room"] = len(self._values)
        return state

    def __setstate__(self, state):
        room = state.pop("_room")
        values = state["_values"]
        state["_values"] = np.zeros((max(room, len(values)), values.shape[1]))
        state["_values"][:len(values)] = values
        self.__dict__.update(state)

    def record(self, t: float, uav_pos, uav_vel, ue_pos, ue_vel) -> None:
        if self.rows + self.per_stage > len(self._values):
            self._values = np.concatenate([self._values, np.zeros_like(self._values)])
        block = self._values[self.rows:self.rows + self.per_stage]
        u = self.n_uavs
        block[:u, :3] = uav_pos
        block[:u, 3:6] = np.asarray(uav_vel)[:, :3]
        block[u:, :3] = ue_pos
        block[u:, 3:5] = np.asarray(ue_vel)[:, :2]
        block[:, 6] = float(t)
        self.rows += self.per_stage

    def frame(self) -> pd.DataFrame:
        v = self._values[:self.rows]
        stages = self.rows // self.per_stage
        return pd.DataFrame({
            "t": v[:, 6].copy(), "kind": self._KINDS[np.tile(self._kind, stages)],
            "id": np.tile(self._ids, stages), "x": v[:, 0].copy(), "y": v[:, 1].copy(),
            "z": v[:, 2].copy(), "vx": v[:, 3].copy(), "vy": v[:, 4].copy(),
            "vz": v[:, 5].copy()},
            columns=list(TRAJECTORY_COLUMNS))


def simulate(scenario: Scenario, progress: Callable | None = None,
             controller: Controller | None = None, stop=None,
             checkpoint=None) -> SimulationResult:
    """Run a scenario from start to end and return its :class:`SimulationResult` (``stop``:
    see :meth:`Simulator.run`; a stopped run's result is partial). ``checkpoint``: a
    :class:`~cocogames.sim.checkpoint.Checkpointer`; the run resumes from the checkpoint at
    its path if that one was made for ``scenario`` (and no ``controller`` is given), and
    writes one every so often."""
    sim = None
    if checkpoint is not None and controller is None:
        sim = checkpoint.resume(scenario)
    if sim is None:
        sim = Simulator(scenario, controller=controller)
    return sim.run(progress, stop=stop, checkpoint=checkpoint)
