"""The benchmark suite behind ``coco bench`` (issue 6): how long a stage takes.

Three groups of cases, each timed over repeated runs after one warm-up run (compilation and
caches excluded), reported as median, min and max wall time in seconds:

``local``
    One UAV's local stage, as in the paper's Fig. 3b: the game on ``V_i = {i} ∪ N_i`` built
    ("coverage": predictions, locality partition, RSS fields, pairwise tables) and solved
    ("mean_field": the sweeps, the executed actions, the diagnostics), timed separately, for
    ``|N_i|`` in {1, 2, 4, 8, 16, 32} at 1000 ROI cells and for {100, 1000, 10000} cells at
    ``|N_i| = 8``, 49 actions, both coverage modes. The instance (:func:`local_instance`):
    UAV i at the origin, its neighbours uniformly in a 60 m disc, all moving (uniform
    ±3 m/s per axis), every member one hop from every other (the densest local game), a
    square ROI of exactly the given number of 10 m cells with Gaussian weights, settle
    "braking" (the default). The reference path is timed too where it is affordable.
``swarm``
    One whole-swarm stage of the ``scale`` preset (:func:`cocogames.config.scale_scenario`)
    for n in {8, 64, 256, 1000, 4000, 10 000} (``expected`` coverage up to 1000): the whole
    ``Simulator.step`` (ROI from the UEs, network step, messages, the controller's every
    local game and action, the stage's metrics and trajectory rows) of the stages after the
    first of one run (stage 0, from the start grid, has the smallest neighbourhoods and any
    compilation; its time is kept as ``first_stage_s``), with the simulator's own split of it
    (:data:`PARTS`, those present in ``Simulator.timings``; "other" is the rest)
    (:func:`swarm_case`, :func:`swarm_stage` times stage 0 of a fresh one). In the full suite each
    case runs in a fresh process, whose peak resident memory is recorded (``peak_rss_mb``:
    imports, warm-up and the repeats). The stage time's growth exponent is fitted on log-log
    axes over n = 1000 .. 10 000 where the suite has two such sizes, else over every size
    (:func:`fit_scaling`).
``channel``
    The cost of the air-to-ground UE channel (``[channel] ue_model = "al_hourani"``, urban;
    issue 26): the local stage at ``|N_i| = 8``, 1000 cells (fast solver, both coverage
    modes), and the whole-swarm stage of the ``scale`` preset at n = 1000 (default coverage;
    full suite), timed as their log-distance twins in ``local`` and ``swarm`` are (the
    summary's ratio divides by them).
``altitude``
    Altitude decisions (issue 27; docs/altitude.md): the local stage with the 3D action set
    (the 49 planar actions times 3 vertical steps, 147 actions) with the reference solver at
    ``|N_i|`` in {1, 8}, 1000 cells, ``fixed`` coverage (``expected`` at ``|N_i| = 1`` only:
    at 8 it takes ~90 s, 12 times the planar reference), and the whole-swarm stage of the
    ``scale`` preset with altitude decisions at small n (full suite: 8 and 64). The reference
    n = 1000 stage is not timed (~7e10 RSS evaluations); ``altitude/swarm/n1000/estimate``
    times one local game of it and multiplies by n (``params["estimate"]``). With the fast
    solver: the local stage at ``|N_i| = 8``, 1000 cells (``fixed`` in the quick suite; both
    modes in the full one), each under the log-distance and the Al-Hourani urban UE channel
    (``altitude/local/fast/...``), and (full suite) the ``scale`` preset's stage at n = 1000
    under the log-distance channel and at n = 256 under Al-Hourani's
    (``altitude/swarm/fast/...``; ``params["twin"]`` names the planar case). The Al-Hourani
    n = 1000 stage is left out: one of its stages took more than 10 minutes on the 2-core
    machine of docs/speed.md, and the whole suite would not finish in a session.
``run``
    The wall time of the default ``coco run`` (``simulate(Scenario())``, 41 stages), with the
    fast and (full suite) the reference solver; and ``run/default/fresh_cache``: the same run
    in a fresh process with an empty numba cache, as on a fresh install (the whole process,
    with its imports and compilation, in the case's times; ``setup_s``, building the
    simulator, which compiles every kernel; ``first_stage_s``, the first stage's
    ``stage_time_s``, which must not include compiling; ``later_stage_s``, the median of the
    others, in its parameters; :func:`fresh_cache_run`).
``executor``
    Games in worker processes (issue 25; full suite only): stages 1 .. 3 of the ``scale``
    preset at n = 1000 with ``[game] executor = "processes"`` (two workers), timed whole,
    against a twin run with the thread executor (two threads) in the same process
    (``params["threads_s"]``, its median; :func:`executor_case`).
``city``
    The ``city`` preset (issue 24; full suite n = 1000, quick suite n = 64): stages 1 .. 3 of
    one run, right after the launch from the depots (the first stages of dispersal), timed
    whole, against a twin run in the same process with the paper's coverage weights
    (``game.coverage_norm = "roi"``; ``params["roi_s"]``, its median): the cost of the
    preset's ``"reach"`` weights (:func:`city_case`).
``export``
    ``coco export`` of a run folder of :data:`EXPORT_SIZE` (1000 UAVs x 21 stages: a
    synthetic run of the ``scale`` preset's layout, :func:`cocogames.sim.synthetic.synthetic_run`,
    with its ``beliefs.parquet``, written without figures), as MCAP (a rosbag2 folder) and as
    a Rerun recording: the wall time of reading the folder and writing the export, and the
    bytes written (``params["bytes"]``); the target is :data:`EXPORT_TARGET_S`. A format whose
    extra is not installed is left out (``params`` of no case; the CLI says so).

``coco bench --groups swarm,city`` runs only the groups named (:data:`GROUPS`). With
``--json`` the file is rewritten after every case, marked ``"complete": false`` until the
suite ends, so an interrupted suite keeps what it timed.

Benchmarks are not tests: nothing here passes or fails on a time.
"""

from __future__ import annotations

import json
import os
import platform
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["Case", "altitude_estimate_case", "local_instance", "local_stage_times", "roi_with_cells",
           "run_bench",
           "swarm_stage", "swarm_case", "fit_scaling", "plot_scaling", "format_table",
           "format_parts", "fresh_cache_run", "PAPER_STAGE_S", "FULL", "QUICK", "PARTS",
           "FIT_RANGE", "export_case", "EXPORT_SIZE", "EXPORT_TARGET_S", "negotiation_case",
           "connectivity_case", "NEGOTIATION_BENCH", "executor_case", "city_case", "GROUPS"]

#: the paper's "under 50 ms for most cases" per stage (C++, 3-8 UAVs)
PAPER_STAGE_S = 0.050

FULL = dict(neighbours=(1, 2, 4, 8, 16, 32), cells=(100, 1000, 10000),
            swarm=(8, 64, 256, 1000, 4000, 10000), swarm_coverage=("default", "expected"),
            swarm_max={"expected": 1000}, isolate=True, reference_neighbours=(1, 2, 4, 8),
            run=True, run_reference=True, repeats=7, export=True, a2g_local=((8, 1000),),
            a2g_swarm=(1000,), altitude_local=((1, 1000, "fixed"), (8, 1000, "fixed"),
                                       (1, 1000, "expected")), altitude_swarm=(8, 64),
            altitude_estimate=(1000,), altitude_fast_local=((8, 1000, "fixed"),
                                                            (8, 1000, "expected")),
            altitude_fast_swarm=(1000,), altitude_fast_swarm_a2g=(256,),
            negotiation=(8, 256, 1000),
            connectivity=(8, 256, 1000), executor=(1000,), city=(1000,))
QUICK = dict(neighbours=(1, 8), cells=(1000,), swarm=(8, 64, 256), swarm_coverage=("default",),
             swarm_max={}, isolate=False, reference_neighbours=(1,), run=True,
             run_reference=False, repeats=3, export=True, a2g_local=((8, 1000),), a2g_swarm=(),
             altitude_local=((1, 1000, "fixed"),), altitude_swarm=(), altitude_estimate=(),
             altitude_fast_local=((8, 1000, "fixed"),), altitude_fast_swarm=(),
             altitude_fast_swarm_a2g=(),
             negotiation=(8,), connectivity=(8,), executor=(), city=(64,))

#: the suite's groups, in the order it runs them (``run_bench(groups=...)``, ``--groups``)
GROUPS = ("local", "swarm", "channel", "altitude", "run", "negotiation", "connectivity",
          "executor", "city", "export")

#: the connectivity cases' setting (``[game]``): keeping the LMST links (docs/connectivity.md)
CONNECTIVITY_BENCH = {"keep_connected": "lmst"}

#: the negotiation cases' setting (``[information]``): rounds per stage
NEGOTIATION_BENCH = {"negotiation_rounds": 2}

#: the export case's run: UAVs, stages (the issue's size) and the target per export (s)
EXPORT_SIZE = (1000, 21)
EXPORT_TARGET_S = 10.0

#: the air-to-ground UE channel the ``channel`` group times
A2G_BENCH_CHANNEL = {"ue_model": "al_hourani", "environment": "urban"}

#: the parts of a stage that ``Simulator.timings`` may split it into, in stage order (a
#: simulator without some of them records those as absent, not zero)
PARTS = ("roi", "network", "messages", "controller", "metrics", "recording")

#: the stage time's exponent is fitted over these swarm sizes where the suite has two of them
FIT_RANGE = (1000, 10000)

#: swarm cases from this size on time at most 3 repeats
FEW_REPEATS_FROM = 1000


@dataclass
class Case:
    """One timed case: its group, name, parameters and the times of its repeats (s)."""

    group: str
    name: str
    params: dict
    times_s: list = field(default_factory=list)

    @property
    def median_s(self) -> float:
        return float(np.median(self.times_s))

    def to_dict(self) -> dict:
        t = np.asarray(self.times_s, float)
        return {**asdict(self), "repeats": int(t.size), "median_s": float(np.median(t)),
                "min_s": float(t.min()), "max_s": float(t.max())}


def roi_with_cells(n_cells: int, cell_size: float = 10.0):
    """A square-ish ROI of exactly ``n_cells`` cells centred on the origin, Gaussian weights
    with a standard deviation of a quarter of its side."""
    from cocogames.models.roi import Roi
    side = int(np.ceil(np.sqrt(n_cells)))
    ix = np.arange(n_cells)
    xy = (np.column_stack([ix % side, ix // side]) - (side - 1) / 2.0) * cell_size
    cov = np.eye(2) * (side * cell_size / 4.0) ** 2
    maha = np.einsum("ri,ij,rj->r", xy, np.linalg.inv(cov), xy)
    w = np.exp(-0.5 * maha)
    return Roi(np.zeros(2), cov, 5.991464547107979, xy, w / w.sum(), float(cell_size))


def local_instance(n_neighbours: int, n_cells: int, seed: int = 0):
    """``(pos, vel, roi, hop_counts)`` of one local game with ``n_neighbours`` neighbours (see the
    module docstring); player 0 is the UAV whose game it is."""
    rng = np.random.default_rng([seed, n_neighbours, n_cells])
    m = int(n_neighbours)
    ang = rng.uniform(0.0, 2.0 * np.pi, m)
    rad = 60.0 * np.sqrt(rng.uniform(0.05, 1.0, m))
    xy = np.vstack([[0.0, 0.0], np.column_stack([rad * np.cos(ang), rad * np.sin(ang)])])
    pos = np.column_stack([xy, np.full(m + 1, 20.0)])
    vel = np.column_stack([rng.uniform(-3.0, 3.0, (m + 1, 2)), np.zeros(m + 1)])
    hops = np.ones((m + 1, m + 1))
    np.fill_diagonal(hops, 0.0)
    return pos, vel, roi_with_cells(n_cells), hops


def local_stage_times(pos, vel, roi, hop_counts, coverage: str, solver: str,
                      channel: dict | None = None, altitude: bool = False
                      ) -> tuple[float, float]:
    """(coverage time, mean-field time) of one local stage, seconds: the stage tables and the
    solver's preparation and game build, then the sweeps, for ``solver`` (a registry name),
    under the channel with the ``channel`` fields changed (default: the SPEC's); with
    ``altitude`` the 3D action set of ``[swarm] accel_z_max = 1`` and its default band."""
    from cocogames.config import GameParams
    from cocogames.config.sections import ChannelParams
    from cocogames.game import StageTables, make_solver
    s = make_solver(solver)
    ch = ChannelParams(**(channel or {}))
    extra = {}
    if altitude:
        from cocogames.config import SwarmParams
        from cocogames.models.dynamics import swarm_actions, vertical_of
        sw = SwarmParams(accel_z_max=1.0)
        extra = dict(accelerations=swarm_actions(sw), vertical=vertical_of(sw))
    t0 = time.perf_counter()
    tables = StageTables.build(pos, vel, roi, hop_counts, GameParams(coverage=coverage),
                               channel=ch, **extra)
    prepared = s.prepare(tables)
    t1 = time.perf_counter()
    res = s.solve(tables.local_game(np.arange(len(pos))), prepared)
    return (t1 - t0) + res.build_time_s, res.solve_time_s


def swarm_stage(n: int, coverage: str = "default") -> dict:
    """One whole :meth:`Simulator.step` at t = 0 of the ``scale`` preset with ``n`` UAVs, on a
    fresh simulator: what a user waits for per stage (ROI, network, controller, metrics,
    recording), with the simulator's own split of it."""
    return _timed_step(_swarm_simulator(n, coverage))


def _swarm_simulator(n: int, coverage: str = "default", channel: dict | None = None,
                     altitude: bool = False, information: dict | None = None,
                     solver: str = "reference", game: dict | None = None):
    from cocogames.config import scale_scenario
    from cocogames.sim import Simulator
    sc = scale_scenario(n)
    if altitude:  # ``solver``: the altitude decisions' (the planar runs keep the preset's)
        sc = sc.replace(swarm__accel_z_max=1.0, game__solver=solver)
    if coverage != "default":
        sc = sc.replace(game__coverage=coverage)
    if channel:
        sc = sc.replace(**{f"channel__{k}": v for k, v in channel.items()})
    if information:
        sc = sc.replace(**{f"information__{k}": v for k, v in information.items()})
    if game:
        sc = sc.replace(**{f"game__{k}": v for k, v in game.items()})
    return Simulator(sc)


def _timed_twins(sims: list, repeats: int) -> list[list[dict]]:
    """Stage 0 of every simulator of ``sims`` (untimed: its compile and start), then
    ``repeats`` timed stages of each (:func:`_timed_step`), per simulator."""
    for sim in sims:
        _timed_step(sim)
    return [[_timed_step(sim) for _ in range(repeats)] for sim in sims]


def connectivity_case(n: int, repeats: int) -> Case:
    """Stages 1 .. ``repeats`` of the ``scale`` preset with ``n`` UAVs keeping their LMST
    links (:data:`CONNECTIVITY_BENCH`, after its stage 0), timed whole; ``params`` carry the
    same stages' times without it, from a twin run in the same process (the keep rule's cost
    is the difference: it runs inside the controller's stage)."""
    sims = [_swarm_simulator(n, game=CONNECTIVITY_BENCH), _swarm_simulator(n)]
    runs = _timed_twins(sims, repeats)
    without = float(np.median([r["total"] for r in runs[1]]))
    params = dict(n_uavs=n, **CONNECTIVITY_BENCH, without_s=without)
    return Case("connectivity", f"connectivity/n{n}", params, [r["total"] for r in runs[0]])


def negotiation_case(n: int, repeats: int) -> Case:
    """Stages 1 .. ``repeats`` of the ``scale`` preset with ``n`` UAVs and
    :data:`NEGOTIATION_BENCH` (after its stage 0), timed whole; ``params`` carry the
    negotiation's share (its rounds' games and messages, ``Simulator.timings``) and the same
    stages' times without negotiation, from a twin run in the same process."""
    sims = [_swarm_simulator(n, information=NEGOTIATION_BENCH), _swarm_simulator(n)]
    runs = _timed_twins(sims, repeats)
    params = dict(n_uavs=n, **NEGOTIATION_BENCH,
                  negotiation_s=float(np.median([r["negotiation"] for r in runs[0]])),
                  without_s=float(np.median([r["total"] for r in runs[1]])))
    return Case("negotiation", f"negotiation/n{n}", params, [r["total"] for r in runs[0]])


def executor_case(n: int, repeats: int) -> Case:
    """Stages 1 .. ``repeats`` of the ``scale`` preset with ``n`` UAVs and ``[game] executor
    = "processes"`` (two workers; after its stage 0, which starts the pool), timed whole;
    ``params`` carry the same stages' median with the thread executor (two threads), from a
    twin run in the same process (issue 25)."""
    from cocogames.config import scale_scenario
    from cocogames.sim import Simulator
    sims = [Simulator(scale_scenario(n).replace(game__executor=kind, game__threads=2))
            for kind in ("processes", "threads")]
    try:
        runs = _timed_twins(sims, repeats)
    finally:
        for sim in sims:
            sim.controller.executor.close()
    params = dict(n_uavs=n, executor="processes", workers=2,
                  threads_s=float(np.median([r["total"] for r in runs[1]])))
    return Case("executor", f"executor/processes/n{n}", params, [r["total"] for r in runs[0]])


def city_case(n: int, repeats: int) -> Case:
    """Stages 1 .. ``repeats`` of the ``city`` preset with ``n`` UAVs (after its stage 0),
    timed whole; ``params`` carry the same stages' median with the paper's coverage weights
    (``coverage_norm = "roi"``), from a twin run in the same process, and the stage's ROI
    cells."""
    from cocogames.config import Scenario, SwarmParams
    from cocogames.sim import Simulator
    base = Scenario(preset="city", swarm=SwarmParams(n_uavs=n))
    sims = [Simulator(base), Simulator(base.replace(game__coverage_norm="roi"))]
    runs = _timed_twins(sims, repeats)
    params = dict(n_uavs=n, preset="city", coverage_norm=base.game.coverage_norm,
                  n_cells=runs[0][-1]["n_cells"],
                  roi_s=float(np.median([r["total"] for r in runs[1]])))
    return Case("city", f"city/n{n}", params, [r["total"] for r in runs[0]])


def _timed_step(sim) -> dict:
    """One :meth:`Simulator.step` of ``sim``, timed, with the simulator's split of it."""
    sc = sim.scenario
    t0 = time.perf_counter()
    row = sim.step()
    total = time.perf_counter() - t0
    return {"total": total, **{k: v for k, v in sim.timings.items()},
            "n_cells": sim.rois[-1].n_cells, "coverage": sc.game.coverage,
            "k": sc.game.hop_limit, "settle": sc.game.settle,
            "threads": getattr(sim.controller, "threads", 1),
            "mean_neighbourhood": row["mean_neighbourhood_size"]}


def swarm_case(n: int, coverage: str, repeats: int, warm_up: int | None = None,
               channel: dict | None = None) -> dict:
    """Stages 1 .. ``repeats`` of one run of the ``scale`` preset with ``n`` UAVs, each timed
    as :func:`swarm_stage` times its stage (after stage 0 of a run at ``warm_up`` UAVs, if
    given, which compiles the kernels), in this process; ``{"runs": [...], "first_stage_s":
    ..., "peak_rss_mb": ...}``: the stage-0 time of the same run, and the peak resident memory
    of this process so far (what it means when the process is fresh)."""
    if warm_up is not None:
        _timed_step(_swarm_simulator(warm_up, coverage, channel))
    sim = _swarm_simulator(n, coverage, channel)
    first = _timed_step(sim)["total"]
    runs = [_timed_step(sim) for _ in range(repeats)]
    return {"runs": runs, "first_stage_s": first, "peak_rss_mb": _peak_rss_mb()}


def _peak_rss_mb() -> float | None:
    try:
        import resource
    except ImportError:  # not on this platform
        return None
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return float(rss) / (1024.0 * 1024.0 if platform.system() == "Darwin" else 1024.0)


def _swarm_case_isolated(n: int, coverage: str, repeats: int, warm_up: int,
                         channel: dict | None = None) -> dict:
    """:func:`swarm_case` in a fresh process (spawned: nothing of this one's memory)."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        return pool.submit(swarm_case, n, coverage, repeats, warm_up, channel).result()


def fit_scaling(ns, medians, fit_range=FIT_RANGE) -> dict:
    """The power law ``t = prefactor * n ** exponent`` fitted (least squares on log-log axes)
    over the sizes within ``fit_range`` where there are two or more of them, else over all;
    ``fit_n_uavs`` says which. Also the exponent over all sizes and (three or more) without
    the smallest."""
    ns = np.asarray(ns, float)
    med = np.asarray(medians, float)
    sel = (ns >= fit_range[0]) & (ns <= fit_range[1])
    if sel.sum() < 2:
        sel = np.ones(len(ns), bool)
    slope, icpt = np.polyfit(np.log(ns[sel]), np.log(med[sel]), 1)
    fit = {"n_uavs": ns.astype(int).tolist(), "median_s": med.tolist(),
           "exponent": float(slope), "prefactor_s": float(np.exp(icpt)),
           "fit_n_uavs": ns[sel].astype(int).tolist(),
           "exponent_all": float(np.polyfit(np.log(ns), np.log(med), 1)[0])}
    if len(ns) >= 3:
        fit["exponent_without_smallest"] = float(np.polyfit(np.log(ns[1:]), np.log(med[1:]),
                                                            1)[0])
    return fit


def _swarm_params(n: int, runs: list, peak_rss_mb) -> dict:
    """A swarm case's parameters: the instance, the median of each part present in every
    repeat (``<part>_median_s``, :data:`PARTS`), the rest (``other_median_s``), peak memory."""
    first = runs[0]
    params = dict(n_uavs=n, n_cells=first["n_cells"], coverage=first["coverage"],
                  threads=first["threads"], k=first["k"], settle=first["settle"],
                  mean_neighbourhood=float(np.mean([x["mean_neighbourhood"] for x in runs])))
    present = [p for p in PARTS if all(p in x for x in runs)]
    for p in present:
        params[f"{p}_median_s"] = float(np.median([x[p] for x in runs]))
    params["parts"] = present
    params["other_median_s"] = float(np.median([x["total"] - sum(x[p] for p in present)
                                                for x in runs]))
    params["peak_rss_mb"] = peak_rss_mb
    return params


def _default_run(solver: str) -> float:
    from cocogames.config import Scenario
    from cocogames.sim.simulator import simulate
    sc = Scenario()
    if solver != "fast":
        sc = sc.replace(game__solver=solver)
    t0 = time.perf_counter()
    simulate(sc)
    return time.perf_counter() - t0


_FRESH_RUN = """
import json, time
t0 = time.perf_counter()
from cocogames import Scenario, Simulator
t1 = time.perf_counter()
sim = Simulator(Scenario())
t2 = time.perf_counter()
res = sim.run()
t3 = time.perf_counter()
st = res.metrics["stage_time_s"]
print(json.dumps({"import_s": t1 - t0, "setup_s": t2 - t1, "run_s": t3 - t2,
                  "first_stage_s": float(st.iloc[0]), "later_stage_s": float(st.iloc[1:].median())}))
"""


def fresh_cache_run() -> dict:
    """The default run in a fresh process with an empty numba cache (every kernel compiled
    anew, as on a fresh install): the process's wall time ``total_s`` and the parts of
    :data:`_FRESH_RUN` (import, setup, run, first and later stages' ``stage_time_s``)."""
    import subprocess
    import sys
    import tempfile
    with tempfile.TemporaryDirectory(prefix="coco-bench-numba-") as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        t0 = time.perf_counter()
        out = subprocess.run([sys.executable, "-c", _FRESH_RUN], capture_output=True,
                             text=True, env=env, check=True)
        total = time.perf_counter() - t0
    return dict(json.loads(out.stdout.strip().splitlines()[-1]), total_s=total)


def export_case(fmt: str, n: int, stages: int, repeats: int) -> Case | None:
    """Time ``coco export --format fmt`` of a synthetic ``n``-UAV, ``stages``-stage run folder
    (after one warm-up export); None when the format's extra is not installed."""
    import tempfile

    import pandas as pd

    from cocogames.io.replay import MissingExtra, export_available, export_run
    from cocogames.sim.result import write_run
    from cocogames.sim.synthetic import synthetic_run

    try:
        export_available(fmt)
    except MissingExtra:
        return None
    with tempfile.TemporaryDirectory(prefix="coco-bench-export-") as tmp:
        run_dir = Path(tmp) / "run"
        write_run(synthetic_run(n, stages), run_dir, figures=False)
        times, size = [], 0
        for k in range(repeats + 1):
            res = export_run(run_dir, fmt, force=True)
            if k:
                times.append(res.seconds)
            size = res.bytes
        rows = len(pd.read_parquet(run_dir / "beliefs.parquet"))
    return Case("export", f"export/{fmt}/n{n}", dict(format=fmt, n_uavs=n, stages=stages,
                                                      bytes=int(size), beliefs_rows=rows,
                                                      target_s=EXPORT_TARGET_S), times)


def altitude_estimate_case(n: int, repeats: int) -> Case:
    """One local game of the first stage of the ``scale`` preset at ``n`` UAVs with altitude
    decisions (the reference solver, 147 actions): UAV ``n // 2``'s game (the grid's middle)
    on its routing view's neighbourhood, timed, and ``params["estimate"]`` = its median
    times n (the stage solves n such games; the true ones differ in size)."""
    from cocogames.controllers.coco import CocoController
    sim = _swarm_simulator(n, altitude=True)
    obs = sim.observe()
    ctrl = CocoController.from_scenario(sim.scenario)
    hops = ctrl.neighbourhood_hop_counts(obs)
    i = n // 2
    members = np.concatenate([[i], hops.neighbourhoods(sim.scenario.game.hop_limit)[i]])
    from cocogames.game import StageTables
    sub = hops.toarray()[np.ix_(members, members)]
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        tables = StageTables.build(obs.uav_pos[members], obs.uav_vel[members], obs.roi, sub,
                                   ctrl.game, accelerations=ctrl.accelerations,
                                   vertical=ctrl.vertical, ue_height=ctrl.ue_height,
                                   channel=ctrl.channel)
        ctrl.solver.solve(tables.local_game(np.arange(len(members))),
                          ctrl.solver.prepare(tables))
        times.append(time.perf_counter() - t0)
    sim.backend.close()
    return Case("altitude", f"altitude/swarm/n{n}/estimate",
                dict(n_uavs=n, members=int(len(members)), cells=int(obs.roi.n_cells),
                     solver="reference", actions=int(len(ctrl.accelerations)),
                     estimate=float(np.median(times)) * n), times)


def run_bench(quick: bool = False, repeats: int | None = None, progress: Callable | None = None,
              groups=None, checkpoint: Callable | None = None, **overrides) -> dict:
    """Run the suite; returns the JSON-ready result (``cases``, ``scaling``, ``machine``).

    Parameters
    ----------
    quick : the :data:`QUICK` subset (under a minute) instead of :data:`FULL`
    repeats : timed repeats per case (default 7, quick 3); the swarm case at n >= 1000 uses
        at most 3
    progress : called with each finished :class:`Case`
    groups : the groups to run (:data:`GROUPS`; default all); an unknown name is a
        ``ValueError`` naming it
    checkpoint : called after each case with the result so far (``"complete": False``), as
        :func:`write_json` can write it
    overrides : replace entries of the configuration (``neighbours``, ``cells``, ``swarm``,
        ``reference_neighbours``, ``run``, ``run_reference``)
    """
    cfg = dict(QUICK if quick else FULL)
    cfg.update(overrides)
    chosen = check_groups(groups)
    for key, group in _GROUP_KEYS.items():
        if group not in chosen:
            cfg[key] = ()  # nothing to time (``run`` and ``export`` read it as false)
    reps = int(repeats if repeats is not None else cfg["repeats"])
    cases: list[Case] = []
    meta = _meta(quick, chosen)

    def done(case):
        cases.append(case)
        if progress is not None:
            progress(case)
        if checkpoint is not None:
            checkpoint(_result(meta, cases, {}, complete=False))

    local = [(m, 1000) for m in cfg["neighbours"]]
    local += [(8, r) for r in cfg["cells"] if (8, r) not in local]
    for solver in ("fast", "reference"):
        for coverage in ("fixed", "expected"):
            for m, r in local:
                if solver == "reference" and not (r <= 1000 and m in cfg["reference_neighbours"]):
                    continue
                inst = local_instance(m, r)
                local_stage_times(*inst, coverage, solver)  # warm-up
                n_rep = reps if solver == "fast" else max(2, min(reps, 3))
                t = np.array([local_stage_times(*inst, coverage, solver) for _ in range(n_rep)])
                params = dict(solver=solver, coverage=coverage, neighbours=m, cells=r,
                              actions=49)
                tag = f"{solver}/{coverage}/N{m}/R{r}"
                done(Case("local", f"local/{tag}/coverage", dict(params, part="coverage"),
                          list(t[:, 0])))
                done(Case("local", f"local/{tag}/mean_field", dict(params, part="mean_field"),
                          list(t[:, 1])))
                done(Case("local", f"local/{tag}/total", dict(params, part="total"),
                          list(t.sum(axis=1))))
    swarm_series = []
    for coverage in cfg["swarm_coverage"]:
        sizes = [n for n in cfg["swarm"] if n <= cfg.get("swarm_max", {}).get(coverage, n)]
        if not sizes:
            continue
        warm = min(sizes)
        if not cfg.get("isolate"):
            swarm_stage(warm, coverage)  # warm-up (compilation)
        series = []
        for n in sizes:
            n_rep = reps if n < FEW_REPEATS_FROM else min(reps, 3)
            got = (_swarm_case_isolated(n, coverage, n_rep, warm) if cfg.get("isolate")
                   else swarm_case(n, coverage, n_rep))
            runs = got["runs"]
            case = Case("swarm", f"swarm/{runs[0]['coverage']}/n{n}",
                        _swarm_params(n, runs, got["peak_rss_mb"] if cfg.get("isolate")
                                      else None),
                        [x["total"] for x in runs])
            case.params["first_stage_s"] = got.get("first_stage_s")
            series.append(case)
            done(case)
        swarm_series.append(series)
    a2g = dict(A2G_BENCH_CHANNEL)
    tag_a2g = f"{a2g['ue_model']}-{a2g['environment']}"
    for coverage in ("fixed", "expected"):
        for m, r in cfg.get("a2g_local", ()):
            inst = local_instance(m, r)
            local_stage_times(*inst, coverage, "fast", a2g)  # warm-up
            t = np.array([local_stage_times(*inst, coverage, "fast", a2g) for _ in range(reps)])
            params = dict(solver="fast", coverage=coverage, neighbours=m, cells=r, actions=49,
                          channel=tag_a2g, twin=f"local/fast/{coverage}/N{m}/R{r}/total")
            done(Case("channel", f"channel/local/{tag_a2g}/{coverage}/N{m}/R{r}/total",
                      dict(params, part="total"), list(t.sum(axis=1))))
    for n in cfg.get("a2g_swarm", ()):
        n_rep = reps if n < FEW_REPEATS_FROM else min(reps, 3)
        warm = min(cfg["swarm"]) if cfg["swarm"] else 8
        got = (_swarm_case_isolated(n, "default", n_rep, warm, a2g) if cfg.get("isolate")
               else swarm_case(n, "default", n_rep, warm, a2g))
        runs = got["runs"]
        params = _swarm_params(n, runs, got["peak_rss_mb"] if cfg.get("isolate") else None)
        params.update(channel=tag_a2g, first_stage_s=got.get("first_stage_s"),
                      twin=f"swarm/{runs[0]['coverage']}/n{n}")
        done(Case("channel", f"channel/swarm/{tag_a2g}/n{n}", params,
                  [x["total"] for x in runs]))
    for m, r, coverage in cfg.get("altitude_local", ()):
        inst = local_instance(m, r)
        local_stage_times(*inst, coverage, "reference", altitude=True)  # warm-up
        t = np.array([local_stage_times(*inst, coverage, "reference", altitude=True)
                      for _ in range(max(2, min(reps, 3)))])
        params = dict(solver="reference", coverage=coverage, neighbours=m, cells=r,
                      actions=147, part="total",
                      twin=f"local/reference/{coverage}/N{m}/R{r}/total")
        done(Case("altitude", f"altitude/local/{coverage}/N{m}/R{r}/total", params,
                  list(t.sum(axis=1))))
    for n in cfg.get("altitude_swarm", ()):
        sim = _swarm_simulator(n, altitude=True)
        first = _timed_step(sim)["total"]
        runs = [_timed_step(sim) for _ in range(max(2, min(reps, 3)))]
        params = _swarm_params(n, runs, None)
        params.update(first_stage_s=first, solver="reference", actions=147)
        done(Case("altitude", f"altitude/swarm/n{n}", params, [x["total"] for x in runs]))
    for n in cfg.get("altitude_estimate", ()):
        done(altitude_estimate_case(n, max(2, min(reps, 3))))
    for channel in (None, a2g):  # the fast solver's altitude decisions (issue 27)
        tag_ch = "log_distance" if channel is None else tag_a2g
        for m, r, coverage in cfg.get("altitude_fast_local", ()):
            inst = local_instance(m, r)
            local_stage_times(*inst, coverage, "fast", channel, altitude=True)  # warm-up
            t = np.array([local_stage_times(*inst, coverage, "fast", channel, altitude=True)
                          for _ in range(reps)])
            params = dict(solver="fast", coverage=coverage, neighbours=m, cells=r,
                          actions=147, part="total", channel=tag_ch,
                          twin=(f"local/fast/{coverage}/N{m}/R{r}/total" if channel is None
                                else f"channel/local/{tag_a2g}/{coverage}/N{m}/R{r}/total"))
            done(Case("altitude", f"altitude/local/fast/{tag_ch}/{coverage}/N{m}/R{r}/total",
                      params, list(t.sum(axis=1))))
        for n in cfg.get("altitude_fast_swarm" if channel is None
                         else "altitude_fast_swarm_a2g", ()):
            sim = _swarm_simulator(n, channel=channel, altitude=True, solver="fast")
            first = _timed_step(sim)["total"]
            runs = [_timed_step(sim) for _ in range(min(reps, 3))]
            params = _swarm_params(n, runs, None)
            params.update(first_stage_s=first, solver="fast", actions=147, channel=tag_ch,
                          twin=(f"swarm/{runs[0]['coverage']}/n{n}" if channel is None
                                else f"channel/swarm/{tag_a2g}/n{n}"))
            done(Case("altitude", f"altitude/swarm/fast/{tag_ch}/n{n}", params,
                      [x["total"] for x in runs]))
            sim.backend.close()
    if cfg["run"]:
        solvers = ["fast"] + (["reference"] if cfg["run_reference"] else [])
        for solver in solvers:
            if solver == "fast":
                _default_run(solver)  # warm-up
            n_rep = max(2, min(reps, 3)) if solver == "fast" else 2
            done(Case("run", f"run/default/{solver}", dict(solver=solver),
                      [_default_run(solver) for _ in range(n_rep)]))
        fresh = [fresh_cache_run() for _ in range(1 if quick else 2)]
        done(Case("run", "run/default/fresh_cache",
                  {"solver": "fast", **{k: float(np.median([f[k] for f in fresh]))
                                        for k in fresh[0] if k != "total_s"}},
                  [f["total_s"] for f in fresh]))
    for n in cfg.get("negotiation", ()):
        done(negotiation_case(n, reps if n < FEW_REPEATS_FROM else min(reps, 3)))
    for n in cfg.get("connectivity", ()):
        done(connectivity_case(n, reps if n < FEW_REPEATS_FROM else min(reps, 3)))
    for n in cfg.get("executor", ()):
        done(executor_case(n, reps if n < FEW_REPEATS_FROM else min(reps, 3)))
    for n in cfg.get("city", ()):
        done(city_case(n, reps if n < FEW_REPEATS_FROM else min(reps, 3)))
    if cfg.get("export"):
        n, stages = cfg.get("export_size", EXPORT_SIZE)
        for fmt in ("mcap", "rerun"):
            case = export_case(fmt, n, stages, max(2, min(reps, 3)))
            if case is not None:
                done(case)
    scaling = {}
    for series in swarm_series:
        if len(series) < 2:
            continue
        scaling[series[0].params["coverage"]] = fit_scaling(
            [c.params["n_uavs"] for c in series], [c.median_s for c in series])
    return _result(meta, cases, scaling, complete=True)


#: the configuration keys that say what each group times (emptied for a group not chosen)
_GROUP_KEYS = {"neighbours": "local", "cells": "local", "swarm_coverage": "swarm",
               "a2g_local": "channel", "a2g_swarm": "channel", "altitude_local": "altitude",
               "altitude_swarm": "altitude", "altitude_estimate": "altitude",
               "altitude_fast_local": "altitude", "altitude_fast_swarm": "altitude",
               "altitude_fast_swarm_a2g": "altitude", "run": "run",
               "negotiation": "negotiation", "connectivity": "connectivity",
               "executor": "executor", "city": "city", "export": "export"}


def check_groups(groups) -> tuple[str, ...]:
    """The groups named (every group for None), in :data:`GROUPS` order; ``ValueError``
    naming the first unknown one."""
    if groups is None:
        return GROUPS
    names = [g.strip() for g in groups if g.strip()]
    for g in names:
        if g not in GROUPS:
            raise ValueError(f"unknown bench group {g!r}: choose from {', '.join(GROUPS)}")
    if not names:
        raise ValueError(f"no bench group named: choose from {', '.join(GROUPS)}")
    return tuple(g for g in GROUPS if g in names)


def _meta(quick, chosen) -> dict:
    """What a result says of the suite itself, read once when it starts."""
    return {
        "quick": bool(quick),
        "groups": list(chosen),
        "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "machine": {"platform": platform.platform(), "python": platform.python_version(),
                    "processor": platform.processor(), "cpu_count": os.cpu_count()},
        "commit": _commit(),  # the git commit that was timed (issue 28; None outside a checkout)
        "paper_stage_s": PAPER_STAGE_S,
    }


def _result(meta, cases, scaling, complete) -> dict:
    """The JSON-ready result of the cases timed so far."""
    return {**meta, "complete": bool(complete),  # False: still running (or stopped)
            "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "cases": [c.to_dict() for c in cases], "scaling": scaling}


def format_table(result: dict) -> list[tuple[str, str, str, str, str]]:
    """Rows ``(case, median, min, max, vs paper 50 ms)`` in milliseconds."""
    rows = []
    for c in result["cases"]:
        ratio = (PAPER_STAGE_S / c["median_s"] if c["group"] not in ("run", "export")
                 and c["median_s"] > 0 else None)
        rows.append((c["name"], f"{1e3 * c['median_s']:.2f}", f"{1e3 * c['min_s']:.2f}",
                     f"{1e3 * c['max_s']:.2f}", "" if ratio is None else f"{ratio:.2f}x"))
    return rows


def format_parts(result: dict) -> list[tuple[str, ...]]:
    """Rows ``(case, n, total, one column per part of PARTS, other, peak memory)`` of the
    swarm cases, in ms (and MB); "–" where a part was not recorded."""
    rows = []
    for c in result["cases"]:
        if c["group"] != "swarm":
            continue
        p = c["params"]
        parts = [f"{1e3 * p[f'{k}_median_s']:.1f}" if f"{k}_median_s" in p else "–"
                 for k in PARTS]
        other = p.get("other_median_s")
        rss = p.get("peak_rss_mb")
        rows.append((c["name"], str(p["n_uavs"]), f"{1e3 * c['median_s']:.1f}", *parts,
                     "–" if other is None else f"{1e3 * other:.1f}",
                     "–" if rss is None else f"{rss:.0f}"))
    return rows


def describe_fit(cov: str, sc: dict) -> str:
    """One line: the fitted exponent and the sizes it was fitted over."""
    over = sc.get("fit_n_uavs", sc["n_uavs"])
    rng = (f"n = {over[0]} .. {over[-1]}" if len(over) > 2 else
           f"n = {', '.join(map(str, over))}")
    extra = (f" (over every size, n = {sc['n_uavs'][0]} .. {sc['n_uavs'][-1]}: "
             f"n^{sc['exponent_all']:.2f})" if "exponent_all" in sc and over != sc["n_uavs"]
             else "")
    return f"whole-swarm stage time ({cov} coverage) ∝ n^{sc['exponent']:.2f} over {rng}{extra}"


def write_json(result: dict, path) -> Path:
    """Write ``result`` to ``path`` whole or not at all (a temporary file beside it, renamed
    over it): a suite stopped while it writes a checkpoint leaves the previous one."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(result, indent=2))
    os.replace(tmp, path)
    return path


#: issue 12's targets for the whole stage (default coverage): (n, seconds)
TARGETS = ((1000, 1.0), (10000, 12.0))


def plot_scaling(result, path) -> Path:
    """Whole-swarm stage time vs n, log-log (``docs/scaling.png``): each coverage mode's
    medians (min–max bars) with its fitted power law over the fit's sizes, the parts of the
    first series (:data:`PARTS`, those recorded), the n¹ reference line through the first
    fitted size, the 1 s real-time line (one stage per second, the paper's 1 Hz) and the
    issue's targets.

    ``result`` is one result of :func:`run_bench` or a list of them (e.g. one per coverage
    mode), each drawn as its own series."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    results = result if isinstance(result, (list, tuple)) else [result]
    fig, ax = plt.subplots(figsize=(7.2, 7.0))
    k = 0
    part_style = {"roi": "C7", "network": "C4", "messages": "C5", "controller": "C1",
                  "metrics": "C8", "recording": "C9", "other": "C6"}
    for res in results:
        modes = sorted({c["params"]["coverage"] for c in res["cases"] if c["group"] == "swarm"},
                       key=lambda m: (m != "fixed", m))  # the default first: its parts are drawn
        if not modes:
            raise ValueError("the result has no swarm cases to plot")
        for cov in modes:
            sw = [c for c in res["cases"]
                  if c["group"] == "swarm" and c["params"]["coverage"] == cov]
            n = np.array([c["params"]["n_uavs"] for c in sw], float)
            med = np.array([c["median_s"] for c in sw])
            lo = np.array([c["min_s"] for c in sw])
            hi = np.array([c["max_s"] for c in sw])
            col = f"C{2 * k}" if k else "C0"
            sc = (res.get("scaling") or {}).get(cov, {})
            over = sc.get("fit_n_uavs", sc.get("n_uavs", []))
            fit = (f"; fit ∝ n^{sc['exponent']:.2f} over n = {over[0]}..{over[-1]}"
                   if "exponent" in sc else "")
            ax.errorbar(n, med, yerr=[med - lo, hi - med], fmt="o-", color=col, capsize=3,
                        lw=1.8, label=f"whole stage, {cov} coverage (median, min–max{fit})")
            if "exponent" in sc:
                grid = np.geomspace(min(over), max(over), 50)
                ax.plot(grid, sc["prefactor_s"] * grid ** sc["exponent"], color=col, lw=3,
                        alpha=0.25)
            if k == 0:
                for part in [*PARTS, "other"]:
                    key = f"{part}_median_s"
                    y = np.array([c["params"].get(key, np.nan) for c in sw], float)
                    if np.isfinite(y).any() and np.nanmax(y) > 0:
                        ax.plot(n, np.where(y > 0, y, np.nan), ".:", color=part_style[part],
                                ms=4, lw=0.9, label=f"of which {part}")
                i0 = int(np.searchsorted(n, min(over))) if over else 0
                ax.plot(n, med[i0] * n / n[i0], color="0.35", lw=0.9, ls="-.",
                        label=f"n¹ reference (linear, through n = {int(n[i0])})")
                ax.plot(n, med[i0] * (n / n[i0]) ** 2, color="0.5", lw=0.8, ls=(0, (1, 3)),
                        label="n² reference (quadratic)")
            k += 1
    ax.axhline(1.0, color="C3", lw=1.0, ls="--", label="1 s: real time (one stage per second)")
    ax.axhline(PAPER_STAGE_S, color="0.3", lw=0.8, ls=":", label="paper: 50 ms per stage")
    tn, ts = zip(*TARGETS)
    ax.plot(tn, ts, "x", color="C3", ms=9, mew=2, label="targets (issue 12)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("swarm size n (UAVs); scale preset, ROI ≈ 25 cells (2500 m²) per UAV")
    ax.set_ylabel("wall time of one whole stage (s)")
    p0 = [c for c in results[0]["cases"] if c["group"] == "swarm"][0]["params"]
    ax.set_title(f"CoCo stage time vs swarm size (distributed, k = {p0.get('k', 3)}, "
                 f"fast solver, {p0.get('threads', 1)} thread(s))", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2,
              frameon=False)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def markdown_summary(result: dict) -> str:
    """The headline tables of a result as Markdown (what docs/performance.md shows)."""
    cases = {c["name"]: c for c in result["cases"]}

    def ms(name):
        c = cases.get(name)
        return (f"{1e3 * c['median_s']:.2f} ({1e3 * c['min_s']:.2f}–{1e3 * c['max_s']:.2f})"
                if c else "–")

    def ratio(name):
        c = cases.get(name)
        return f"{PAPER_STAGE_S / c['median_s']:.1f}×" if c else "–"

    lines = ["| local stage | coverage (ms) | mean field (ms) | total (ms) | 50 ms / total |",
             "|---|---|---|---|---|"]
    locals_ = sorted({(c["params"]["solver"], c["params"]["coverage"], c["params"]["neighbours"],
                       c["params"]["cells"]) for c in result["cases"] if c["group"] == "local"},
                     key=lambda k: (k[0] != "fast", k[1] != "fixed", k[3], k[2]))
    for solver, cov, m, r in locals_:
        tag = f"local/{solver}/{cov}/N{m}/R{r}"
        lines.append(f"| {solver}, {cov}, \\|N_i\\| = {m}, {r} cells | {ms(tag + '/coverage')} "
                     f"| {ms(tag + '/mean_field')} | {ms(tag + '/total')} "
                     f"| {ratio(tag + '/total')} |")
    lines += ["", "| whole-swarm stage | coverage | ROI cells | mean \\|N_i\\| | network (ms) "
              "| games (ms) | total (ms) |", "|---|---|---|---|---|---|---|"]
    for c in result["cases"]:
        if c["group"] == "swarm":
            p = c["params"]
            lines.append(f"| n = {p['n_uavs']} | {p.get('coverage', '')} | {p['n_cells']} "
                         f"| {p['mean_neighbourhood']:.1f} "
                         f"| {1e3 * p['network_median_s']:.1f} "
                         f"| {1e3 * p['controller_median_s']:.0f} "
                         f"| {ms(c['name'])} |")
    chan = [c for c in result["cases"] if c["group"] == "channel"]
    if chan:
        lines += ["", "| UE channel (issue 26) | total (ms) | log-distance twin (ms) | ratio |",
                  "|---|---|---|---|"]
        for c in chan:
            twin = cases.get(c["params"].get("twin"))
            lines.append(f"| {c['name']} | {ms(c['name'])} | "
                         f"{ms(twin['name']) if twin else '–'} | "
                         f"{c['median_s'] / twin['median_s']:.2f}× |" if twin else
                         f"| {c['name']} | {ms(c['name'])} | – | – |")
    alt = [c for c in result["cases"] if c["group"] == "altitude" and "twin" in c["params"]]
    if alt:
        lines += ["", "| altitude decisions (issue 27) | total (ms) | planar twin (ms) | ratio |",
                  "|---|---|---|---|"]
        for c in alt:
            twin = cases.get(c["params"]["twin"])
            lines.append(f"| {c['name']} | {ms(c['name'])} | "
                         f"{ms(twin['name']) if twin else '–'} | "
                         f"{c['median_s'] / twin['median_s']:.2f}× |" if twin else
                         f"| {c['name']} | {ms(c['name'])} | – | – |")
    runs = [c for c in result["cases"] if c["group"] == "run"]
    if runs:
        lines += ["", "| default `coco run` (41 stages) | wall time (s) |", "|---|---|"]
        for c in runs:
            what = ("fresh process, empty numba cache" if c["name"].endswith("fresh_cache")
                    else f"solver = {c['params']['solver']}")
            lines.append(f"| {what} | {c['median_s']:.2f} "
                         f"({c['min_s']:.2f}–{c['max_s']:.2f}) |")
        fresh = cases.get("run/default/fresh_cache")
        if fresh:
            p = fresh["params"]
            lines += ["", f"Fresh numba cache: building the simulator (compiling) "
                      f"{p['setup_s']:.1f} s; first stage {1e3 * p['first_stage_s']:.1f} ms, "
                      f"later stages {1e3 * p['later_stage_s']:.1f} ms (median)."]
    exports = [c for c in result["cases"] if c["group"] == "export"]
    if exports:
        lines += ["", "| `coco export` | UAVs × stages | wall time (s) | size (MB) | target |",
                  "|---|---|---|---|---|"]
        for c in exports:
            p = c["params"]
            lines.append(f"| {p['format']} | {p['n_uavs']} × {p['stages']} "
                         f"| {c['median_s']:.2f} ({c['min_s']:.2f}–{c['max_s']:.2f}) "
                         f"| {p['bytes'] / 1e6:.1f} | ≤ {p['target_s']:g} s |")
    city = [c for c in result["cases"] if c["group"] == "city"]
    if city:
        lines += ["", "| `city` stage, first stages of dispersal | ROI cells | total (ms) "
                  "| paper's weights (ms) | ratio |", "|---|---|---|---|---|"]
        for c in city:
            p = c["params"]
            lines.append(f"| n = {p['n_uavs']}, coverage_norm = {p['coverage_norm']} "
                         f"| {p['n_cells']} | {ms(c['name'])} | {1e3 * p['roi_s']:.1f} "
                         f"| {c['median_s'] / p['roi_s']:.2f}× |")
    swarm = [c for c in result["cases"] if c["group"] == "swarm"]
    if swarm:
        lines += ["", "| whole-swarm stage | total (ms) | " + " | ".join(PARTS)
                  + " | other | peak memory (MB) |", "|---" * (len(PARTS) + 4) + "|"]
        for row in format_parts(result):
            lines.append("| " + " | ".join((row[0],) + row[2:]) + " |")
    for cov, sc in (result.get("scaling") or {}).items():
        lines += ["", describe_fit(cov, sc) + "."]
    return "\n".join(lines)


def _commit():
    """The git commit of the timed source (issue 28: the performance page names it)."""
    from cocogames.io.manifest import provenance
    return provenance()["commit"]
