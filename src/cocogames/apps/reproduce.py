"""Reproducing the paper's Section V (SPEC §10): plan the runs, execute them, aggregate, draw.

Runs are grouped by experiment (controller x scenario) and configuration (n, k); each trial is a
seed. Every run is written atomically to ``DIR/runs/<experiment>/<config>/seed-<s>/`` in the
format of ``coco run`` (first to a hidden temporary folder, then renamed), so a reproduction
interrupted at any point can be resumed: complete runs are skipped, broken ones redone.

Runs execute on a local process pool by default, or as Ray tasks (``ray=...``).
"""

from __future__ import annotations

import json
import os
import shutil
import time
import traceback
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd

from cocogames.io.files import prepare_output_dir, save_figure, write_text
from cocogames.sim.result import run_is_complete, write_run
from cocogames.config import Scenario

__all__ = ["FIGURES", "parse_figures", "RunSpec", "RunOutcome", "plan_runs", "execute", "summarize",
           "reproduce", "evaluate_claims"]

FIGURES = ("2a", "2b", "3a", "3b", "4", "5", "6")
SWARM_SIZES = (3, 5, 8)
HOP_LIMITS = (1, 2, 3)


def parse_figures(figures) -> tuple[str, ...]:
    """The figures asked for: ``"all"``, a comma-separated string, or a sequence of names;
    an unknown name is a :class:`~cocogames.config.ConfigError` naming it and the choices."""
    if isinstance(figures, str):
        figures = FIGURES if figures.strip() == "all" else [
            f.strip() for f in figures.split(",") if f.strip()]
    figures = tuple(figures)
    for f in figures:
        if f not in FIGURES:
            from cocogames.config import ConfigError
            raise ConfigError(f"unknown figure {f!r}; choose from {', '.join(FIGURES)} or all")
    return figures


@dataclass(frozen=True)
class RunSpec:
    """One simulation of the reproduction."""

    experiment: str      # e.g. "coco-stationary"
    config: str          # e.g. "n5-k3"
    seed: int
    scenario: Scenario

    def path(self, root) -> Path:
        return Path(root) / "runs" / self.experiment / self.config / f"seed-{self.seed}"


@dataclass(frozen=True)
class RunOutcome:
    spec: RunSpec
    ok: bool
    skipped: bool = False
    error: str = ""
    wall_time_s: float = 0.0


def _experiments_for(figures) -> dict[str, list[tuple[int, int]]]:
    """experiment -> [(n, k)] needed by the requested figures."""
    need: dict[str, set] = {}

    def add(exp, nk):
        need.setdefault(exp, set()).update(nk)

    k3 = [(n, 3) for n in SWARM_SIZES]
    if "3a" in figures:
        add("coco-stationary", [(n, k) for n in SWARM_SIZES for k in HOP_LIMITS])
    if "4" in figures or "5" in figures:
        add("coco-stationary", k3)
        add("coco-moving", k3)
    if "6" in figures:
        for exp in ("disk-stationary", "disk-moving", "adaptive-stationary"):
            add(exp, k3)
        add("coco-stationary", k3)
        add("coco-moving", k3)
    return {e: sorted(v) for e, v in need.items()}


def plan_runs(figures=FIGURES, trials: int = 20, backend: str = "analytic",
              duration_factor: float = 1.0, base: Scenario | None = None) -> list[RunSpec]:
    """Every simulation the requested figures need, seeds ``0 .. trials-1``.

    Parameters
    ----------
    duration_factor : float
        Multiplies the presets' durations (1 for the paper's 40 s / 80 s; smaller for quick
        checks).
    base : Scenario, optional
        Parameters shared by every run (defaults otherwise).
    """
    base = base or Scenario().replace(game__threads=1)  # the parallelism is over runs
    specs = []
    for exp, nks in _experiments_for(figures).items():
        controller, preset = exp.split("-")
        for n, k in nks:
            sc = base.replace(preset=preset, controller=controller, backend=backend,
                              duration=None)
            sc = sc.replace(duration=sc.duration * duration_factor, swarm__n_uavs=n,
                            game__hops=k)
            for seed in range(trials):
                specs.append(RunSpec(exp, f"n{n}-k{k}", seed, sc.replace(seed=seed)))
    return specs


def run_one(spec: RunSpec, root: str) -> RunOutcome:
    """Simulate one spec and write it atomically (temporary folder, then rename)."""
    from cocogames.sim.simulator import simulate
    final = spec.path(root)
    tmp = final.parent / f".{final.name}.tmp-{os.getpid()}"
    start = time.perf_counter()
    try:
        result = simulate(spec.scenario)
        if tmp.exists():
            shutil.rmtree(tmp)
        write_run(result, tmp)
        if final.exists():
            shutil.rmtree(final)
        os.replace(tmp, final)
        return RunOutcome(spec, ok=True, wall_time_s=time.perf_counter() - start)
    except Exception as exc:  # a failed run is reported, and does not stop the others
        shutil.rmtree(tmp, ignore_errors=True)
        detail = traceback.format_exception_only(type(exc), exc)[-1].strip()
        return RunOutcome(spec, ok=False, error=detail, wall_time_s=time.perf_counter() - start)


def _pending(specs, root, resume: bool) -> tuple[list[RunSpec], list[RunOutcome]]:
    todo, skipped = [], []
    for spec in specs:
        path = spec.path(root)
        for stale in path.parent.glob(f".{path.name}.tmp-*"):
            shutil.rmtree(stale, ignore_errors=True)  # left by an interrupted run
        if resume and run_is_complete(path):
            skipped.append(RunOutcome(spec, ok=True, skipped=True))
        else:
            todo.append(spec)
    return todo, skipped


def execute(specs, root, workers: int | None = None, ray: str | bool | None = None,
            resume: bool = False, progress: Callable[[RunOutcome], None] | None = None
            ) -> list[RunOutcome]:
    """Run every spec not already complete (with ``resume``); returns one outcome per spec.

    Parameters
    ----------
    workers : local processes (default: all cores); ignored with ``ray``
    ray : None for the process pool; True (or "") for a local Ray instance; an address string
        for a running Ray cluster
    progress : called with each finished (or skipped) run's outcome
    """
    todo, outcomes = _pending(specs, root, resume)
    for o in outcomes:
        if progress:
            progress(o)
    if not todo:
        return outcomes
    root = str(root)
    if ray is not None and ray is not False:
        results = _execute_ray(todo, root, ray, workers, progress)
    else:
        results = _execute_pool(todo, root, workers, progress)
    return outcomes + results


def _execute_pool(todo, root, workers, progress):
    workers = workers or os.cpu_count() or 1
    out = []
    if workers == 1:
        for spec in todo:
            o = run_one(spec, root)
            out.append(o)
            if progress:
                progress(o)
        return out
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(run_one, spec, root) for spec in todo]
        for f in as_completed(futures):
            o = f.result()
            out.append(o)
            if progress:
                progress(o)
    return out


def _execute_ray(todo, root, address, workers, progress):
    try:
        import ray
    except ImportError as exc:
        from cocogames.network import BackendUnavailable
        raise BackendUnavailable("--ray needs Ray: pip install 'cocogames[ray]'") from exc
    started_here = not ray.is_initialized()
    if started_here:
        if isinstance(address, str) and address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(num_cpus=workers or os.cpu_count(), include_dashboard=False,
                     log_to_driver=False)
    task = ray.remote(run_one)
    pending = [task.remote(spec, root) for spec in todo]
    out = []
    try:
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            o = ray.get(done[0])
            out.append(o)
            if progress:
                progress(o)
    finally:
        if started_here:
            ray.shutdown()
    return out


# --- aggregation -----------------------------------------------------------------------------

def _load_tables(specs, root):
    rows = []
    series = []
    for spec in specs:
        path = spec.path(root)
        if not run_is_complete(path):
            continue
        summary = json.loads((path / "summary.json").read_text())
        m = pd.read_parquet(path / "metrics.parquet",
                            columns=["t", "avg_ue_rss_dbm", "mean_payoff", "stage_time_s",
                                     "coverage_time_s", "mean_field_time_s"])
        rows.append({"experiment": spec.experiment, "config": spec.config, "seed": spec.seed,
                     "n_uavs": spec.scenario.swarm.n_uavs, "k": spec.scenario.game.hops,
                     **{k: v for k, v in summary.items() if not isinstance(v, (list, dict))}})
        m = m.assign(experiment=spec.experiment, config=spec.config, seed=spec.seed,
                     n_uavs=spec.scenario.swarm.n_uavs, k=spec.scenario.game.hops)
        series.append(m)
    runs = pd.DataFrame(rows)
    ts = pd.concat(series, ignore_index=True) if series else pd.DataFrame()
    return runs, ts


def summarize(runs: pd.DataFrame) -> pd.DataFrame:
    """One row per experiment x configuration: mean and std over trials."""
    if runs.empty:
        return pd.DataFrame()
    g = runs.groupby(["experiment", "config", "n_uavs", "k"], sort=True)
    out = g.agg(trials=("seed", "count"),
                final_rss_mean_dbm=("final_avg_ue_rss_dbm", "mean"),
                final_rss_std_db=("final_avg_ue_rss_dbm", "std"),
                initial_rss_mean_dbm=("initial_avg_ue_rss_dbm", "mean"),
                final_payoff_mean=("final_mean_payoff", "mean"),
                final_payoff_std=("final_mean_payoff", "std"),
                mean_payoff_mean=("mean_payoff", "mean"),
                speed_last_5s_mean=("mean_speed_last_5s", "mean"),
                stage_time_median_s=("mean_stage_time_s", "median"),
                final_connected_fraction_mean=("final_connected_fraction", "mean"))
    return out.reset_index()


def evaluate_claims(summary: pd.DataFrame, runs: pd.DataFrame, ts: pd.DataFrame) -> list[dict]:
    """The paper's claims of SPEC §10, each with a verdict and the numbers behind it."""
    claims = []
    s = summary.set_index(["experiment", "config"]) if not summary.empty else None

    def get(exp, cfg, col):
        try:
            return float(s.loc[(exp, cfg), col])
        except (KeyError, TypeError):
            return float("nan")

    # 1. RSS rises from the start and settles
    coco = runs[runs["experiment"].str.startswith("coco") & (runs["k"] == 3)] if len(runs) else runs
    if len(coco):
        gain = coco["final_avg_ue_rss_dbm"] - coco["initial_avg_ue_rss_dbm"]
        stat = coco[coco["experiment"] == "coco-stationary"]
        settled = (stat["mean_speed_last_5s"] < 0.5).mean() if len(stat) else float("nan")
        ok = bool((gain > 0).mean() >= 0.95 and settled >= 0.8)
        claims.append({"claim": "RSS rises from the start and settles",
                       "verdict": "reproduced" if ok else "not reproduced",
                       "evidence": f"RSS gain > 0 in {(gain > 0).mean():.0%} of CoCo runs "
                                   f"(mean {gain.mean():+.1f} dB); stationary runs at rest "
                                   f"(speed < 0.5 m/s over the last 5 s): {settled:.0%}"})
    # 2. larger k gives higher payoff as the swarm spreads
    parts, rss_parts, wins = [], [], 0
    for n in SWARM_SIZES:
        p1, p3 = get("coco-stationary", f"n{n}-k1", "final_payoff_mean"), \
            get("coco-stationary", f"n{n}-k3", "final_payoff_mean")
        r1, r3 = get("coco-stationary", f"n{n}-k1", "final_rss_mean_dbm"), \
            get("coco-stationary", f"n{n}-k3", "final_rss_mean_dbm")
        if np.isfinite(p1) and np.isfinite(p3):
            wins += p3 > p1
            parts.append(f"n={n}: k=3 {p3:.2f} vs k=1 {p1:.2f}")
            rss_parts.append(f"n={n}: {r3:.2f} vs {r1:.2f} dBm")
    if parts:
        claims.append({"claim": "Larger k gives a higher payoff as the swarm spreads",
                       "verdict": "reproduced" if wins == len(parts) else
                       ("partly reproduced" if wins else "not reproduced"),
                       "evidence": "final mean payoff, " + "; ".join(parts)
                       + "; final UE RSS k=3 vs k=1, " + "; ".join(rss_parts)})
    # 3. CoCo ends above disk and adaptive
    parts, wins, total = [], 0, 0
    for preset, rivals in (("stationary", ("disk", "adaptive")), ("moving", ("disk",))):
        for n in SWARM_SIZES:
            c = get(f"coco-{preset}", f"n{n}-k3", "final_rss_mean_dbm")
            for rival in rivals:
                r = get(f"{rival}-{preset}", f"n{n}-k3", "final_rss_mean_dbm")
                if np.isfinite(c) and np.isfinite(r):
                    total += 1
                    wins += c > r
                    parts.append(f"{preset} n={n}: CoCo {c:.1f} vs {rival} {r:.1f} dBm")
    if total:
        claims.append({"claim": "CoCo ends above disk and adaptive",
                       "verdict": "reproduced" if wins == total else
                       f"not reproduced (CoCo ahead in {wins} of {total})",
                       "evidence": "; ".join(parts)})
    # 4. one stage takes < 50 ms
    if len(ts):
        coco_ts = ts[ts["experiment"].str.startswith("coco")]
        per_uav = coco_ts["stage_time_s"] / coco_ts["n_uavs"]
        med = float(np.median(per_uav)) * 1000
        p95 = float(np.percentile(per_uav, 95)) * 1000
        claims.append({"claim": "One stage takes < 50 ms",
                       "verdict": "reproduced" if p95 < 50 else "not reproduced",
                       "evidence": f"one UAV's local stage (swarm stage time / n, Python, this "
                                   f"machine): median {med:.1f} ms, 95th percentile {p95:.1f} ms"})
    return claims


# --- figures ---------------------------------------------------------------------------------

def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _band(ax, ts, column, label, color):
    g = ts.groupby("t")[column]
    mean, std = g.mean(), g.std().fillna(0.0)
    ax.plot(mean.index, mean.values, color=color, lw=1.8, label=label)
    ax.fill_between(mean.index, mean - std, mean + std, color=color, alpha=0.18, lw=0)


COLORS = {3: "tab:blue", 5: "tab:orange", 8: "tab:red", 1: "tab:purple", 2: "tab:green"}


def fig2a(channel, seed: int = 0):
    """RSS vs distance: expected, and mean ± std of faded samples."""
    from cocogames.models.channel import expected_rss_dbm, sample_fading_db
    plt = _plt()
    d = np.linspace(1, 200, 200)
    rng = np.random.default_rng([seed, 0x2A])
    samples = expected_rss_dbm(d)[None, :] + sample_fading_db(rng, (2000, d.size), channel)
    fig, ax = plt.subplots(figsize=(6, 4), layout="constrained")
    ax.plot(d, expected_rss_dbm(d, channel), color="k", lw=1.5, label="expected $\\psi_R$")
    m, s = samples.mean(axis=0), samples.std(axis=0)
    ax.fill_between(d, m - s, m + s, color="tab:blue", alpha=0.25, label="±1 std with fading")
    ax.axhline(channel.sensitivity_dbm, color="tab:red", ls="--", lw=1,
               label=f"sensitivity {channel.sensitivity_dbm:.0f} dBm")
    ax.set_xlabel("distance (m)")
    ax.set_ylabel("RSS (dBm)")
    ax.set_title(f"Fig. 2a · RSS vs distance (fading variance {channel.fading_var_db2:g} dB²)")
    ax.grid(alpha=0.3)
    ax.legend()
    return fig


def fig2b_data(channel, trials: int = 20, n: int = 8) -> pd.DataFrame:
    """An expanding 8-UAV swarm: reachable nodes and hop count vs average inter-UAV distance."""
    from cocogames.network import hop_matrix
    base = np.random.default_rng([0, 0x2B]).normal(size=(n, 2))
    diffs = base[:, None] - base[None, :]
    mean_d = np.linalg.norm(diffs, axis=-1)[np.triu_indices(n, 1)].mean()
    rows = []
    for target in np.arange(10.0, 151.0, 5.0):
        pos = np.column_stack([base * target / mean_d, np.full(n, 20.0)])
        for seed in range(trials):
            hops = hop_matrix(pos, np.random.default_rng([seed, 0x2B, int(target)]), channel)
            reach = np.isfinite(hops) & ~np.eye(n, dtype=bool)
            rows.append({"distance": target, "seed": seed,
                         "reachable": reach.sum(axis=1).mean() + 1,
                         "hops": hops[reach].mean() if reach.any() else np.nan})
    return pd.DataFrame(rows)


def fig2b(channel, trials: int = 20):
    plt = _plt()
    df = fig2b_data(channel, trials)
    g = df.groupby("distance")
    fig, ax = plt.subplots(figsize=(6, 4), layout="constrained")
    for col, color, label, axis in (("reachable", "tab:blue", "communicating nodes", ax),
                                    ("hops", "tab:red", "average hop count", ax.twinx())):
        m, s = g[col].mean(), g[col].std()
        axis.plot(m.index, m.values, color=color, lw=1.8, label=label)
        axis.fill_between(m.index, m - s, m + s, color=color, alpha=0.18, lw=0)
        axis.set_ylabel(label + (" (incl. itself)" if col == "reachable" else ""), color=color)
    ax.set_xlabel("average inter-UAV distance (m)")
    ax.set_title("Fig. 2b · expanding 8-UAV swarm, mean ± std over fading draws")
    ax.grid(alpha=0.3)
    return fig


FIG3B_CASES = tuple((m, 1000) for m in (1, 2, 4, 8, 16, 32)) + ((8, 100), (8, 10000))


def fig3b_data(coverage_modes=("expected", "fixed"), repeats: int = 5,
               cases=FIG3B_CASES, solver: str = "fast") -> pd.DataFrame:
    """Time of one UAV's local stage (the game on {i} ∪ N_i, 49 actions): coverage computation
    and mean field separately, median of ``repeats`` after a warm-up; ``cases`` are
    (|N_i|, ROI cells) pairs. Uses the instances of :mod:`cocogames.apps.bench`."""
    from cocogames.apps.bench import local_instance, local_stage_times
    rows = []
    for coverage in coverage_modes:
        for n_nb, cells in cases:
            inst = local_instance(n_nb, cells)
            local_stage_times(*inst, coverage, solver)  # warm-up (compilation, caches)
            times = np.array([local_stage_times(*inst, coverage, solver) for _ in range(repeats)])
            rows.append({"coverage": coverage, "neighbours": n_nb, "cells": inst[2].n_cells,
                         "coverage_ms": 1000 * np.median(times[:, 0]),
                         "mean_field_ms": 1000 * np.median(times[:, 1])})
    return pd.DataFrame(rows)


def fig3b(data: pd.DataFrame):
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), layout="constrained")
    for coverage, ls in (("expected", "-"), ("fixed", "--")):
        d = data[data["coverage"] == coverage]
        by_nb = d[d["cells"].between(700, 1400)].sort_values("neighbours")
        by_cells = d[d["neighbours"] == 8].sort_values("cells")
        for ax, df, x in ((axes[0], by_nb, "neighbours"), (axes[1], by_cells, "cells")):
            ax.plot(df[x], df["coverage_ms"], ls, marker="o", color="tab:blue",
                    label=f"coverage ({coverage})")
            ax.plot(df[x], df["mean_field_ms"], ls, marker="s", color="tab:red",
                    label=f"mean field ({coverage})")
    axes[0].set_xlabel("neighbours $|N_i|$ (ROI ≈ 1000 cells)")
    axes[1].set_xlabel("ROI size (cells of 100 m², $|N_i|$ = 8)")
    axes[1].set_xscale("log")
    for ax in axes:
        ax.set_ylabel("time of one local stage (ms)")
        ax.set_yscale("log")
        ax.axhline(50, color="k", lw=0.8, ls=":", label="paper: 50 ms")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    fig.suptitle("Fig. 3b · one UAV's local stage game (49 actions, fast solver), median of "
                 "5 repeats")
    return fig


def fig3a(ts):
    plt = _plt()
    d = ts[ts["experiment"] == "coco-stationary"]
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), layout="constrained", sharey=True)
    for ax, n in zip(axes, SWARM_SIZES):
        for k in HOP_LIMITS:
            sub = d[(d["n_uavs"] == n) & (d["k"] == k)]
            if len(sub):
                _band(ax, sub, "mean_payoff", f"k = {k}", COLORS[k if k != 3 else 8])
        ax.set_title(f"n = {n} UAVs")
        ax.set_xlabel("time (s)")
        ax.grid(alpha=0.3)
        ax.legend()
    axes[0].set_ylabel("average payoff $M_i$ (dBm)")
    fig.suptitle("Fig. 3a · payoff vs time, stationary ROI, mean ± std over trials")
    return fig


def fig4(root, specs):
    from cocogames.io.plots import plot_trajectory
    from cocogames.sim.result import load_run
    plt = _plt()
    fig, axes = plt.subplots(2, 3, figsize=(15, 9.5), layout="constrained")
    for row, preset in enumerate(("stationary", "moving")):
        for col, n in enumerate(SWARM_SIZES):
            ax = axes[row, col]
            path = next((s.path(root) for s in specs if s.experiment == f"coco-{preset}"
                         and s.config == f"n{n}-k3" and s.seed == 0), None)
            if path is not None and run_is_complete(path):
                plot_trajectory(load_run(path), ax=ax)
            else:
                ax.text(0.5, 0.5, "run missing", ha="center", transform=ax.transAxes)
    fig.suptitle("Fig. 4 · trajectories and final topology (seed 0, k = 3)")
    return fig


def _rss_panels(ts, panels, title, reference=False):
    plt = _plt()
    fig, axes = plt.subplots(1, len(panels), figsize=(5 * len(panels), 3.8),
                             layout="constrained", sharey=True, squeeze=False)
    for ax, (exp, name) in zip(axes[0], panels):
        d = ts[(ts["experiment"] == exp) & (ts["k"] == 3)]
        for n in SWARM_SIZES:
            sub = d[d["n_uavs"] == n]
            if len(sub):
                _band(ax, sub, "avg_ue_rss_dbm", f"n = {n}", COLORS[n])
            if reference:  # CoCo on the same scenario, for comparison
                preset = exp.split("-", 1)[1]
                ref = ts[(ts["experiment"] == f"coco-{preset}") & (ts["k"] == 3)
                         & (ts["n_uavs"] == n)]
                if len(ref):
                    m = ref.groupby("t")["avg_ue_rss_dbm"].mean()
                    ax.plot(m.index, m.values, ls="--", lw=1.0, color=COLORS[n],
                            label=f"CoCo, n = {n}")
        ax.set_title(name)
        ax.set_xlabel("time (s)")
        ax.grid(alpha=0.3)
        ax.legend(loc="lower right", fontsize=7, ncol=2 if reference else 1)
    axes[0, 0].set_ylabel("average UE RSS (dBm)")
    fig.suptitle(title)
    return fig


def write_figures(root, figures, specs, ts, channel, trials, fig3b_cases=FIG3B_CASES
                  ) -> list[str]:
    plt = _plt()
    made = []
    drawers = {
        "2a": lambda: fig2a(channel),
        "2b": lambda: fig2b(channel, trials),
        "3a": lambda: fig3a(ts),
        "3b": lambda: fig3b(fig3b_data(cases=fig3b_cases)),
        "4": lambda: fig4(root, specs),
        "5": lambda: _rss_panels(ts, [("coco-stationary", "CoCo · stationary"),
                                      ("coco-moving", "CoCo · moving")],
                                 "Fig. 5 · average UE RSS, mean ± std over trials"),
        "6": lambda: _rss_panels(ts, [("disk-stationary", "disk · stationary"),
                                      ("disk-moving", "disk · moving"),
                                      ("adaptive-stationary", "adaptive · stationary")],
                                 "Fig. 6 · baselines: average UE RSS, mean ± std over trials "
                                 "(dashed: CoCo means)", reference=True),
    }
    for f in figures:
        fig = drawers[f]()
        name = f"fig{f}.png"
        save_figure(Path(root) / name, fig, dpi=110)
        plt.close(fig)
        made.append(name)
    return made


def markdown_report(summary: pd.DataFrame, claims, wall_s: float) -> str:
    """The README's reproduction table and claims, as Markdown."""
    lines = ["| n | scenario | CoCo (k=3) | disk | adaptive |", "|---|---|---|---|---|"]
    s = summary.set_index(["experiment", "config"]) if not summary.empty else None

    def cell(exp, cfg):
        try:
            r = s.loc[(exp, cfg)]
        except (KeyError, TypeError, AttributeError):
            return "–"
        return f"{r['final_rss_mean_dbm']:.2f} ± {r['final_rss_std_db']:.2f}"

    for preset in ("stationary", "moving"):
        for n in SWARM_SIZES:
            cfg = f"n{n}-k3"
            lines.append(f"| {n} | {preset} | {cell(f'coco-{preset}', cfg)} | "
                         f"{cell(f'disk-{preset}', cfg)} | {cell(f'adaptive-{preset}', cfg)} |")
    lines += ["", "| claim | verdict | evidence |", "|---|---|---|"]
    lines += [f"| {c['claim']} | {c['verdict']} | {c['evidence']} |" for c in claims]
    lines += ["", f"Wall time: {wall_s:.0f} s."]
    return "\n".join(lines) + "\n"


def write_index(root, figure_files, summary: pd.DataFrame, claims, failures, wall_s) -> None:
    """``index.html``: every figure, the summary table and the claims."""
    import html
    rows = "".join(f"<tr><td>{html.escape(c['claim'])}</td><td>{html.escape(c['verdict'])}</td>"
                   f"<td>{html.escape(c['evidence'])}</td></tr>" for c in claims)
    figs = "".join(f'<figure><img src="{f}" alt="{f}"><figcaption>{f}</figcaption></figure>'
                   for f in figure_files)
    fail = "".join(f"<li>{html.escape(x)}</li>" for x in failures) or "<li>none</li>"
    table = summary.to_html(index=False, float_format=lambda v: f"{v:.3f}", border=0) \
        if not summary.empty else "<p>no runs</p>"
    page = f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>cocogames · paper reproduction</title>
<style>body{{font-family:sans-serif;margin:2em;max-width:1400px}} img{{max-width:100%}}
table{{border-collapse:collapse;font-size:13px}} td,th{{padding:3px 8px;border-bottom:1px solid #ddd}}
figure{{margin:1em 0}}</style></head><body>
<h1>CoCo Games · reproduction of Section V</h1>
<p>Wall time {wall_s:.0f} s. Failed runs:</p><ul>{fail}</ul>
<h2>Claims</h2><table><tr><th>claim</th><th>verdict</th><th>evidence</th></tr>{rows}</table>
<h2>Figures</h2>{figs}
<h2>Summary (final values, mean and std over trials)</h2>{table}
</body></html>
"""
    write_text(Path(root) / "index.html", page)


@dataclass
class ReproductionResult:
    root: Path
    outcomes: list
    summary: pd.DataFrame
    claims: list
    figures: list
    wall_time_s: float

    @property
    def failures(self) -> list[RunOutcome]:
        return [o for o in self.outcomes if not o.ok]


def reproduce(out, figures=FIGURES, trials: int = 20, backend: str = "analytic",
              workers: int | None = None, ray=None, resume: bool = False,
              duration_factor: float = 1.0, progress: Callable | None = None,
              on_plan: Callable[[int], None] | None = None,
              fig3b_cases=FIG3B_CASES) -> ReproductionResult:
    """Run the experiments behind ``figures`` and write runs, ``summary.csv``, figures and
    ``index.html`` under ``out``. An existing non-empty ``out`` needs ``resume``."""
    from cocogames.models.channel import ChannelParams
    figures = parse_figures(figures)
    root = prepare_output_dir(out, force=resume)
    start = time.perf_counter()
    specs = plan_runs(figures, trials, backend, duration_factor)
    if on_plan:
        on_plan(len(specs))
    outcomes = execute(specs, root, workers, ray, resume, progress)
    # aggregate every finished run in the folder, so that a resume with fewer figures never
    # shrinks summary.csv, the claims or the index
    everything = plan_runs(FIGURES, trials, backend, duration_factor)
    runs, ts = _load_tables(everything, root)
    summary = summarize(runs)
    from cocogames.io.files import atomic_write
    with atomic_write(root / "summary.csv") as tmp:
        summary.to_csv(tmp, index=False)
    claims = evaluate_claims(summary, runs, ts) if len(runs) else []
    fig_files = write_figures(root, figures, specs, ts, ChannelParams(), trials, fig3b_cases)
    wall = time.perf_counter() - start
    failures = [f"{o.spec.experiment}/{o.spec.config}/seed-{o.spec.seed}: {o.error}"
                for o in outcomes if not o.ok]
    from cocogames.io.files import write_json
    skipped = sum(o.skipped for o in outcomes)
    write_json(root / "claims.json", {"claims": claims, "wall_time_s": wall,
                                      "runs": len(outcomes), "runs_already_complete": skipped,
                                      "failures": failures})
    shown = [f"fig{f}.png" for f in FIGURES if (root / f"fig{f}.png").is_file()]
    write_index(root, shown, summary, claims, failures, wall)
    write_text(root / "summary.md", markdown_report(summary, claims, wall))
    return ReproductionResult(root, outcomes, summary, claims, fig_files, wall)
