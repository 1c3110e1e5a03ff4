"""Running many runs, the executor of ``coco reproduce`` and ``coco sweep``: one at a time, on
a local process pool, or as Ray tasks.

A run is a *spec* (:class:`Spec`: a scenario, a label and a folder under the output root;
the reproduction's :class:`cocogames.apps.reproduce.RunSpec` and the sweeps'
:class:`cocogames.experiments.SweepRun` are two). Every run is written whole to its folder
(``spec.path(root)``): into a hidden temporary sibling, then moved into place
(:func:`cocogames.sim.result.write_run`), with a ``manifest.json`` of its scenario, version
and file checksums. A batch interrupted at any point can therefore be resumed: a run is
reused only if its manifest matches the spec's scenario and its files their checksums
(:func:`pending_runs`); every other is redone, and why is recorded.

At most one run per worker is in flight. Stopping (a :class:`StopRequest`'s first request)
schedules nothing more and stops the running runs as ``coco run`` stops: each drops the stage
in progress (its executor looks at the request between games) and writes the stages done,
marked partial, which a resume redoes. The request reaches them directly in this process
(``workers=1``), through a :mod:`multiprocessing` event in pool workers, and as a
non-forcing ``ray.cancel`` (Python's SIGINT in the worker, which the task turns into its stop
request) on Ray. A second request (or a ``KeyboardInterrupt``) cancels them at once, writing
nothing. Either way :class:`Interrupted` is raised with the outcomes of every finished run.

Plug-ins registered in this process (``cocogames.controllers.register(...)`` and the like)
travel with every task as :func:`cocogames.config.plugins.snapshot` bytes and are restored in
the worker before it simulates, so a controller defined in a script or a test runs in worker
processes (fork or spawn) and on Ray workers too.
"""

from __future__ import annotations

import os
import shutil
import signal
import sys
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor
from concurrent.futures import wait as wait_futures
from dataclasses import dataclass, replace
from pathlib import Path
from queue import Empty
from typing import Protocol

from cocogames.config import ConfigError, Scenario, plugins
from cocogames.config.plugins import PluginUnavailable
from cocogames.io.files import OutputError, stale_siblings
from cocogames.io.manifest import check_run
from cocogames.sim.checkpoint import (
    CHECKPOINT_EVERY_S,
    Checkpointer,
    checkpoint_path,
    checkpoint_stage,
    clear_checkpoint,
)
from cocogames.sim.result import RUN_FILES, write_run

__all__ = ["Spec", "RunOutcome", "Interrupted", "run_one", "pending_runs", "execute",
           "work_left", "ray_pythonpath", "connect_ray", "REQUIRED_FILES", "SHARED_PLOTLY",
           "write_shared_plotly"]

#: the files a batch's run must hold (and its manifest list) to be reused
REQUIRED_FILES = tuple(n for n in RUN_FILES if n != "manifest.json")

#: how often (s) the scheduler looks at a stop request while runs are in flight
_POLL_S = 0.2

#: how long (s) a Ray task asked to stop may take to write its stages done before it is
#: cancelled by force
_RAY_STOP_GRACE_S = 120.0

#: the plotly.js that every run's report.html of a batch loads, in its root folder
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


class Spec(Protocol):
    """What the executor needs of one run: its scenario, a label for people (``a/b/seed-0``)
    and its folder under the output root. Specs are hashable and pickle (they travel to
    worker processes)."""

    scenario: Scenario

    @property
    def label(self) -> str: ...

    def path(self, root) -> Path: ...


@dataclass(frozen=True)
class RunOutcome:
    """What became of one spec: ``ok`` (written, or already complete when ``skipped``), or
    the failure's one-line ``error``; ``redone`` says why an earlier run in the folder was not
    reused ("" if there was none). ``stopped``: the stop request ended the run before its last
    stage (not ok): ``stages_done`` of them were written, marked partial (nothing if 0).
    ``resumed_from``: the stages done by the checkpoint the run resumed from (0: it started
    at the beginning)."""

    spec: Spec
    ok: bool
    skipped: bool = False
    error: str = ""
    wall_time_s: float = 0.0
    redone: str = ""
    stopped: bool = False
    stages_done: int = 0
    resumed_from: int = 0


class Interrupted(KeyboardInterrupt):
    """A batch (a reproduction, a sweep) stopped by the user before every spec ran.

    ``outcomes``: those of every run finished (or skipped) before the stop; ``partial``:
    runs stopped while running that wrote their stages done, marked partial; ``cancelled``:
    runs stopped while running that wrote nothing (a second request, or stopped before their
    first stage was done); ``remaining``: the specs that did not start. A resume runs the
    last three again.
    """

    def __init__(self, outcomes, cancelled: int, remaining: int, partial: int = 0):
        super().__init__(f"interrupted: {len(outcomes)} runs finished, {partial} partial, "
                         f"{cancelled} cancelled, {remaining} not run")
        self.outcomes = list(outcomes)
        self.cancelled = cancelled
        self.remaining = remaining
        self.partial = partial


def _one_line(exc: BaseException) -> str:
    if isinstance(exc, (ConfigError, OutputError)):
        return str(exc)
    return f"{type(exc).__name__}: {exc}".splitlines()[0] if str(exc) else type(exc).__name__


class _EventStop:
    """A stop request that a :mod:`multiprocessing` event carries into pool workers."""

    def __init__(self, event):
        self.event = event

    @property
    def requested(self) -> bool:
        return self.event.is_set()


#: the stop request of this worker process and the queue its runs' stages go to (set by
#: :func:`_worker_init`)
_WORKER_STOP: dict = {"stop": None, "stages": None}

#: a running run reports its stages done at most this often (s), and at its last stage
_STAGES_EVERY_S = 0.5


class _StageReport:
    """``(done, total)`` of one run's stages to ``send(label, done, total)``, at most every
    :data:`_STAGES_EVERY_S` s and at the last stage (as :meth:`Simulator.run`'s progress)."""

    def __init__(self, label: str, send):
        self.label, self.send, self.last = label, send, 0.0

    def __call__(self, done: int, total: int, row=None) -> None:
        now = time.monotonic()
        if done >= total or now - self.last >= _STAGES_EVERY_S:
            self.last = now
            self.send(self.label, done, total)


def _queue_sender(queue):
    def send(label, done, total):
        try:
            queue.put_nowait((label, done, total))
        except Exception:  # a full or closed queue: progress is not worth failing a run
            pass
    return send


def run_one(spec: Spec, root: str, plugin_data: bytes | None = None,
            stop=None, checkpoint_every_s: float = CHECKPOINT_EVERY_S,
            stages: Callable[[str, int, int], None] | None = None) -> RunOutcome:
    """Simulate one spec and write it whole (temporary folder, manifest, then rename).

    ``plugin_data`` (from :func:`cocogames.config.plugins.snapshot`) is restored first, so
    the parent's registered plug-ins resolve in a worker process. ``stop`` (default: the
    pool worker's, if any) ends the run as :meth:`Simulator.run` does: the stages done are
    written, marked partial, and the outcome is ``stopped``. Every ``checkpoint_every_s`` s
    of wall time (0: never) the run's state is written to its checkpoint
    (:func:`cocogames.sim.checkpoint.checkpoint_path` of its folder), from which a later
    call resumes if it was made for the same scenario; it is removed once the run is written
    whole. ``stages(label, done, total)`` (default: the pool worker's queue, if any) hears
    the run's stages done every half second or so. A failure is returned as an outcome,
    never raised.
    """
    from cocogames.sim import simulator  # looked up per call, so a patched simulate is used
    final = spec.path(root)
    start = time.perf_counter()
    stop = stop if stop is not None else _WORKER_STOP["stop"]
    ckpt = Checkpointer(checkpoint_path(final), checkpoint_every_s,
                        on_skip=lambda why: print(f"{spec.label}: {why}", file=sys.stderr))
    try:
        plugins.restore(plugin_data)
        kw = {"checkpoint": ckpt}
        if stop is not None:
            kw["stop"] = stop
        if stages is None and _WORKER_STOP["stages"] is not None:
            stages = _queue_sender(_WORKER_STOP["stages"])
        if stages is not None:
            kw["progress"] = _StageReport(spec.label, stages)
        result = simulator.simulate(spec.scenario, **kw)
        done = len(result.metrics)
        if result.partial and not done:  # stopped in its first stage: nothing to write
            return RunOutcome(spec, ok=False, stopped=True, resumed_from=ckpt.resumed_from,
                              wall_time_s=time.perf_counter() - start)
        # the page finds the shared plotly.js from the final folder (the staged sibling
        # that write_run fills sits at the same depth)
        shared = Path(os.path.relpath(Path(root) / SHARED_PLOTLY, final)).as_posix()
        write_run(result, final, force=True, plotly_js=shared)
        if not result.partial:
            ckpt.discard()
        return RunOutcome(spec, ok=not result.partial, stopped=result.partial,
                          stages_done=done, resumed_from=ckpt.resumed_from,
                          wall_time_s=time.perf_counter() - start)
    except Exception as exc:  # a failed run is reported, and does not stop the others
        return RunOutcome(spec, ok=False, error=_one_line(exc),
                          wall_time_s=time.perf_counter() - start)


def pending_runs(specs, root, resume: bool, reasons: dict | None = None
                 ) -> tuple[list[Spec], list[RunOutcome]]:
    """``(to run, skipped outcomes)``: with ``resume`` a spec whose folder holds a run that
    passes :func:`cocogames.io.manifest.check_run` for the spec's scenario is skipped; every
    other is to run, and ``reasons`` (if given) gets ``spec -> why`` for each folder that held
    something not reused. Temporary folders left by interrupted writers are removed (the
    caller holds the output folder's lock)."""
    todo, skipped = [], []
    for spec in specs:
        path = spec.path(root)
        for stale in stale_siblings(path):
            shutil.rmtree(stale, ignore_errors=True)  # left by an interrupted run
        clear_checkpoint(path, keep=resume)  # a run not resumed starts at its beginning
        why = _why_not_reused(spec, path)
        if resume and why is None:
            skipped.append(RunOutcome(spec, ok=True, skipped=True))
            continue
        todo.append(spec)
        if reasons is not None and path.exists():
            reasons[spec] = why or "replaced (not resuming)"
    return todo, skipped


def work_left(specs, root) -> list[tuple[Spec, int]]:
    """What a resume in ``root`` would run: every spec whose folder does not hold a run it
    would reuse (see :func:`pending_runs`), with the stages its checkpoint has done (0: none
    usable). Reads only (manifests, checksums, checkpoint headers)."""
    return [(spec, checkpoint_stage(checkpoint_path(spec.path(root)), spec.scenario))
            for spec in specs if _why_not_reused(spec, spec.path(root)) is not None]


def _why_not_reused(spec: Spec, path: Path) -> str | None:
    """Why the run in ``path`` cannot stand for ``spec`` ("missing" if there is none), or
    None when a resume reuses it."""
    return check_run(path, spec.scenario, REQUIRED_FILES) if path.exists() else "missing"


def execute(specs, root, workers: int | None = None, ray: str | bool | None = None,
            resume: bool = False, progress: Callable[[RunOutcome], None] | None = None,
            mp_context=None, stop=None,
            checkpoint_every_s: float = CHECKPOINT_EVERY_S,
            stages: Callable[[str, int, int], None] | None = None) -> list[RunOutcome]:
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
    stop : a :class:`~cocogames.sim.signals.StopRequest` (or anything with ``requested``
        and ``cancelled``): once requested no new run starts and the running ones stop as
        :meth:`Simulator.run` stops (their stages done written, marked partial; see the
        module notes); cancelled kills them, writing nothing. Then, or on
        ``KeyboardInterrupt``, :class:`Interrupted` is raised.
    checkpoint_every_s : how often (s of wall time; 0: never) a running run writes its
        checkpoint, from which a resume continues it instead of starting it over (a run
        killed, or stopped, between two checkpoints redoes the stages since the last)
    stages : ``stages(label, done, total)``, called in this process as a running run's
        stages are done (every half second or so, and at its last stage; in this process and
        on the pool, not on Ray)
    """
    reasons: dict = {}
    todo, outcomes = pending_runs(specs, root, resume, reasons)
    for o in outcomes:
        if progress:
            progress(o)
    if not todo:
        return outcomes
    root = str(Path(root).resolve())  # workers may run in another folder

    def finished(o):
        o = replace(o, redone=reasons.get(o.spec, "")) if o.spec in reasons else o
        if progress:
            progress(o)
        return o

    try:
        if ray is not None and ray is not False:
            results = _execute_ray(todo, root, ray, workers, finished, stop,
                                   checkpoint_every_s)
        else:
            results = _execute_pool(todo, root, workers, finished, mp_context, stop,
                                    checkpoint_every_s, stages)
    except Interrupted as exc:
        raise Interrupted(outcomes + exc.outcomes, exc.cancelled, exc.remaining,
                          exc.partial) from None
    return outcomes + results


def _stopping(stop) -> bool:
    return stop is not None and stop.requested


def _worker_init(event=None, stages=None) -> None:
    """A pool worker leaves Ctrl-C (sent by the terminal to the whole process group) to the
    parent, which decides what stops and tells the worker through ``event``; SIGTERM keeps
    its default."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _WORKER_STOP["stop"] = _EventStop(event) if event is not None else None
    _WORKER_STOP["stages"] = stages


def _interrupted(out, stopped, remaining: int, killed: int = 0) -> Interrupted:
    """The :class:`Interrupted` of a stop: ``stopped`` outcomes (partial or empty runs),
    ``killed`` runs cancelled at once, ``remaining`` specs not started."""
    partial = sum(o.stages_done > 0 for o in stopped)
    return Interrupted(out, killed + len(stopped) - partial, remaining, partial)


def _execute_pool(todo, root, workers, finished, mp_context, stop, checkpoint_every_s,
                  stages=None):
    workers = workers or os.cpu_count() or 1
    out, stopped = [], []

    def collect(o):
        if o.stopped:
            stopped.append(o)
        else:
            out.append(finished(o))

    if workers == 1:  # in this process: the registrations are already here
        for i, spec in enumerate(todo):
            if _stopping(stop):
                raise _interrupted(out, stopped, len(todo) - i)
            try:
                collect(run_one(spec, root, stop=stop, checkpoint_every_s=checkpoint_every_s,
                                stages=stages))
            except KeyboardInterrupt:  # the second request: stop at once
                raise _interrupted(out, stopped, len(todo) - i - 1, killed=1) from None
        if stopped:
            raise _interrupted(out, stopped, 0)
        return out
    import multiprocessing
    data = plugins.snapshot()
    queue = list(reversed(todo))
    ctx = mp_context or multiprocessing.get_context()
    event = ctx.Event()
    heard = ctx.Queue() if stages is not None else None  # the workers' runs' stages

    def relay():
        while heard is not None:
            try:
                message = heard.get_nowait()
            except Empty:
                return
            stages(*message)

    pool = ProcessPoolExecutor(max_workers=workers, mp_context=mp_context,
                               initializer=_worker_init, initargs=(event, heard))
    running: set = set()
    killed = False
    try:
        while queue or running:
            while queue and len(running) < workers and not _stopping(stop):
                running.add(pool.submit(run_one, queue.pop(), root, data,
                                        checkpoint_every_s=checkpoint_every_s))
            if _stopping(stop):
                event.set()  # the running runs drop their stage and write the stages done
                if stop.cancelled:
                    raise KeyboardInterrupt
            if not running:  # stopped with runs left in the queue
                break
            done, running = wait_futures(running, timeout=_POLL_S,
                                         return_when=FIRST_COMPLETED)
            relay()
            for f in done:
                collect(f.result())
    except KeyboardInterrupt:
        killed = True
        _kill_workers(pool)
        pool.shutdown(wait=False, cancel_futures=True)
        raise _interrupted(out, stopped, len(queue), killed=len(running)) from None
    finally:
        if not killed:  # done, stopped, or an exception in progress(): runs in flight end
            pool.shutdown(wait=True, cancel_futures=True)
    if queue or stopped:
        raise _interrupted(out, stopped, len(queue))
    return out


def _kill_workers(pool) -> None:
    """Stop a process pool's workers now (a run cut short leaves only its temporary folder,
    which the next resume removes)."""
    for proc in list(getattr(pool, "_processes", {}).values()):
        try:
            proc.terminate()
        except Exception:  # already gone
            pass
    for proc in list(getattr(pool, "_processes", {}).values()):
        proc.join(timeout=5)


def ray_pythonpath() -> str:
    """``PYTHONPATH`` for the workers of a local Ray instance: this process's ``sys.path``
    folders and the current folder, so ``package.module:Class`` plug-ins (and the modules of
    pickled registrations) import there as here."""
    entries = []
    for p in [*sys.path, os.getcwd()]:
        if p and os.path.isdir(p) and p not in entries:
            entries.append(p)
    return os.pathsep.join(entries)


def connect_ray(address, num_cpus: int | None = None):
    """``(ray, started_here)``: Ray, connected to the cluster at ``address`` (a string), or to
    a new local instance of ``num_cpus`` CPUs (default: all cores) when ``address`` is True or
    "" (its workers import from this process's folders, :func:`ray_pythonpath`); an instance
    already initialised in this process is used as it is. Shut it down (``ray.shutdown()``)
    when ``started_here``."""
    try:
        import ray
    except ImportError as exc:
        raise PluginUnavailable("--ray needs Ray: pip install 'cocogames[ray]'") from exc
    started_here = not ray.is_initialized()
    if started_here:
        if isinstance(address, str) and address:
            ray.init(address=address, log_to_driver=False)  # the cluster's runtime_env
        else:
            ray.init(num_cpus=num_cpus or os.cpu_count(), include_dashboard=False,
                     log_to_driver=False,
                     runtime_env={"env_vars": {"PYTHONPATH": ray_pythonpath()}})
    return ray, started_here


def _run_one_on_ray(spec, root, plugin_data, checkpoint_every_s=CHECKPOINT_EVERY_S):
    """:func:`run_one` in a Ray task: a non-forcing ``ray.cancel`` (which Ray delivers as
    SIGINT to the worker's main thread) becomes the run's stop request, so the task writes
    its stages done, marked partial, instead of being torn out mid-stage."""
    from cocogames.sim.signals import sigint_requests_stop
    with sigint_requests_stop() as stop:
        return run_one(spec, root, plugin_data, stop=stop,
                       checkpoint_every_s=checkpoint_every_s)


def _execute_ray(todo, root, address, workers, finished, stop, checkpoint_every_s):
    ray, started_here = connect_ray(address, workers)
    out, stopped = [], []
    queue = list(reversed(todo))
    running: list = []
    asked: float | None = None  # when the running tasks were asked to stop

    def collect(ref):
        try:
            o = ray.get(ref)
        except ray.exceptions.TaskCancelledError:  # asked to stop: its stages done may be there
            o = RunOutcome(spec_of.pop(ref), ok=False, stopped=True)
        if o.stopped:
            stopped.append(o)
        else:
            out.append(finished(o))

    spec_of: dict = {}
    try:
        slots = max(1, int(workers or ray.cluster_resources().get("CPU", 1)))
        data = ray.put(plugins.snapshot())
        task = ray.remote(_run_one_on_ray)
        while queue or running:
            while queue and len(running) < slots and not _stopping(stop):
                spec = queue.pop()
                ref = task.remote(spec, root, data, checkpoint_every_s)
                spec_of[ref] = spec
                running.append(ref)
            if _stopping(stop):
                if stop.cancelled or (asked is not None
                                      and time.monotonic() - asked > _RAY_STOP_GRACE_S):
                    raise KeyboardInterrupt
                if asked is None:  # the running tasks drop their stage, write the stages done
                    asked = time.monotonic()
                    for ref in running:
                        _cancel(ray, ref, force=False)
            if not running:
                break
            done, running = ray.wait(running, num_returns=1, timeout=_POLL_S)
            for ref in done:
                collect(ref)
    except KeyboardInterrupt:
        for ref in running:
            _cancel(ray, ref, force=True)
        raise _interrupted(out, stopped, len(queue), killed=len(running)) from None
    finally:
        if started_here:
            ray.shutdown()
    if queue or stopped:
        raise _interrupted(out, stopped, len(queue))
    return out


def _cancel(ray, ref, force: bool) -> None:
    try:
        ray.cancel(ref, force=force)
    except Exception:  # finished meanwhile
        pass
