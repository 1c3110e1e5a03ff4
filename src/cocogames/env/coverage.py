"""``coco_coverage_v1``: the CoCo coverage task as a PettingZoo ``ParallelEnv``.

The environment drives the package's own :class:`~cocogames.sim.Simulator`, stage by stage:
:meth:`Simulator.observe` gives every UAV's knowledge at the stage, the agents' actions become
the stage's :class:`~cocogames.controllers.Decision`, and :meth:`Simulator.apply` records and
flies it, exactly as ``simulate()`` does with a controller in between. One environment step is
one stage (``stage_period``, 1 s by default).

Semantics that a new version would have to change are marked *v0* (v1 keeps them all).
v1 differs from ``coco_coverage_v0`` (:mod:`cocogames.env.coco_coverage_v0`) only in the
messages: the scenario's ``[information] intentions`` (on by default since v1) makes each
state message carry the command its sender flies, the expert (CoCo) predicts its neighbours
along it, and the observed neighbour states are those predictions; v0 runs every scenario with
the paper's plain state messages (``intentions = false``, no negotiation).
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from collections.abc import Mapping

import gymnasium
import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from cocogames.config import ConfigError, Scenario
from cocogames.config.schema import suggest
from cocogames.controllers import Decision
from cocogames.controllers.coco import CocoController
from cocogames.game.stage import height_gap, payoff_at_positions
from cocogames.models.channel import coverage_horizon_m, ue_rss_between_dbm
from cocogames.models.dynamics import acceleration_grid, swarm_actions
from cocogames.models.graph import neighbourhoods
from cocogames.models.links import physical_links
from cocogames.sim import SimulationResult, Simulator
from cocogames.sim import metrics as M

from .observe import observe_uav

__all__ = ["ACTION_MODES", "ActionError", "CocoCoverageEnv", "ENV_NAME", "ENV_OPTIONS",
           "REWARDS", "INFO_KEYS"]

#: the environment's versioned name
ENV_NAME = "coco_coverage_v1"
#: ``action=``: "discrete" (the game's acceleration grid), "continuous" (accelerations),
#: "velocity" (single integrator)
ACTION_MODES = ("discrete", "continuous", "velocity")
#: ``reward=``: see :class:`CocoCoverageEnv`
REWARDS = ("payoff", "coverage", "difference")
#: the keyword options of the environment (the other keywords of ``parallel_env`` are the
#: scenario's)
ENV_OPTIONS = ("action", "reward", "flatten", "render_mode", "max_neighbours", "density_size",
               "density_cell", "expert", "isolate_backend")
#: the metrics every ``infos[agent]`` holds besides ``expert_action`` (all finite, *v0*)
INFO_KEYS = ("t", "avg_ue_rss_dbm", "mean_sinr_db", "p5_sinr_db", "mean_rate_mbps",
             "outage_fraction", "mean_payoff", "mean_neighbourhood_size",
             "connected_fraction", "n_components", "mean_speed", "payoff", "neighbourhood_size",
             "power_w", "energy_j")
#: the connectivity metrics beside the routing view's (issue 23, docs/connectivity.md)
INFO_KEYS += ("physical_connected_fraction", "physical_n_components",
              "heard_connected_fraction", "heard_n_components")


class ActionError(ValueError):
    """The actions given to :meth:`CocoCoverageEnv.step` are not valid (every problem found is
    in the one message); the environment is left as it was."""


class CocoCoverageEnv(ParallelEnv):
    """The communication-aware coverage task of CoCo games, one agent per UAV.

    Build it with :func:`cocogames.env.parallel_env` (scenario files and ``coco run``'s options)
    or directly from a :class:`~cocogames.config.Scenario`.

    Parameters
    ----------
    scenario : Scenario
        The run: swarm, UEs, channel, network backend, information mode, duration, seed. Its
        controller is the expert.
    action : {"discrete", "continuous", "velocity"}
        ``discrete``: ``Discrete(A)``, an index into the game's acceleration grid
        (``acceleration_grid(accel_max, accel_step)``, x-major, 49 actions by default), held
        for the stage. ``continuous``: ``Box([-a_max, a_max]^2)`` float64, an acceleration in
        m/s². ``velocity``: ``Box([-v_max, v_max]^2)`` float64, a velocity in m/s held for the
        stage (single integrator). Accelerations are integrated with the speed limit exactly as
        for every controller (``integrate_acceleration``: ``dt`` steps, velocity clipped to
        ``v_max`` per axis).
    reward : {"payoff", "coverage", "difference"}
        Computed on the state the step leads to (time ``t + tau``), *v0*:
        ``payoff`` (default): UAV i's CoCo payoff ``M_i`` (the ``mean_payoff`` metric's per-UAV
        term) at the true positions, over the ROI and i's CoCo neighbourhood ``N_i`` of that
        state; ``M_i = alpha_a Σ_r max_{j ∈ {i} ∪ N_i} psi_R(c_j, r) p(r) + alpha_b Σ_{j ∈ N_i}
        psi_R(c_i, c_j)``, in dBm-weighted units (the first term is an RSS average in dBm, the
        second a sum of RSS in dBm times ``alpha_b``). ``coverage``: the team's average UE RSS
        (the ``avg_ue_rss_dbm`` metric, dBm, expected channel), the same for every agent.
        ``difference``: the team's average UE RSS minus the same without UAV i, in dB (>= 0:
        what UAV i adds; needs 2 UAVs or more).
    flatten : bool
        Observations as one float32 vector (``gymnasium.spaces.flatten`` of the ``Dict``).
    render_mode : {None, "rgb_array"}
        ``rgb_array``: :meth:`render` returns the trajectory figure (``trajectory.png`` of
        ``coco run``) so far as an ``[H, W, 3]`` uint8 frame; None draws nothing.
    max_neighbours : int
        Neighbour slots in an observation (nearest believed neighbours first).
    density_size : int, odd
        Side, in cells, of the egocentric ROI density grid.
    density_cell : float or None
        Side of a density cell, m (None: the ROI's ``cell_size``).
    expert : bool
        Whether the scenario's controller (CoCo by default) decides every stage from the same
        knowledge, for ``infos[agent]["expert_action"]``. False saves its solve time (the
        infos then hold no ``expert_action``).
    isolate_backend : bool or None
        Run the network backend in a child process of this environment (None: for ``ns3``,
        which allows one simulator per process, so that several environments can live in one
        process; the answers are the same).

    Notes
    -----
    **Observation** of UAV i (a ``Dict``, *v0*), only what i knows: ``own`` ``[4]`` its exact
    ``x, y`` (m) and ``vx, vy`` (m/s); ``neighbours`` ``[K, 4]`` the UAVs it holds a fresh
    belief of, nearest first, relative position (m) and velocity (m/s) of i's prediction of
    them; ``mask`` ``[K]`` 1 where a slot is filled; ``age`` ``[K]`` s, the age of that belief;
    ``hops`` ``[K]`` i's routing-table hop count to it (0: no route); ``density``
    ``[G, G]`` the ROI's probability mass on a grid centred on i (x along the first axis).
    Under ``information = "perfect"`` the beliefs are the truth (age 0).

    **Episodes** last the scenario's ``n_stages - 1`` stages (40 for the 40 s default):
    ``truncations`` are True at the step that reaches ``t = duration``; ``terminations`` are
    False unless the simulation fails (then True for every agent, with a ``RuntimeWarning``
    and :attr:`last_error`). :meth:`simulation_result` at the end equals ``simulate()``'s when
    every agent played ``expert_action``; its last row (``t = duration``, never flown) records
    the expert's decision (coasting with ``expert=False``).

    **reset(seed)** starts the scenario with that seed; ``reset()`` without one uses the
    scenario's seed the first time and the previous episode's seed + 1 after that.
    """

    metadata = {"name": ENV_NAME, "render_modes": ["rgb_array"], "is_parallelizable": True,
                "render_fps": 1}
    #: whether this version takes altitude decisions (``coco_coverage_v2``,
    #: :mod:`cocogames.env.coco_coverage_v2`); v0 and v1 refuse them
    altitude_support = False

    def __init__(self, scenario: Scenario | None = None, *, action: str = "discrete",
                 reward: str = "payoff", flatten: bool = False, render_mode: str | None = None,
                 max_neighbours: int = 8, density_size: int = 11,
                 density_cell: float | None = None, expert: bool = True,
                 isolate_backend: bool | None = None):
        sc = Scenario() if scenario is None else scenario
        if not isinstance(sc, Scenario):
            raise TypeError(f"scenario must be a Scenario, got {type(sc).__name__}")
        sc = self._versioned(sc)
        _choice(action, ACTION_MODES, "action")
        _choice(reward, REWARDS, "reward")
        if render_mode is not None:
            _choice(render_mode, self.metadata["render_modes"], "render_mode")
        _check(isinstance(max_neighbours, int) and max_neighbours >= 1, "max_neighbours",
               f"must be a whole number >= 1, got {max_neighbours!r}")
        _check(isinstance(density_size, int) and density_size >= 1 and density_size % 2 == 1,
               "density_size", f"must be an odd whole number >= 1, got {density_size!r}")
        density_cell = sc.roi.cell_size if density_cell is None else density_cell
        _check(isinstance(density_cell, (int, float)) and math.isfinite(density_cell)
               and density_cell > 0, "density_cell", f"must be > 0 m, got {density_cell!r}")
        if sc.swarm.altitude_decisions and not self.altitude_support:  # issue 27
            raise ConfigError("swarm.accel_z_max: coco_coverage_v0 flies at a fixed altitude; "
                              "altitude decisions run in the simulator (coco run), not here "
                              "(or in coco_coverage_v2)")
        #: altitude decisions in this environment (v2 with ``[swarm] accel_z_max > 0``): the
        #: 3D action set, and z, vz in the observations and the state
        self.altitude = bool(self.altitude_support and sc.swarm.altitude_decisions)
        if self.altitude and action == "velocity":
            raise ConfigError(f"{self.metadata['name']} action: 'velocity' holds planar "
                              "velocities; with altitude decisions use 'discrete' or "
                              "'continuous' (3D accelerations)")
        n = sc.swarm.n_uavs
        _check(reward != "difference" or n >= 2, "reward",
               "'difference' needs at least 2 UAVs (coverage without the only UAV is undefined)")
        self.scenario = sc
        self.action_mode = action
        self.reward_mode = reward
        self.flatten = bool(flatten)
        self.render_mode = render_mode
        self.max_neighbours = int(max_neighbours)
        self.density_size = int(density_size)
        self.density_cell = float(density_cell)
        self.expert = bool(expert)
        self.isolate_backend = (sc.backend == "ns3") if isolate_backend is None \
            else bool(isolate_backend)
        self.possible_agents = [f"uav_{i}" for i in range(n)]
        self.agents: list[str] = []
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        sw = sc.swarm
        #: the discrete actions, ``[A, 2]`` m/s² (``[A, 3]`` with altitude decisions), as the
        #: CoCo controller's grid
        self.accelerations = (swarm_actions(sw) if self.altitude
                              else acceleration_grid(sw.accel_max, sw.accel_step))
        self._action_space = self._make_action_space()
        self._dict_space = self._make_observation_space()
        self._obs_space = (spaces.flatten_space(self._dict_space) if self.flatten
                           else self._dict_space)
        self.observation_spaces = {a: self._obs_space for a in self.possible_agents}
        self.action_spaces = {a: self._action_space for a in self.possible_agents}
        m = sc.ues.n_ues
        #: ``state()``'s space: every UAV's ``x, y, vx, vy`` (``x, y, z, vx, vy, vz`` with
        #: altitude decisions), every UE's ``x, y``, ``t / duration``
        self.state_space = spaces.Box(-np.inf, np.inf, (self._axes * 2 * n + 2 * m + 1,),
                                      np.float32)
        self._coco = CocoController.from_scenario(sc)  # whose neighbourhoods N_i the payoff uses
        self.sim: Simulator | None = None
        self._host = None
        self._next_seed = sc.seed
        self._start = 0.0
        #: the exception that ended the last episode early, or None
        self.last_error: BaseException | None = None

    # --- spaces -----------------------------------------------------------------------------

    @property
    def _axes(self) -> int:
        """Axes of a position, velocity or acceleration here: 2, or 3 with altitude decisions."""
        return 3 if self.altitude else 2

    def _make_action_space(self) -> spaces.Space:
        sw = self.scenario.swarm
        if self.action_mode == "discrete":
            return spaces.Discrete(len(self.accelerations))
        if self.altitude:  # continuous: [ax, ay, az] m/s²
            limit = np.array([sw.accel_max, sw.accel_max, sw.accel_z_max])
            return spaces.Box(-limit, limit, (3,), np.float64)
        limit = sw.accel_max if self.action_mode == "continuous" else sw.v_max
        return spaces.Box(-limit, limit, (2,), np.float64)

    def _make_observation_space(self) -> spaces.Dict:
        k, g = self.max_neighbours, self.density_size
        sw = self.scenario.swarm
        v = np.float32(sw.v_max)
        inf = np.float32(np.inf)
        if self.altitude:  # own: x, y, z, vx, vy, vz; neighbours: dx, dy, dz, dvx, dvy, dvz
            vz = np.float32(sw.vz_max)
            own = spaces.Box(np.array([-inf, -inf, sw.altitude_min, -v, -v, -vz], np.float32),
                             np.array([inf, inf, sw.altitude_max, v, v, vz], np.float32),
                             dtype=np.float32)
        else:
            own = spaces.Box(np.array([-inf, -inf, -v, -v]), np.array([inf, inf, v, v]),
                             dtype=np.float32)
        return spaces.Dict({
            "age": spaces.Box(0.0, inf, (k,), np.float32),
            "density": spaces.Box(0.0, 1.0, (g, g), np.float32),
            "hops": spaces.Box(0.0, inf, (k,), np.float32),
            "mask": spaces.MultiBinary(k),
            "neighbours": spaces.Box(-inf, inf, (k, 2 * self._axes), np.float32),
            "own": own,
        })

    def observation_space(self, agent: str) -> spaces.Space:
        return self.observation_spaces[agent]  # one object for every call, as PettingZoo needs

    def action_space(self, agent: str) -> spaces.Space:
        return self.action_spaces[agent]

    # --- episode ----------------------------------------------------------------------------

    def reset(self, seed: int | None = None, options: dict | None = None):
        """Start an episode; returns ``(observations, infos)``. ``options`` is accepted for the
        API and not used (*v0*)."""
        if seed is None:
            seed = self._next_seed
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed must be a whole number >= 0, got {seed!r}")
        seed = int(seed)
        self._next_seed = seed + 1
        try:
            self._close_run()
        except Exception:  # the old run is discarded; a backend that failed may not close
            self.sim = None
        sc = self.scenario.replace(seed=seed)
        backend = None
        if self.isolate_backend:
            from .isolation import ProcessBackend
            if self._host is not None and not self._host.alive:  # its process died: a new one
                self._host.shutdown()
                self._host = None
            if self._host is None:
                self._host = ProcessBackend(sc)
            else:
                self._host.rebuild(sc)
            backend = self._host
        # every route, not only those within k: the observations' "hops" show the far ones
        self.sim = Simulator(sc, backend=backend, all_routes=True)
        self.agents = list(self.possible_agents)
        self.last_error = None
        self._start = time.perf_counter()
        self._observe()
        return self._observations(), self._infos()

    def step(self, actions: Mapping):
        """Play one stage: ``actions`` maps every live agent to an action of its space.
        Returns ``(observations, rewards, terminations, truncations, infos)``."""
        command = self._decode(actions)
        decision, stage_time = self._decision(command)
        try:
            self.sim.apply(decision, stage_time)
            self._observe()
            last = self.sim.stage == self.scenario.n_stages - 1
            obs, infos = self._observations(), self._infos()
            rewards = {a: float(r) for a, r in zip(self.agents, self._rewards())}
            if last:
                self._finish()
        except Exception as exc:  # the run cannot go on: end it for every agent
            return self._fail(exc)
        terminations = dict.fromkeys(self.agents, False)
        truncations = dict.fromkeys(self.agents, last)
        if last:
            self.agents = []
        return obs, rewards, terminations, truncations, infos

    def _fail(self, exc: BaseException):
        self.last_error = exc
        warnings.warn(f"{ENV_NAME}: the simulation failed at t = {self.sim.t:g} s and the "
                      f"episode ends: {type(exc).__name__}: {exc}", RuntimeWarning, stacklevel=3)
        agents = self.agents
        obs, infos = self._last_obs, self._last_infos
        self.agents = []
        try:
            self._close_run(keep=True)  # the episode so far stays readable
        except Exception:  # a backend that failed may fail to close too
            pass
        return (obs, dict.fromkeys(agents, 0.0), dict.fromkeys(agents, True),
                dict.fromkeys(agents, False), infos)

    def _finish(self) -> None:
        """Record the last stage (``t = duration``; its decision is never flown) and release the
        network."""
        if self._expert is not None:
            decision, stage_time = self._expert, self._expert_time
        else:
            n = self.scenario.swarm.n_uavs
            decision = Decision.accelerations(np.zeros((n, self._axes)), self._obs,
                                              neighbourhoods=self._nbhds)
            stage_time = float("nan")
        self.sim.apply(decision, stage_time)
        self._close_run(keep=True)

    def _close_run(self, keep: bool = False) -> None:
        """Close the current run's backend (the simulator and its records are kept with
        ``keep``)."""
        if self.sim is not None:
            try:
                self.sim.backend.close()
            finally:
                if not keep:
                    self.sim = None

    def close(self) -> None:
        self._close_run(keep=True)
        if self._host is not None:
            self._host.shutdown()
            self._host = None

    @staticmethod
    def _versioned(scenario: Scenario) -> Scenario:
        """The scenario as this version runs it (v1: as given)."""
        return scenario

    # --- one stage --------------------------------------------------------------------------

    def _observe(self) -> None:
        """The next stage's knowledge, the CoCo neighbourhoods, the expert's decision, and what
        rewards and infos need of the new state."""
        obs = self.sim.observe()
        self._obs = obs
        view = getattr(self.sim.controller, "view", None)  # along the intentions heard
        self._views = [view(obs, i) if view is not None else obs.view(i)
                       for i in range(obs.n_uavs)]  # every UAV's knowledge
        self._nbhds = self._neighbourhoods(obs)
        self._expert, self._expert_time = None, float("nan")
        if self.expert:
            t0 = time.perf_counter()
            self._expert = self.sim.controller.act(obs)
            self._expert_time = time.perf_counter() - t0
        g, sc = self.scenario.game, self.scenario
        gap = (height_gap(obs.uav_pos, sc.ues.height) if self.altitude
               else sc.swarm.altitude - sc.ues.height)
        self._payoff = payoff_at_positions(obs.uav_pos, obs.roi, self._nbhds, g.alpha_a,
                                           g.alpha_b, sc.ues.height, sc.channel,
                                           coverage_horizon_m(g, sc.channel, gap))  # as the metric

    def _neighbourhoods(self, obs) -> list[np.ndarray]:
        """``N_i`` of every UAV as the CoCo controller's game would take it: from i's beliefs
        under network information (with the controller's own rule, ``local_rows``), else from
        the routing view."""
        g = self.scenario.game
        if not obs.perfect and g.solve == "distributed":
            return [view.ids[self._coco.local_rows(obs, i, view)][1:]
                    for i, view in enumerate(self._views)]
        return neighbourhoods(obs.hop_counts, g.hop_limit)

    def _observations(self) -> dict:
        obs = self._obs
        out = {}
        for a in self.agents:
            i = self._index[a]
            o = observe_uav(self._views[i], obs.hop_counts[i], obs.roi, self.max_neighbours,
                            self.density_size, self.density_cell, altitude=self.altitude)
            np.minimum(o["density"], 1.0, out=o["density"])
            out[a] = spaces.flatten(self._dict_space, o) if self.flatten else o
        self._last_obs = out
        return out

    def _rewards(self) -> np.ndarray:
        """``[n]`` rewards of the state just reached (see the class notes for units)."""
        sc = self.scenario
        if self.reward_mode == "payoff":
            return self._payoff
        rss = ue_rss_between_dbm(self.sim.ues.pos[:, None, :], self._obs.uav_pos[None, :, :],
                                 sc.channel)                                # [m, n] dBm
        if self.reward_mode == "coverage":
            return np.full(rss.shape[1], M.best_rss_mean(rss))
        top2 = np.sort(rss, axis=1)[:, -2:]                                 # [m, 2]
        best = rss.argmax(axis=1)
        gain = top2[:, 1] - top2[:, 0]
        return np.bincount(best, weights=gain, minlength=rss.shape[1]) / rss.shape[0]

    def _infos(self) -> dict:
        obs = self._obs
        net = M.network_metrics(obs.hop_counts)
        shared = {  # the INFO_KEYS but the per-UAV payoff and neighbourhood_size
            "t": float(obs.t),
            "avg_ue_rss_dbm": M.avg_ue_rss_dbm(obs.uav_pos, self.sim.ues.pos,
                                               self.scenario.channel),
            **M.sinr_metrics(obs.uav_pos, self.sim.ues.pos, self.scenario.channel),
            "mean_payoff": float(self._payoff.mean()),
            "mean_neighbourhood_size": float(np.mean([len(nb) for nb in self._nbhds])),
            "connected_fraction": float(net["connected_fraction"]),
            "n_components": float(net["n_components"]),
            **{k: float(v) for k, v in M.connectivity_metrics(
                self.sim.network_state.heard, physical_links(
                    obs.uav_pos, self.scenario.channel,
                    self.scenario.network.physical_margin_db)).items()},
            "mean_speed": M.mean_speed(obs.uav_vel),
        }
        expert = self._expert_actions() if self._expert is not None else None
        infos = {}
        for a in self.agents:
            i = self._index[a]
            info = {} if expert is None else {"expert_action": expert[i]}
            info.update(shared, payoff=float(self._payoff[i]),
                        neighbourhood_size=float(len(self._nbhds[i])),
                        power_w=float(self.sim.power_w[i]),   # this UAV's, docs/energy.md
                        energy_j=float(self.sim.energy_j[i]))
            infos[a] = info
        self._last_infos = infos
        return infos

    # --- actions ----------------------------------------------------------------------------

    def _expert_actions(self) -> list:
        """The expert's decision as every agent's action (exact where the decision is of the
        action mode's kind; otherwise converted, see ``expert_action`` in docs/env.md)."""
        d, obs, sw = self._expert, self._obs, self.scenario.swarm
        if self.altitude:
            return self._expert_actions_3d()
        accel, vel = d.held_commands(obs.uav_vel, obs.tau, sw.v_max, sw.accel_max,
                                     sw.speed_limit)
        if self.action_mode == "discrete":
            dist = ((self.accelerations[None, :, :] - accel[:, None, :]) ** 2).sum(axis=2)
            return [int(a) for a in dist.argmin(axis=1)]
        if self.action_mode == "continuous":
            return list(np.clip(accel, -sw.accel_max, sw.accel_max).astype(np.float64))
        return list(vel.astype(np.float64))

    def _expert_actions_3d(self) -> list:
        """:meth:`_expert_actions` with altitude decisions: the expert's 3D acceleration (a
        planar command, e.g. a velocity controller's, with az = 0), as the nearest grid
        action (``discrete``) or clipped to the box (``continuous``)."""
        d, obs, sw = self._expert, self._obs, self.scenario.swarm
        cmd = np.asarray(d.command, dtype=float)
        if d.kind == "acceleration" and cmd.shape[1] == 3:
            accel = cmd
        else:
            planar, _ = d.held_commands(obs.uav_vel, obs.tau, sw.v_max, sw.accel_max,
                                        sw.speed_limit)
            accel = np.column_stack([planar, np.zeros(len(planar))])
        if self.action_mode == "discrete":
            dist = ((self.accelerations[None, :, :] - accel[:, None, :]) ** 2).sum(axis=2)
            return [int(a) for a in dist.argmin(axis=1)]
        space = self._action_space
        return list(np.clip(accel, space.low, space.high).astype(np.float64))

    def _decode(self, actions) -> np.ndarray:
        """``[n, 2]`` (``[n, 3]`` with altitude decisions) float64 command from the agents'
        actions, or one :class:`ActionError` listing every problem."""
        if not self.agents:
            raise ActionError(f"{ENV_NAME}: no live agents; the episode is over (or was never "
                              "started): call reset()")
        if not isinstance(actions, Mapping):
            raise ActionError(f"{ENV_NAME}: actions must be a dict from agent name to action, "
                              f"got {type(actions).__name__}")
        problems = []
        for key in actions:
            if key not in self._index:
                problems.append(f"{key!r} is not an agent{suggest(str(key), self.agents)} "
                                f"(agents: {self.agents[0]} ... {self.agents[-1]})")
        n = len(self.possible_agents)
        command = np.zeros((n, self._axes))
        space = self._action_space
        for a in self.agents:
            if a not in actions:
                problems.append(f"no action for {a}")
                continue
            problem, value = self._parse(actions[a], space)
            if problem:
                problems.append(f"{a}: {problem}")
            else:
                command[self._index[a]] = value
        if problems:
            raise ActionError(f"{ENV_NAME}: bad actions: " + "; ".join(problems))
        return command

    def _parse(self, value, space) -> tuple[str | None, np.ndarray | None]:
        if isinstance(space, spaces.Discrete):
            arr = np.asarray(value)
            if arr.size != 1 or not (np.issubdtype(arr.dtype, np.integer)
                                     and not np.issubdtype(arr.dtype, np.bool_)):
                return (f"{value!r} is not an action of Discrete({space.n}): need one whole "
                        f"number in 0..{space.n - 1}"), None
            k = int(arr.reshape(()))
            if not 0 <= k < space.n:
                return f"{k} is outside Discrete({space.n}) (0..{space.n - 1})", None
            return None, self.accelerations[k]
        what = ("an acceleration (m/s²)" if self.action_mode == "continuous"
                else "a velocity (m/s)")
        axes = "[x, y, z]" if self.altitude else "[x, y]"
        try:
            arr = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            return f"{value!r} is not {what} {axes}", None
        if arr.shape != space.shape:
            return f"{what} has shape {space.shape}, got {arr.shape}", None
        if not np.all(np.isfinite(arr)):
            return f"{arr.tolist()} is not finite", None
        if np.any(arr < space.low) or np.any(arr > space.high):
            if self.altitude:
                return (f"{arr.tolist()} is outside the limits [{space.low[0]:g}, "
                        f"{space.high[0]:g}] per planar axis, [{space.low[2]:g}, "
                        f"{space.high[2]:g}] vertically"), None
            return (f"{arr.tolist()} is outside the limits [{space.low[0]:g}, "
                    f"{space.high[0]:g}] per axis"), None
        return None, arr

    def _decision(self, command: np.ndarray) -> tuple[Decision, float]:
        """The stage's decision from the agents' command, scored over the CoCo neighbourhoods;
        when the command is the expert's own, its scoring fields and diagnostics too."""
        obs = self._obs
        if self.action_mode == "velocity":
            decision = Decision.velocities(command, obs, neighbourhoods=self._nbhds)
        else:
            decision = Decision.accelerations(command, obs, neighbourhoods=self._nbhds)
        e = self._expert
        if (e is not None and e.kind == decision.kind
                and np.array_equal(np.asarray(e.command, dtype=float), decision.command)):
            decision = dataclasses.replace(decision, hop_counts=e.hop_counts,
                                           hop_limit=e.hop_limit,
                                           neighbourhoods=e.neighbourhoods, info=dict(e.info))
            return decision, self._expert_time
        return decision, float("nan")

    # --- state, rendering, results ----------------------------------------------------------

    def state(self) -> np.ndarray:
        """The global state for centralised critics, ``[4 n + 2 m + 1]`` float32: every UAV's
        true ``x, y, vx, vy`` (``[6 n + 2 m + 1]``: ``x, y, z, vx, vy, vz`` with altitude
        decisions), every UE's ``x, y``, then ``t / duration``."""
        if self.sim is None:
            raise RuntimeError(f"{ENV_NAME}: call reset() first")
        obs = self._obs
        k = self._axes
        uav = np.column_stack([obs.uav_pos[:, :k], obs.uav_vel[:, :k]])
        return np.concatenate([uav.ravel(), self.sim.ues.pos[:, :2].ravel(),
                               [obs.t / self.scenario.duration]]).astype(np.float32)

    def simulation_result(self) -> SimulationResult:
        """The episode so far as a :class:`~cocogames.sim.SimulationResult` (one row per stage
        played; at the end, every stage, like ``simulate()``): write it, plot it, compare it."""
        if self.sim is None:
            raise RuntimeError(f"{ENV_NAME}: no episode: call reset() first")
        return self.sim.result(time.perf_counter() - self._start)

    def render(self):
        """The trajectory figure so far as an ``[H, W, 3]`` uint8 frame (``rgb_array``)."""
        if self.render_mode is None:
            gymnasium.logger.warn(f"{ENV_NAME}: render() without a render_mode; pass "
                                  "render_mode='rgb_array'")
            return None
        if self.sim is None:
            raise RuntimeError(f"{ENV_NAME}: call reset() first")
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from cocogames.io.plots import plot_trajectory
        fig = plot_trajectory(self._snapshot())
        try:
            fig.canvas.draw()
            return np.asarray(fig.canvas.buffer_rgba())[:, :, :3].copy()
        finally:
            plt.close(fig)

    def _snapshot(self) -> SimulationResult:
        """The result so far plus the current (observed, not yet recorded) state."""
        sim = self.sim
        res = sim.result()
        if sim.done:
            return res
        import pandas as pd
        t = float(self._obs.t)
        rows = [(t, "uav", i, *p, *v[:3]) for i, (p, v) in enumerate(zip(self._obs.uav_pos,
                                                                       self._obs.uav_vel))]
        rows += [(t, "ue", i, *p, *v, 0.0)  # vz: the UEs walk on the ground
                 for i, (p, v) in enumerate(zip(sim.ues.pos, sim.ue_vel))]
        now = pd.DataFrame(rows, columns=res.trajectory.columns)
        traj = now if res.trajectory.empty else pd.concat([res.trajectory, now],
                                                          ignore_index=True)
        return dataclasses.replace(res, trajectory=traj, rois=[*res.rois[:1], self._obs.roi],
                                   final_links=sim.links.toarray())


def _choice(value, options, key: str) -> None:
    if value not in options:
        raise ConfigError(f"{ENV_NAME} {key}: {value!r} is not one of "
                          f"{', '.join(map(str, options))}{suggest(str(value), options)}")


def _check(condition: bool, key: str, message: str) -> None:
    if not condition:
        raise ConfigError(f"{ENV_NAME} {key}: {message}")
