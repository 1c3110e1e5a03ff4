"""``reproduce()``: plan the runs, execute them, aggregate every finished run, judge the claims
and write the figures and pages."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from cocogames.apps.reproduce.aggregate import (
    MIN_TRIALS,
    evaluate_claims,
    load_tables,
    summarize,
)
from cocogames.apps.reproduce.plan import FIGURES, parse_figures, plan_runs
from cocogames.apps.reproduce.report import FIG3B_CASES, markdown_report, write_figures, write_index
from cocogames.config import ChannelParams, Scenario
from cocogames.experiments.execute import Interrupted, RunOutcome, execute, write_shared_plotly
from cocogames.io.files import atomic_write, output_lock, prepare_output_dir, write_json, write_text
from cocogames.io.manifest import provenance, provenance_line

__all__ = ["ReproductionResult", "reproduce", "Interrupted", "check_backend"]


@dataclass
class ReproductionResult:
    """What :func:`reproduce` did: the output folder, one outcome per planned run, the
    summary table (as in ``summary.csv``), the claims (as in ``claims.json``), the figure
    files drawn this time, and the wall time."""

    root: Path
    outcomes: list[RunOutcome]
    summary: pd.DataFrame
    claims: list[dict]
    figures: list[str]
    wall_time_s: float

    @property
    def failures(self) -> list[RunOutcome]:
        """The outcomes of the runs that failed."""
        return [o for o in self.outcomes if not o.ok]

    @property
    def redone(self) -> list[RunOutcome]:
        """The runs that were redone because the folder's earlier run failed its checks."""
        return [o for o in self.outcomes if o.redone]


def check_backend(backend: str) -> None:
    """Refuse a backend that cannot be built here (not installed, unknown) before any run:
    a :class:`~cocogames.config.ConfigError` saying how to install it."""
    from cocogames.network import REGISTRY
    REGISTRY.resolve(backend)


def reproduce(out, figures=FIGURES, trials: int = 20, backend: str = "analytic",
              workers: int | None = None, ray=None, resume: bool = False,
              duration_factor: float = 1.0, progress: Callable | None = None,
              on_plan: Callable[[int], None] | None = None,
              fig3b_cases=FIG3B_CASES, information: str = "network",
              stop=None, stages: Callable | None = None) -> ReproductionResult:
    """Run the experiments behind ``figures`` and write runs, ``summary.csv``,
    ``claims.json``, ``summary.md``, figures and ``index.html`` under ``out``. An existing
    non-empty ``out`` needs ``resume``; the folder is locked for the whole reproduction.

    ``workers``, ``ray``, ``progress``, ``stop`` and ``stages`` are those of
    :func:`~.execute.execute`;
    ``on_plan`` is called with the number of planned runs before any runs; ``information``
    is every run's ``[information] mode`` ("network" or "perfect"). A stop request (or
    ``KeyboardInterrupt``) raises :class:`~.execute.Interrupted` once the finished runs are
    safe, before anything is aggregated.
    """
    figures = parse_figures(figures)
    check_backend(backend)
    with output_lock(out, command="coco reproduce"):
        return _reproduce(out, figures, trials, backend, workers, ray, resume,
                          duration_factor, progress, on_plan, fig3b_cases, information, stop,
                          stages)


def _reproduce(out, figures, trials, backend, workers, ray, resume, duration_factor,
               progress, on_plan, fig3b_cases, information, stop,
               stages=None) -> ReproductionResult:
    root = prepare_output_dir(out, force=resume)
    start = time.perf_counter()
    base = Scenario().replace(game__threads=1, information__mode=information)
    specs = plan_runs(figures, trials, backend, duration_factor, base)
    if on_plan:
        on_plan(len(specs))
    write_shared_plotly(root)  # the runs' report.html pages share it (issue 14)
    outcomes = execute(specs, root, workers, ray, resume, progress, stop=stop, stages=stages)
    if stop is not None and stop.requested:  # every run is safe; aggregate on --resume
        raise Interrupted(outcomes, 0, 0)
    # aggregate every finished run in the folder, so that a resume with fewer figures never
    # shrinks summary.csv, the claims or the index
    everything = plan_runs(FIGURES, trials, backend, duration_factor, base)
    runs, ts = load_tables(everything, root)
    summary = summarize(runs)
    with atomic_write(root / "summary.csv") as tmp:
        summary.to_csv(tmp, index=False)
    claims = evaluate_claims(summary, runs, ts) if len(runs) else []
    fig_files = write_figures(root, figures, specs, ts, ChannelParams(), trials, fig3b_cases)
    wall = time.perf_counter() - start
    failures = [f"{o.spec.label}: {o.error}" for o in outcomes if not o.ok]
    redone = [f"{o.spec.label}: {o.redone}" for o in outcomes if o.redone]
    skipped = sum(o.skipped for o in outcomes)
    made = provenance()  # the commit and machine that made the files (issue 28)
    write_json(root / "claims.json", {"claims": claims, "wall_time_s": wall,
                                      "runs": len(outcomes), "runs_already_complete": skipped,
                                      "runs_redone": redone, "failures": failures,
                                      "min_trials_for_verdicts": MIN_TRIALS, "provenance": made})
    shown = [f"fig{f}.png" for f in FIGURES if (root / f"fig{f}.png").is_file()]
    write_index(root, shown, summary, claims, failures, wall, specs=everything, redone=redone)
    write_text(root / "summary.md", markdown_report(summary, claims, wall, figures=figures)
               + "\n" + provenance_line(made) + "\n")
    return ReproductionResult(root, outcomes, summary, claims, fig_files, wall)
