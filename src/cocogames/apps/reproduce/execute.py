"""Running a reproduction's specs: one at a time, on a local process pool, or as Ray tasks.

Every run is written atomically to its folder (:meth:`RunSpec.path`): first to a hidden
temporary folder beside it, then renamed, so a reproduction interrupted at any point can be
resumed: complete runs are skipped, broken ones redone (:func:`pending_runs`).

Plug-ins registered in this process (``cocogames.controllers.register(...)`` and the like)
travel with every task as :func:`cocogames.config.plugins.snapshot` bytes and are restored in
the worker before it simulates, so a controller defined in a script or a test runs in worker
processes (fork or spawn) and on Ray workers too.
"""

from __future__ import annotations

import os
import shutil
import sys
import time
import traceback
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

from cocogames.apps.reproduce.plan import RunSpec
from cocogames.config import plugins
from cocogames.config.plugins import PluginUnavailable
from cocogames.sim.result import run_is_complete, write_run

__all__ = ["RunOutcome", "run_one", "pending_runs", "execute", "ray_pythonpath",
           "SHARED_PLOTLY", "write_shared_plotly"]

#: the plotly.js that every run's report.html of a reproduction loads, in its root folder
SHARED_PLOTLY = "plotly.min.js"


def write_shared_plotly(root) -> Path:
    """Write ``root/plotly.min.js`` (once), which the runs' pages share: one copy instead of
    one embedded in each of hundreds of pages."""
    from cocogames.io.files import write_text
    path = Path(root) / SHARED_PLOTLY
    if not path.is_file():
        from plotly.offline import get_plotlyjs
        write_text(path, get_plotlyjs())
    return path


@dataclass(frozen=True)
class RunOutcome:
    """What became of one spec: ``ok`` (written, or already complete when ``skipped``), or
    the failure's one-line ``error``."""

    spec: RunSpec
    ok: bool
    skipped: bool = False
    error: str = ""
    wall_time_s: float = 0.0


def run_one(spec: RunSpec, root: str, plugin_data: bytes | None = None) -> RunOutcome:
    """Simulate one spec and write it atomically (temporary folder, then rename).

    ``plugin_data`` (from :func:`cocogames.config.plugins.snapshot`) is restored first, so
    the parent's registered plug-ins resolve in a worker process. A failure is returned as an
    outcome, never raised.
    """
    from cocogames.sim import simulator  # looked up per call, so a patched simulate is used
    final = spec.path(root)
    tmp = final.parent / f".{final.name}.tmp-{os.getpid()}"
    start = time.perf_counter()
    try:
        plugins.restore(plugin_data)
        result = simulator.simulate(spec.scenario)
        if tmp.exists():
            shutil.rmtree(tmp)
        shared = Path(os.path.relpath(Path(root) / SHARED_PLOTLY, final)).as_posix()
        write_run(result, tmp, plotly_js=shared)
        if final.exists():
            shutil.rmtree(final)
        os.replace(tmp, final)
        return RunOutcome(spec, ok=True, wall_time_s=time.perf_counter() - start)
    except Exception as exc:  # a failed run is reported, and does not stop the others
        shutil.rmtree(tmp, ignore_errors=True)
        detail = traceback.format_exception_only(type(exc), exc)[-1].strip()
        return RunOutcome(spec, ok=False, error=detail, wall_time_s=time.perf_counter() - start)


def pending_runs(specs, root, resume: bool) -> tuple[list[RunSpec], list[RunOutcome]]:
    """``(to run, skipped outcomes)``: with ``resume`` a spec whose folder holds a complete
    run is skipped; every other is to run. Temporary folders left by interrupted runs are
    removed."""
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
            resume: bool = False, progress: Callable[[RunOutcome], None] | None = None,
            mp_context=None) -> list[RunOutcome]:
    """Run every spec not already complete (with ``resume``); returns one outcome per spec,
    the skipped ones first.

    Parameters
    ----------
    workers : local processes (default: all cores; 1 runs in this process); with ``ray``,
        the CPUs of a local Ray instance
    ray : None (or False) for the process pool; True (or "") for a local Ray instance; an
        address string for a running Ray cluster
    progress : called with each finished (or skipped) run's outcome
    mp_context : a :mod:`multiprocessing` context for the pool (default: the platform's)
    """
    todo, outcomes = pending_runs(specs, root, resume)
    for o in outcomes:
        if progress:
            progress(o)
    if not todo:
        return outcomes
    root = str(Path(root).resolve())  # workers may run in another folder
    if ray is not None and ray is not False:
        results = _execute_ray(todo, root, ray, workers, progress)
    else:
        results = _execute_pool(todo, root, workers, progress, mp_context)
    return outcomes + results


def _execute_pool(todo, root, workers, progress, mp_context):
    workers = workers or os.cpu_count() or 1
    out = []
    if workers == 1:  # in this process: the registrations are already here
        for spec in todo:
            o = run_one(spec, root)
            out.append(o)
            if progress:
                progress(o)
        return out
    data = plugins.snapshot()
    with ProcessPoolExecutor(max_workers=workers, mp_context=mp_context) as pool:
        futures = [pool.submit(run_one, spec, root, data) for spec in todo]
        for f in as_completed(futures):
            o = f.result()
            out.append(o)
            if progress:
                progress(o)
    return out


def ray_pythonpath() -> str:
    """``PYTHONPATH`` for the workers of a local Ray instance: this process's ``sys.path``
    folders and the current folder, so ``package.module:Class`` plug-ins (and the modules of
    pickled registrations) import there as here."""
    entries = []
    for p in [*sys.path, os.getcwd()]:
        if p and os.path.isdir(p) and p not in entries:
            entries.append(p)
    return os.pathsep.join(entries)


def _execute_ray(todo, root, address, workers, progress):
    try:
        import ray
    except ImportError as exc:
        raise PluginUnavailable("--ray needs Ray: pip install 'cocogames[ray]'") from exc
    started_here = not ray.is_initialized()
    if started_here:
        if isinstance(address, str) and address:
            ray.init(address=address, log_to_driver=False)  # the cluster's runtime_env
        else:
            ray.init(num_cpus=workers or os.cpu_count(), include_dashboard=False,
                     log_to_driver=False,
                     runtime_env={"env_vars": {"PYTHONPATH": ray_pythonpath()}})
    try:
        data = ray.put(plugins.snapshot())
        task = ray.remote(run_one)
        pending = [task.remote(spec, root, data) for spec in todo]
        out = []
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
