"""``sweep()``: read a sweep file, run every variant x seed on the executor of ``coco
reproduce``, and write ``summary.csv``, the declared tables (``tables.md``, ``tables.json``)
and figures."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from cocogames.experiments.definition import Sweep, load_sweep
from cocogames.experiments.execute import Interrupted, RunOutcome, execute, write_shared_plotly
from cocogames.experiments.figures import draw_figure
from cocogames.experiments.tables import load_runs, make_table, sweep_markdown
from cocogames.io.files import (
    atomic_write,
    output_lock,
    prepare_output_dir,
    save_figure,
    write_json,
    write_text,
)
from cocogames.io.manifest import provenance, provenance_line
from cocogames.sim.checkpoint import CHECKPOINT_EVERY_S

__all__ = ["SweepResult", "sweep", "check_plugins", "command_line"]


@dataclass
class SweepResult:
    """What :func:`sweep` did: the output folder, one outcome per run, the runs' table (as in
    ``summary.csv``), the tables' numbers (as in ``tables.json``), the figure files, the
    wall time."""

    root: Path
    sweep: Sweep
    outcomes: list[RunOutcome]
    runs: pd.DataFrame
    tables: list[dict]
    figures: list[str]
    wall_time_s: float

    @property
    def failures(self) -> list[RunOutcome]:
        """The outcomes of the runs that failed."""
        return [o for o in self.outcomes if not o.ok]


def check_plugins(sweep: Sweep) -> None:
    """Refuse, before any run, a controller or backend that cannot be built here (unknown,
    not installed): a :class:`~cocogames.config.ConfigError` naming it (and how to install
    it)."""
    from cocogames.controllers import REGISTRY as CONTROLLERS
    from cocogames.network import REGISTRY as BACKENDS
    for controller in sorted({v.scenario.controller for v in sweep.variants}):
        CONTROLLERS.resolve(controller)
    for backend in sorted({v.scenario.backend for v in sweep.variants}):
        BACKENDS.resolve(backend)


def command_line(sweep: Sweep, seeds_given: bool = False) -> str:
    """``coco sweep FILE`` (with ``--seeds`` when the seeds are not the file's, and ``--only``
    when part of its variants were run)."""
    cmd = f"coco sweep {sweep.source or sweep.name + '.toml'}"
    for key, values in sweep.only:
        cmd += f" --only {key}={','.join(values)}"
    if seeds_given:
        s = sweep.seeds
        cmd += (f" --seeds {len(s)}" if s == tuple(range(len(s)))
                else f" --seeds {','.join(map(str, s))}")
    return cmd


def sweep(definition, out, *, seeds=None, workers: int | None = None, ray=None,
          resume: bool = False, progress: Callable[[RunOutcome], None] | None = None,
          on_plan: Callable[[int], None] | None = None, stop=None,
          checkpoint_every_s: float = CHECKPOINT_EVERY_S,
          stages: Callable[[str, int, int], None] | None = None,
          only=None) -> SweepResult:
    """Run a sweep and write its folder.

    Parameters
    ----------
    definition : a sweep file's path, or a :class:`~cocogames.experiments.Sweep`
    out : the output folder: ``runs/<variant>/seed-<s>/`` (each in the format of ``coco
        run``), ``summary.csv`` (one row per run), ``tables.md`` and ``tables.json``, one PNG
        per figure, and ``sweep.toml`` (the file). An existing non-empty folder needs
        ``resume``, which reuses every run made for the same scenario with intact files; the
        folder is locked for the whole sweep.
    seeds : N, a list or ``"0,3,5"`` instead of the file's seeds
    only : run only part of the variants: variant key -> values, or ``"KEY=V1,V2"`` strings
        (:meth:`~cocogames.experiments.Sweep.restricted`); the tables and figures are made of
        those runs
    workers, ray, progress, stop, stages : those of
        :func:`~cocogames.experiments.execute.execute`
        (local processes, or Ray: True for a local instance, an address for a cluster; a
        callback per finished run; a stop request)
    on_plan : called with the number of runs before any runs
    checkpoint_every_s : how often (s of wall time; 0: never) a long run writes its
        checkpoint, from which ``resume`` continues it (that of
        :func:`~cocogames.experiments.execute.execute`)

    Notes
    -----
    A stop request (or ``KeyboardInterrupt``) raises
    :class:`~cocogames.experiments.execute.Interrupted` once the finished runs are safe.
    """
    sw = definition if isinstance(definition, Sweep) else load_sweep(definition)
    given = seeds is not None
    if given:
        sw = sw.with_seeds(seeds)
    if only:
        sw = sw.restricted(only)
    check_plugins(sw)
    with output_lock(out, command="coco sweep"):
        return _sweep(sw, out, given, workers, ray, resume, progress, on_plan, stop,
                      checkpoint_every_s, stages)


def _sweep(sw, out, seeds_given, workers, ray, resume, progress, on_plan, stop,
           checkpoint_every_s, stages):
    root = prepare_output_dir(out, force=resume)
    start = time.perf_counter()
    specs = sw.runs()
    if on_plan:
        on_plan(len(specs))
    if sw.text is not None:
        write_text(root / "sweep.toml", sw.text)
    write_shared_plotly(root)
    outcomes = execute(specs, root, workers, ray, resume, progress, stop=stop,
                       checkpoint_every_s=checkpoint_every_s, stages=stages)
    if stop is not None and stop.requested:
        raise Interrupted(outcomes, 0, 0)
    runs = load_runs(sw, root)
    with atomic_write(root / "summary.csv") as tmp:
        runs.to_csv(tmp, index=False)
    tables = [make_table(t, runs, sw) for t in sw.tables]
    figures = []
    if len(runs):
        import matplotlib.pyplot as plt
        for f in sw.figures:
            fig = draw_figure(f, runs, sw)
            save_figure(root / f"{f.name}.png", fig, dpi=130)
            plt.close(fig)
            figures.append(f"{f.name}.png")
    wall = time.perf_counter() - start
    command = command_line(sw, seeds_given)
    failures = [f"{o.spec.label}: {o.error}" for o in outcomes if not o.ok]
    made = provenance()  # the commit and machine that made the tables (issue 28)
    write_json(root / "tables.json", {"title": sw.title, "command": command,
                                      "seeds": list(sw.seeds), "runs": len(runs),
                                      "failures": failures, "wall_time_s": wall,
                                      "tables": tables, "provenance": made})
    write_text(root / "tables.md", sweep_markdown(sw, tables, runs, command, figures)
               + "\n" + provenance_line(made) + "\n")
    return SweepResult(Path(root), sw, outcomes, runs, tables, figures, wall)
