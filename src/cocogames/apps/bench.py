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
    for n in {8, 64, 256, 1000}: the whole ``Simulator.step`` at t = 0 (ROI from the UEs,
    network step, the controller's every local game and action, the stage's metrics and
    trajectory rows), each repeat on a fresh simulator; the network, controller and metrics
    parts are recorded too (:func:`swarm_stage`).
``run``
    The wall time of the default ``coco run`` (``simulate(Scenario())``, 41 stages), with the
    fast and (full suite) the reference solver.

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

__all__ = ["Case", "local_instance", "local_stage_times", "roi_with_cells", "run_bench",
           "swarm_stage", "plot_scaling",
           "format_table", "PAPER_STAGE_S", "FULL", "QUICK"]

#: the paper's "under 50 ms for most cases" per stage (C++, 3-8 UAVs)
PAPER_STAGE_S = 0.050

FULL = dict(neighbours=(1, 2, 4, 8, 16, 32), cells=(100, 1000, 10000), swarm=(8, 64, 256, 1000),
            swarm_coverage=("default", "expected"), reference_neighbours=(1, 2, 4, 8), run=True,
            run_reference=True, repeats=7)
QUICK = dict(neighbours=(1, 8), cells=(1000,), swarm=(8, 64), swarm_coverage=("default",),
             reference_neighbours=(1,), run=True, run_reference=False, repeats=3)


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


def local_stage_times(pos, vel, roi, hop_counts, coverage: str, solver: str
                      ) -> tuple[float, float]:
    """(coverage time, mean-field time) of one local stage, seconds: the stage tables and the
    solver's preparation and game build, then the sweeps, for ``solver`` (a registry name)."""
    from cocogames.config import GameParams
    from cocogames.game import StageTables, make_solver
    s = make_solver(solver)
    t0 = time.perf_counter()
    tables = StageTables.build(pos, vel, roi, hop_counts, GameParams(coverage=coverage))
    prepared = s.prepare(tables)
    t1 = time.perf_counter()
    res = s.solve(tables.local_game(np.arange(len(pos))), prepared)
    return (t1 - t0) + res.build_time_s, res.solve_time_s


def swarm_stage(n: int, coverage: str = "default") -> dict:
    """One whole :meth:`Simulator.step` at t = 0 of the ``scale`` preset with ``n`` UAVs, on a
    fresh simulator: what a user waits for per stage (ROI, network, controller, metrics,
    recording), with the simulator's own split of it."""
    from cocogames.config import scale_scenario
    from cocogames.sim import Simulator
    sc = scale_scenario(n)
    if coverage != "default":
        sc = sc.replace(game__coverage=coverage)
    sim = Simulator(sc)
    t0 = time.perf_counter()
    row = sim.step()
    total = time.perf_counter() - t0
    return {"total": total, **{k: v for k, v in sim.timings.items()},
            "n_cells": sim.rois[-1].n_cells, "coverage": sc.game.coverage,
            "k": sc.game.hop_limit, "settle": sc.game.settle,
            "threads": getattr(sim.controller, "threads", 1),
            "mean_neighbourhood": row["mean_neighbourhood_size"]}


def _default_run(solver: str) -> float:
    from cocogames.config import Scenario
    from cocogames.sim.simulator import simulate
    sc = Scenario()
    if solver != "fast":
        sc = sc.replace(game__solver=solver)
    t0 = time.perf_counter()
    simulate(sc)
    return time.perf_counter() - t0


def run_bench(quick: bool = False, repeats: int | None = None, progress: Callable | None = None,
              **overrides) -> dict:
    """Run the suite; returns the JSON-ready result (``cases``, ``scaling``, ``machine``).

    Parameters
    ----------
    quick : the :data:`QUICK` subset (under a minute) instead of :data:`FULL`
    repeats : timed repeats per case (default 7, quick 3); the swarm case at n >= 1000 uses
        at most 3
    progress : called with each finished :class:`Case`
    overrides : replace entries of the configuration (``neighbours``, ``cells``, ``swarm``,
        ``reference_neighbours``, ``run``, ``run_reference``)
    """
    cfg = dict(QUICK if quick else FULL)
    cfg.update(overrides)
    reps = int(repeats if repeats is not None else cfg["repeats"])
    cases: list[Case] = []

    def done(case):
        cases.append(case)
        if progress is not None:
            progress(case)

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
        if not cfg["swarm"]:
            break
        swarm_stage(min(cfg["swarm"]), coverage)  # warm-up (compilation)
        series = []
        for n in cfg["swarm"]:
            n_rep = reps if n < 1000 else min(reps, 3)
            runs = [swarm_stage(n, coverage) for _ in range(n_rep)]
            params = dict(n_uavs=n, n_cells=runs[0]["n_cells"], coverage=runs[0]["coverage"],
                          threads=runs[0]["threads"],
                          k=runs[0]["k"], settle=runs[0]["settle"],
                          mean_neighbourhood=float(np.mean([x["mean_neighbourhood"]
                                                           for x in runs])),
                          network_median_s=float(np.median([x["network"] for x in runs])),
                          controller_median_s=float(np.median([x["controller"] for x in runs])),
                          metrics_median_s=float(np.median([x["metrics"] for x in runs])))
            case = Case("swarm", f"swarm/{runs[0]['coverage']}/n{n}", params,
                        [x["total"] for x in runs])
            series.append(case)
            done(case)
        swarm_series.append(series)
    if cfg["run"]:
        solvers = ["fast"] + (["reference"] if cfg["run_reference"] else [])
        for solver in solvers:
            if solver == "fast":
                _default_run(solver)  # warm-up
            n_rep = max(2, min(reps, 3)) if solver == "fast" else 2
            done(Case("run", f"run/default/{solver}", dict(solver=solver),
                      [_default_run(solver) for _ in range(n_rep)]))
    scaling = {}
    for series in swarm_series:
        if len(series) < 2:
            continue
        ns = np.array([c.params["n_uavs"] for c in series], float)
        med = np.array([c.median_s for c in series])
        slope, icpt = np.polyfit(np.log(ns), np.log(med), 1)
        fit = {"n_uavs": ns.astype(int).tolist(), "median_s": med.tolist(),
               "exponent": float(slope), "prefactor_s": float(np.exp(icpt))}
        if len(ns) >= 3:
            s2, _ = np.polyfit(np.log(ns[1:]), np.log(med[1:]), 1)
            fit["exponent_without_smallest"] = float(s2)
        scaling[series[0].params["coverage"]] = fit
    return {
        "quick": bool(quick),
        "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "machine": {"platform": platform.platform(), "python": platform.python_version(),
                    "processor": platform.processor(), "cpu_count": os.cpu_count()},
        "paper_stage_s": PAPER_STAGE_S,
        "cases": [c.to_dict() for c in cases],
        "scaling": scaling,
    }


def format_table(result: dict) -> list[tuple[str, str, str, str, str]]:
    """Rows ``(case, median, min, max, vs paper 50 ms)`` in milliseconds."""
    rows = []
    for c in result["cases"]:
        ratio = PAPER_STAGE_S / c["median_s"] if c["group"] != "run" and c["median_s"] > 0 else None
        rows.append((c["name"], f"{1e3 * c['median_s']:.2f}", f"{1e3 * c['min_s']:.2f}",
                     f"{1e3 * c['max_s']:.2f}", "" if ratio is None else f"{ratio:.2f}x"))
    return rows


def write_json(result: dict, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=2))
    return path


def plot_scaling(result, path) -> Path:
    """Whole-swarm stage time vs n, log-log, with the fitted power law (``docs/scaling.png``).

    ``result`` is one result of :func:`run_bench` or a list of them (e.g. one per coverage
    mode), each drawn as its own series."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    results = result if isinstance(result, (list, tuple)) else [result]
    fig, ax = plt.subplots(figsize=(6.8, 4.8))
    k = 0
    for res in results:
        modes = sorted({c["params"]["coverage"] for c in res["cases"] if c["group"] == "swarm"})
        if not modes:
            raise ValueError("the result has no swarm cases to plot")
        for cov in modes:
            sw = [c for c in res["cases"]
                  if c["group"] == "swarm" and c["params"]["coverage"] == cov]
            n = np.array([c["params"]["n_uavs"] for c in sw], float)
            med = np.array([c["median_s"] for c in sw])
            lo = np.array([c["min_s"] for c in sw])
            hi = np.array([c["max_s"] for c in sw])
            col = f"C{2 * k}"
            sc = (res.get("scaling") or {}).get(cov, {})
            fit = f"; fit ∝ n^{sc['exponent']:.2f}" if "exponent" in sc else ""
            ax.errorbar(n, med, yerr=[med - lo, hi - med], fmt="o-", color=col, capsize=3,
                        label=f"whole stage, {cov} coverage (median, min–max{fit})")
            if "exponent" in sc:
                grid = np.geomspace(n.min(), n.max(), 50)
                ax.plot(grid, sc["prefactor_s"] * grid ** sc["exponent"], color=col, lw=0.8,
                        alpha=0.6)
            if k == 0:
                net = np.array([c["params"].get("network_median_s", np.nan) for c in sw])
                ax.plot(n, net, "^:", color="C4", ms=4,
                        label="of which network (links, hop counts)")
                ax.plot(n, med[0] * n / n[0], color="0.5", lw=0.8, ls="-.",
                        label="slope 1 (linear)")
                ax.plot(n, med[0] * (n / n[0]) ** 2, color="0.5", lw=0.8, ls=(0, (1, 3)),
                        label="slope 2 (quadratic)")
            k += 1
    ax.axhline(1.0, color="C3", lw=0.8, ls="--", label="1 s stage period")
    ax.axhline(PAPER_STAGE_S, color="0.3", lw=0.8, ls=":", label="paper: 50 ms per stage")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("swarm size n (UAVs); scale preset, ROI ≈ 25 cells (2500 m²) per UAV")
    ax.set_ylabel("wall time of one stage (s)")
    p0 = [c for c in results[0]["cases"] if c["group"] == "swarm"][0]["params"]
    ax.set_title(f"CoCo stage time vs swarm size (distributed, k = {p0.get('k', 3)}, "
                 f"fast solver, {p0.get('threads', 1)} thread(s))", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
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
                         f"| {1e3 * p['network_median_s']:.1f} | {1e3 * p['games_median_s']:.0f} "
                         f"| {ms(c['name'])} |")
    runs = [c for c in result["cases"] if c["group"] == "run"]
    if runs:
        lines += ["", "| default `coco run` (41 stages) | wall time (s) |", "|---|---|"]
        for c in runs:
            lines.append(f"| solver = {c['params']['solver']} | {c['median_s']:.2f} "
                         f"({c['min_s']:.2f}–{c['max_s']:.2f}) |")
    for cov, sc in (result.get("scaling") or {}).items():
        lines += ["", f"Fitted exponent of the whole-swarm stage time ({cov} coverage) over n = "
                  f"{', '.join(map(str, sc['n_uavs']))}: **{sc['exponent']:.2f}**"
                  + (f" ({sc['exponent_without_smallest']:.2f} without n = {sc['n_uavs'][0]})"
                     if "exponent_without_smallest" in sc else "") + "."]
    return "\n".join(lines)
