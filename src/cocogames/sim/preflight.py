"""Preflight: how much memory and time a scenario will take, estimated before anything starts.

:func:`estimate` is arithmetic on the scenario (nothing is allocated, nothing drawn), so it is
safe for any configuration, including the ones it exists to stop (``n_uavs = 1e9``, a 1 cm
ROI grid, a 0.001 m/s² action grid, ``dt = 1e-7``). It models the terms that grow:

- the history kept in memory: one trajectory row per agent per stage and one ``beliefs.parquet``
  row per UAV i and member of ``N_i`` per stage, held in the run and once more in the result's
  frames at its end (and the first and last stages' ROIs);
- the per-stage arrays: the network's sparse tables (``n c`` entries, ``c`` the link
  candidates of a UAV: the start grid's UAVs within the 5-sigma link cutoff), each UAV's
  ``[A, 3]`` predictions,
  the pairwise RSS tables ``[A, A]`` of every UAV pair within ``k`` hops, one local game's
  ``[P, R, A]`` distances, the ROI's bounding box, the ``adaptive`` baseline's ``[n, m, m]``
  data integrals (``m = basis_per_axis²``);
- the time of a stage: the local games (``n`` games of ``P`` players over ``R`` cells and
  ``A`` actions: ``P R A`` own-field terms, ``P² R A`` contested terms and ``P² A²`` pairwise
  terms per sweep, and a fixed cost per game), Lloyd's Voronoi cells (from beliefs: a fixed
  cost and a pass over the ROI's cells per UAV; with perfect information one ``[R, n]``
  assignment, in time and memory), the network and the metrics, and ``stage_period / dt``
  integration steps.

``P``, the players of one local game, is the number of UAVs of the start grid within ``k``
expected link ranges (every UAV for a dense swarm), ``R`` the cells of the larger of the
start and goal ROIs; a player contends for all ``R`` cells when the swarm stands on one spot
and for about two UAVs' share of them when it is spread out. The constants were measured on
the 2-core reference machine (CPU time, one thread); the estimate is meant to be right within
a factor of about three, which is enough to tell seconds from hours. Each estimate names the
scenario key whose value drives it most, compared with the default scenario, so a refusal can
say what to change.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

from cocogames.config import ConfigError, Scenario
from cocogames.config.scenario import city_geometry
from cocogames.game.fast.pairs import cache_tables
from cocogames.models.channel import coverage_horizon_m, link_cutoff_m

__all__ = ["Estimate", "estimate", "machine_memory_bytes", "check_fits", "advice", "value_of",
           "format_bytes", "format_seconds"]

_DEFAULT = Scenario()

# measured constants (s per unit of work, CPU time of one thread; see the module notes)
_C_OWN = 1.2e-8        # per player x cell x action (own fields, locality classification)
_C_CONTESTED = 4e-10   # per player² x cell x action (contested cells)
_C_PAIR = 6e-10        # per player² x action² x sweep (pairwise terms of the mean field)
_C_GAME = 1.5e-3       # per local game (fixed overhead: its members, tables and solver set-up;
#                        the city's disk games of 6 UAVs at n = 1000: 2.6 ms each beside two jobs)
_EXPECTED = (5.0, 10.0)  # "expected" coverage: coverage and mean-field work multipliers
_C_NET = 5e-7          # per UAV x link candidate (draws, routes, messages, network metrics)
_B_NET = 200.0         # bytes per UAV x link candidate (the network's sparse tables)
_C_METRIC = 4e-9       # per UAV x neighbour x cell (the payoff metric)
_C_ROI = 2e-7          # per cell of the ROI's bounding box
_C_MIX = 6e-8          # per ROI cell x team of the city's mixture density (n = 4000: 0.75 s)
_C_STAGE = 1e-3        # per stage (fixed overhead)
_SPOT_M = 10.0         # m, about the reach of one UAV's candidate positions
_C_STEP_UAV = 8e-6     # per integration step of the double integrator
_C_STEP_UE = (5e-6, 4e-6)  # per goal_walk step: fixed, and per UE with ORCA
_C_ADAPT = 2e-7        # per substep x (UAV x cell + UAV x basis²) of the adaptive law
_C_LLOYD = (5e-4, 5e-9)  # Lloyd from beliefs, per UAV: fixed (its view, its Voronoi edges) and
#                          per ROI cell (its grid Voronoi cell); city n = 256, 1000, 4000 at
#                          the depots: 1.7, 0.84, 1.4 ms a UAV beside other jobs, less once
#                          spread (n = 256: a whole stage's median 131 ms, docs/city.md)
_C_ASSIGN = 1.5e-7     # Lloyd with perfect information, per ROI cell x UAV (the nearest-UAV
#                        assignment of every cell; city n = 1000: 3.8-5.0 s a stage)
_B_ASSIGN = 24.0       # bytes per ROI cell x UAV of that assignment (its [R, n, 2] differences)

_ROW_BYTES = (56, 72)   # one trajectory row: in the run's arrays (7 float64), and in the frame
#                         the run's result builds at its end (9 columns, ``kind`` an object)
_BELIEF_BYTES = (21, 29)  # one row of beliefs.parquet (a pair j in N_i and a stage): in the run
#                           (i, j, age, heard, hops), and in the frame at its end (+ t)
_VORONOI_NEIGHBOURS = 6.0  # N_i of Lloyd from beliefs: its Voronoi neighbours (about six)


def format_bytes(n: float) -> str:
    """``1536`` -> ``"1.5 KiB"``."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB", "ZiB"):
        if abs(n) < 1024 or unit == "ZiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    return f"{n:.1f} YiB"  # pragma: no cover


def format_seconds(s: float) -> str:
    """``5400`` -> ``"1.5 h"``."""
    if s < 1:
        return f"{s * 1000:.0f} ms"
    if s < 120:
        return f"{s:.0f} s"
    if s < 7200:
        return f"{s / 60:.0f} min"
    if s < 3 * 86400:
        return f"{s / 3600:.1f} h"
    if s < 3 * 365 * 86400:
        return f"{s / 86400:.0f} days"
    return f"{s / (365 * 86400):.3g} years"


def machine_memory_bytes() -> int:
    """This machine's physical memory (0 if unknown)."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        return 0


@dataclass(frozen=True)
class Estimate:
    """A scenario's estimated cost and what drives it.

    seconds, memory_bytes : the whole run's time (one thread) and peak memory
    stage_seconds : one stage's time; n_stages : the stages
    time_key, memory_key : the scenario key (``section.field``) that drives each most
    time_detail, memory_detail : what the estimate is made of, for people
    """

    seconds: float
    stage_seconds: float
    n_stages: int
    memory_bytes: float
    time_key: str
    memory_key: str
    time_detail: str
    memory_detail: str

    def describe_time(self) -> str:
        return (f"about {format_seconds(self.seconds)} ({self.n_stages} stages of about "
                f"{format_seconds(self.stage_seconds)}: {self.time_detail})")

    def describe_memory(self) -> str:
        return f"about {format_bytes(self.memory_bytes)} of memory ({self.memory_detail})"


def _actions(sc: Scenario) -> float:
    vertical = (2 * round(sc.swarm.accel_z_max / sc.swarm.accel_z_step) + 1
                if sc.swarm.altitude_decisions else 1)  # the 3D action set (issue 27)
    return (2 * round(sc.swarm.accel_max / sc.swarm.accel_step) + 1) ** 2 * vertical


def _roi_cells(sc: Scenario) -> tuple[float, float]:
    """(cells inside, cells of the bounding box) of the larger of the start and goal ROIs
    (``city``: the hotspots' ellipses, ``area_per_ue`` per UE with the sigma_min floor, about
    1.5x the cells of a drawn city's start; the box is the sum of the hotspots' boxes)."""
    u, r = sc.ues, sc.roi
    threshold = -2.0 * math.log1p(-r.level)
    if sc.preset == "city":
        g = city_geometry(sc)
        inside = box = 0.0
        for size in g.team_sizes:
            sy2 = size * sc.city.area_per_ue / (2.0 * math.pi * threshold)
            vx, vy = 4.0 * sy2 + r.sigma_min ** 2, sy2 + r.sigma_min ** 2
            inside += math.pi * threshold * math.sqrt(vx * vy) / r.cell_size ** 2
            h = math.sqrt(threshold * vx)  # the major semi-axis, in any direction
            box += (2 * h / r.cell_size + 2) ** 2
        return max(inside, 1.0), max(box, 1.0)
    spreads = [tuple(u.spread)]
    if u.motion == "goal_walk":
        spreads.append((u.goal_spread, u.goal_spread))
    inside = box = 1.0
    for sx, sy in spreads:
        vx, vy = sx ** 2 + r.sigma_min ** 2, sy ** 2 + r.sigma_min ** 2
        area = math.pi * threshold * math.sqrt(vx * vy)
        hx, hy = math.sqrt(threshold * vx), math.sqrt(threshold * vy)
        inside = max(inside, area / r.cell_size ** 2)
        box = max(box, (2 * hx / r.cell_size + 2) * (2 * hy / r.cell_size + 2))
    return inside, box


def _players(sc: Scenario) -> float:
    """Members of one local game: the start grid's UAVs within k link ranges (or the disk);
    every UAV for a centralized solve."""
    if sc.game.solve == "centralized":
        return float(sc.swarm.n_uavs)
    return _neighbourhood(sc)


def _neighbourhood(sc: Scenario) -> float:
    """The start grid's UAVs within k link ranges of one (within the disk's radius), itself
    included: a UAV's N_i and its game, where the game is not centralized."""
    n = sc.swarm.n_uavs
    if sc.controller == "disk":
        reach = sc.disk.radius
    else:
        reach = sc.game.hop_limit * sc.channel.range_m()
    return float(min(n, 1.0 + math.pi * (reach / sc.swarm.spacing) ** 2))


def _members(sc: Scenario) -> float:
    """The members of one N_i that a stage's beliefs.parquet rows list: Lloyd's Voronoi
    neighbours from beliefs, else the routing view's within k hops (the disk's within its
    radius), as the local games have them (a centralized solve still scores over those)."""
    n = float(sc.swarm.n_uavs)
    if sc.controller == "lloyd" and sc.information.mode != "perfect":
        return min(_VORONOI_NEIGHBOURS, n - 1.0)
    return max(_neighbourhood(sc) - 1.0, 0.0)


def _link_candidates(sc: Scenario) -> float:
    """UAVs of the start grid within the 5-sigma link cutoff of one (every UAV for a dense
    swarm): the network's entries per UAV."""
    n = float(sc.swarm.n_uavs)
    return float(min(n, 1.0 + math.pi * (link_cutoff_m(sc.channel) / sc.swarm.spacing) ** 2))


def _blame(sc: Scenario, factors) -> str:
    """The key whose factor grew most against the default scenario's."""
    best, worst = "", 0.0
    for key, value, default in factors:
        ratio = value / default if default else value
        if ratio > worst:
            best, worst = key, ratio
    return best or factors[0][0]


def estimate(sc: Scenario) -> Estimate:
    """Time and memory of running ``sc`` (see the module notes); arithmetic only."""
    d = _DEFAULT
    n, m = float(sc.swarm.n_uavs), float(sc.ues.n_ues)
    stages = sc.n_stages
    steps = round(sc.stage_period / sc.dt)
    A = float(_actions(sc))
    R, box = _roi_cells(sc)
    game = sc.controller in ("coco", "disk")
    adaptive = sc.controller == "adaptive"
    lloyd = sc.controller == "lloyd"
    perfect = sc.information.mode == "perfect"
    P = _players(sc) if game else min(n, float(sc.game.hop_limit) * 8)
    expected = sc.game.coverage == "expected"
    sweeps = min(float(sc.game.max_sweeps), 3.0 + P / 50.0)
    # cells a player contends for: all of them when the swarm stands on one spot, about two
    # UAVs' share when it is spread over n distinct spots (the locality of the fast solver)
    spots = min(n, max(1.0, n * (sc.swarm.spacing / _SPOT_M) ** 2))
    R_game = min(R, 2.0 * R / spots)
    # the cells within one UAV's coverage horizon ([game] horizon): what a local game is
    # cropped to and what the payoff metric reads per UAV when the ROI reaches beyond it
    # (the payoff metric reads it for every controller)
    horizon = coverage_horizon_m(sc.game, sc.channel, sc.swarm.altitude - sc.ues.height)
    R_reach = min(R, math.pi * horizon ** 2 / sc.roi.cell_size ** 2)
    basis = float(sc.adaptive.basis_per_axis) ** 2 if adaptive else 0.0
    d_R, d_box = _roi_cells(d)
    # the ROI's cells grow with a finer grid or a wider UE spread: blame the one that moved
    cell_growth = (d.roi.cell_size / sc.roi.cell_size) ** 2
    roi_factors = [("roi.cell_size", cell_growth, 1.0), ("ues.spread", R / cell_growth, d_R)]
    d_P = _players(d)
    d_A = float(_actions(d))

    # --- time of one stage
    games = (1.0 if sc.game.solve == "centralized" else n) if game else 0.0
    cov_mult, mf_mult = _EXPECTED if expected else (1.0, 1.0)
    t_cov = games * (_C_OWN * P * R_game * A + _C_CONTESTED * P * P * R_game * A) * cov_mult
    t_mf = games * _C_PAIR * P * P * A * A * sweeps * mf_mult
    t_game = t_cov + t_mf + games * _C_GAME
    cand = _link_candidates(sc)
    t_net = _C_NET * n * cand
    t_metric = _C_METRIC * n * min(n, P) * R_reach + _C_ROI * box
    if sc.preset == "city":
        t_metric += _C_MIX * R * city_geometry(sc).hotspots
    t_steps = 0.0
    if sc.controller not in ("adaptive", "lloyd"):
        t_steps += steps * _C_STEP_UAV
    if sc.ues.motion == "goal_walk":
        t_steps += steps * (_C_STEP_UE[0] + (_C_STEP_UE[1] * m if sc.ues.avoidance == "orca"
                                             else 0.0))
    if adaptive:
        t_steps += steps * _C_ADAPT * (n * R + n * basis * basis / 10)
    if lloyd:  # its cells: every UAV's own pass from beliefs, or one [R, n] assignment
        t_game = n * _C_ASSIGN * R if perfect else n * (_C_LLOYD[0] + _C_LLOYD[1] * R)
    stage = t_game + t_net + t_metric + t_steps + _C_STAGE
    total = stages * stage
    parts = {"game": t_game, "network": t_net, "metric": t_metric, "steps": t_steps,
             "stages": _C_STAGE}
    main = max(parts, key=parts.get)
    stage_factor = ("scenario.stage_period", d.stage_period / sc.stage_period, 1.0)
    duration_factor = ("scenario.duration", sc.duration, d.duration)
    if main == "game":
        time_key = _blame(sc, [("swarm.n_uavs", n * P * P, d.swarm.n_uavs * d_P * d_P),
                               *roi_factors, ("swarm.accel_step", A * A, d_A ** 2),
                               duration_factor, stage_factor])
        detail = (f"{games:.0f} local games of about {P:.0f} UAVs over {R:.3g} cells and "
                  f"{A:.0f} actions")
        if lloyd:
            time_key = _blame(sc, [("swarm.n_uavs", n, d.swarm.n_uavs), *roi_factors,
                                   duration_factor, stage_factor])
            detail = f"{n:.0f} UAVs' Voronoi cells over {R:.3g} ROI cells"
    elif main == "network":
        time_key = _blame(sc, [("swarm.n_uavs", n * cand, d.swarm.n_uavs ** 2),
                               duration_factor, stage_factor])
        detail = f"routes among {n:.0f} UAVs"
    elif main == "metric":
        time_key = _blame(sc, [("swarm.n_uavs", n * n, 25.0), *roi_factors,
                               duration_factor, stage_factor])
        detail = f"{n:.0f} UAVs over {R:.3g} ROI cells"
    elif main == "steps":
        time_key = _blame(sc, [("scenario.dt", d.dt / sc.dt, 1.0),
                               ("adaptive.basis_per_axis", basis, 25.0),
                               duration_factor, stage_factor])
        detail = f"{steps} integration steps of dt = {sc.dt:g} s per stage"
    else:
        time_key = _blame(sc, [duration_factor, stage_factor])
        detail = f"the stage overhead; duration {sc.duration:g} s, stage {sc.stage_period:g} s"

    # --- peak memory
    # every stage's trajectory rows and beliefs.parquet rows (one per pair j in N_i), held in
    # the run and, at its end, once more in the result's frames
    rows = stages * (n + m), stages * n * _members(sc)
    history = (sum(_ROW_BYTES) * rows[0] + sum(_BELIEF_BYTES) * rows[1] + 2 * 24.0 * R
               + 300.0 * stages)
    network = _B_NET * n * cand
    tables = 72.0 * n * A
    pairs = 8.0 * (n * max(P - 1.0, 0.0) / 2.0) * A * A if game else 0.0
    if game and sc.information.mode == "network" and sc.game.solve == "distributed":
        pairs = min(pairs, 8.0 * cache_tables(n) * A * A)  # the solver's bounded cache
    per_game = 16.0 * P * R_reach * A if game else 0.0
    # the ROI's bounding box and the payoff metric: the whole n x R evaluation where the
    # horizon drops no cell, else one UAV's neighbourhood over the cells within reach at a time
    roi = 80.0 * box + (32.0 * n * R if R_reach >= R else 32.0 * min(n, P) * R_reach)
    adapt = 8.0 * (n * basis * basis + R * basis + 2 * n * basis) if adaptive else 0.0
    if lloyd and perfect:
        tables += _B_ASSIGN * R * n
    mem_parts = {"history": history, "network": network, "tables": tables + per_game,
                 "pairs": pairs, "roi": roi, "adaptive": adapt}
    biggest = max(mem_parts, key=mem_parts.get)
    memory = sum(mem_parts.values()) + 200e6  # the interpreter and its libraries
    if biggest == "history":
        memory_key = _blame(sc, [duration_factor, stage_factor,
                                 ("swarm.n_uavs", n, d.swarm.n_uavs),
                                 ("ues.n_ues", m, d.ues.n_ues)])
        mdetail = f"{stages} stages of {n + m:.0f} agents kept"
    elif biggest == "network":
        memory_key, mdetail = ("swarm.n_uavs",
                               f"{n:.0f} UAVs x {cand:.0f} link candidates in the network")
    elif biggest == "tables" and lloyd and perfect:
        memory_key = _blame(sc, [("swarm.n_uavs", n, d.swarm.n_uavs), *roi_factors])
        mdetail = f"the nearest of {n:.0f} UAVs to each of {R:.3g} ROI cells"
    elif biggest in ("tables", "pairs"):
        memory_key = _blame(sc, [("swarm.accel_step", A * A, d_A ** 2),
                                 ("swarm.n_uavs", n * P, d.swarm.n_uavs * d_P), *roi_factors])
        mdetail = (f"{A:.0f} actions per UAV, local games of about {P:.0f} UAVs over "
                   f"{R:.3g} cells")
    elif biggest == "roi":
        memory_key = _blame(sc, [*roi_factors, ("swarm.n_uavs", n, 5.0)])
        mdetail = f"a ROI grid of {box:.3g} cells of {sc.roi.cell_size:g} m"
    else:
        memory_key = "adaptive.basis_per_axis"
        mdetail = f"{basis:.3g} basis functions per UAV"
    return Estimate(total, stage, stages, memory, time_key, memory_key, detail, mdetail)


#: keys whose larger values make a run cheaper
_RAISE = ("roi.cell_size", "swarm.accel_step", "scenario.stage_period", "scenario.dt",
          "swarm.spacing")
#: keys to bring closer to their defaults rather than raise or lower
_NARROW = ("ues.spread",)


def advice(sc: Scenario, key: str) -> tuple[str, str]:
    """``"swarm.n_uavs = 1000000000 ... lower it"`` parts for a message: the key, its value,
    and which way to change it."""
    value = value_of(sc, key)
    value = list(value) if isinstance(value, tuple) else value
    change = "raise it" if key in _RAISE else "narrow it" if key in _NARROW else "lower it"
    return f"{key} = {value}", change


def check_fits(sc: Scenario, memory_limit: float | None = None) -> Estimate:
    """Refuse (a :class:`~cocogames.config.ConfigError` naming the key to change) a scenario
    whose estimated memory exceeds ``memory_limit`` (default: this machine's memory);
    returns the estimate otherwise."""
    est = estimate(sc)
    limit = machine_memory_bytes() if memory_limit is None else memory_limit
    if limit and est.memory_bytes > limit:
        setting, change = advice(sc, est.memory_key)
        raise ConfigError(f"{setting}: the run would need {est.describe_memory()}, more than "
                          f"this machine's {format_bytes(limit)}; {change}")
    return est


def value_of(sc: Scenario, key: str):
    """The value of ``section.field`` (or ``scenario.field``) in ``sc``."""
    obj = sc
    for part in key.removeprefix("scenario.").split("."):
        obj = getattr(obj, part)
    return obj
