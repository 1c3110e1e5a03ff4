"""Checkpoints: a run's whole state between two stages, so that a long run resumes where it
stopped instead of starting over.

A checkpoint is the :class:`~cocogames.sim.Simulator` itself, pickled between stages, with the
scenario it runs, the package version, the stages done and the wall time spent so far. Loaded,
it goes on exactly as the uninterrupted run would have (its random streams, the UEs, the
network backend's state, the message layer and the controller's beliefs are all in it; the
content-keyed caches arrive empty and are refilled with the same floats):
``tests/test_checkpoint.py`` compares a resumed run with an uninterrupted one in one process.

:class:`Checkpointer` writes one every ``every_s`` seconds of wall time (after the stage that
passes the mark), atomically (a temporary sibling, then a rename), so a run killed at any
moment leaves the last whole checkpoint. A checkpoint grows with the stages done (a run keeps
every stage's trajectory, links and beliefs used: at n = 4000 in the ``city`` preset Lloyd's
was 140 MB at stage 152, CoCo's 156 MB at stage 42), so the period also stretches to ten
times the last write's duration: writing never takes more than about a tenth of the run.
:func:`load_checkpoint` returns it only if it was made for the same scenario by the same
package version; otherwise it says why, and the run starts over. The network backend must
pickle (the embedded ``analytic`` one does; NS-3's simulator lives in C++ and does not): a run
on a backend that cannot is not checkpointed, and says so once.

A checkpoint is a pickle: load only checkpoints your own runs wrote (they live in the output
folder next to the run's folder, ``.<run>.checkpoint``).
"""

from __future__ import annotations

import os
import pickle
import time
from dataclasses import dataclass
from pathlib import Path

__all__ = ["CHECKPOINT_EVERY_S", "Checkpointer", "Loaded", "checkpoint_path",
           "checkpoint_stage", "clear_checkpoint", "load_checkpoint", "save_checkpoint"]

#: how often (s of wall time) a long run writes its checkpoint by default: a run shorter
#: than this never writes one
CHECKPOINT_EVERY_S = 600.0

#: the layout of a checkpoint file
_FORMAT = 2


def checkpoint_path(run_dir) -> Path:
    """Where the checkpoint of the run written to ``run_dir`` lives: its hidden sibling
    ``.<name>.checkpoint``."""
    run_dir = Path(run_dir)
    return run_dir.parent / f".{run_dir.name}.checkpoint"


def _temporary(path: Path) -> Path:
    """Where a checkpoint of ``path`` is written before it replaces ``path``."""
    return path.parent / f"{path.name}.tmp-{os.getpid()}"


def clear_checkpoint(run_dir, keep: bool = False) -> None:
    """Remove what a checkpoint write cut short (a kill) left next to ``run_dir``, and its
    checkpoint too unless ``keep``."""
    path = checkpoint_path(run_dir)
    for stale in path.parent.glob(f"{path.name}.tmp-*"):
        stale.unlink(missing_ok=True)
    if not keep:
        path.unlink(missing_ok=True)


def save_checkpoint(sim, path, wall_time_s: float = 0.0) -> Path:
    """Write ``sim`` (a :class:`~cocogames.sim.Simulator` between stages) to ``path``,
    atomically; ``wall_time_s``: the wall time the run has taken so far."""
    from cocogames.io.manifest import package_version
    if sim._observed is not None or sim._cancelled:
        raise RuntimeError("a checkpoint is taken between stages, of a run that can go on")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = _temporary(path)
    header = {"format": _FORMAT, "version": package_version(), "scenario": sim.scenario,
              "stage": sim.stage, "wall_time_s": float(wall_time_s)}
    try:
        with open(tmp, "wb") as f:  # the header first: it is read without the simulator
            pickle.dump(header, f, protocol=pickle.HIGHEST_PROTOCOL)
            pickle.dump(sim, f, protocol=pickle.HIGHEST_PROTOCOL)
            # the controller's executor on its own: a controller pickles with a one-thread
            # executor (as it travels to a worker), and a resumed run keeps its own
            pickle.dump(getattr(sim.controller, "executor", None), f,
                        protocol=pickle.HIGHEST_PROTOCOL)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


@dataclass(frozen=True)
class Loaded:
    """What :func:`load_checkpoint` found: the simulator (None if unusable) and, when it is
    None, why; ``stage``: the stages it has done."""

    simulator: object | None
    why: str = ""
    stage: int = 0


def _header(f, scenario) -> tuple[dict | None, str]:
    """The checkpoint header read from ``f`` and "" if it is one of ``scenario`` made by this
    package version, else None and why not."""
    from cocogames.io.manifest import package_version, scenario_digest
    try:
        header = pickle.load(f)
    except Exception as exc:  # truncated, or not a checkpoint
        return None, f"checkpoint unreadable ({type(exc).__name__})"
    if not isinstance(header, dict) or header.get("format") != _FORMAT:
        return None, "checkpoint of another layout"
    if header["version"] != package_version():
        return None, f"checkpoint of cocogames {header['version']}"
    if scenario_digest(header["scenario"]) != scenario_digest(scenario):
        return None, "checkpoint of another scenario"
    return header, ""


def checkpoint_stage(path, scenario) -> int:
    """The stages done by the checkpoint at ``path`` if it is one of ``scenario`` by this
    package version (only its header is read), else 0."""
    try:
        with open(path, "rb") as f:
            header, _ = _header(f, scenario)
    except OSError:
        return 0
    return int(header["stage"]) if header is not None else 0


def load_checkpoint(path, scenario) -> Loaded:
    """The simulator checkpointed at ``path`` if it runs ``scenario`` with this package
    version, else why not (no file, unreadable, another scenario or version)."""
    path = Path(path)
    if not path.is_file():
        return Loaded(None, "no checkpoint")
    with open(path, "rb") as f:
        header, why = _header(f, scenario)
        if header is None:
            return Loaded(None, why)
        try:
            sim = pickle.load(f)
            executor = pickle.load(f)
        except Exception as exc:  # truncated, or written by code whose classes have changed
            return Loaded(None, f"checkpoint unreadable ({type(exc).__name__})")
    if executor is not None:
        sim.controller.executor = executor
    from .simulator import compile_kernels
    sim.wall_before_s = float(header["wall_time_s"])
    compile_kernels(sim.scenario, type(sim.controller))  # as a new Simulator would
    return Loaded(sim, stage=int(header["stage"]))


class Checkpointer:
    """Writes a run's checkpoint to ``path`` every ``every_s`` seconds of wall time, from
    :meth:`Simulator.run` after each stage (the checkpoint's wall time adds the simulator's
    :attr:`~cocogames.sim.Simulator.wall_before_s`). ``on_skip(message)`` is told, in one
    line, what is not done: a checkpoint found at ``path`` cannot be used (it is removed and
    the run starts at stage 0), or the run cannot be checkpointed (its backend does not
    pickle). :meth:`resume` loads the checkpoint already at ``path``, if it is usable."""

    #: the period is at least this many times the last write's duration
    stretch = 10.0

    def __init__(self, path, every_s: float = CHECKPOINT_EVERY_S, on_skip=None):
        self.path = Path(path)
        self.every_s = float(every_s)
        self.on_skip = on_skip
        self.written = 0
        #: the stages done by the checkpoint :meth:`resume` loaded (0: none loaded), and why
        #: none was when a file was there but not usable
        self.resumed_from = 0
        self.why_not = ""
        self.disabled = not self.every_s > 0
        self._start = self._last = time.perf_counter()
        self._cost = 0.0  # how long the last write took, s

    def resume(self, scenario):
        """The simulator of the checkpoint at :attr:`path` if it runs ``scenario`` (see
        :func:`load_checkpoint`), else None; an unusable one is removed, why is kept in
        :attr:`why_not`, and ``on_skip`` is told."""
        if not self.path.is_file():
            return None
        loaded = load_checkpoint(self.path, scenario)
        if loaded.simulator is None:
            self.why_not = loaded.why
            self.discard()
            if self.on_skip is not None:
                self.on_skip(f"its checkpoint was not used ({loaded.why}) and is removed; "
                             "the run starts at stage 0")
            return None
        self.resumed_from = loaded.stage
        self._start = self._last = time.perf_counter()
        return loaded.simulator

    def after_stage(self, sim) -> None:
        """Called after each stage: write a checkpoint if ``every_s`` has passed since the
        last one (or the start), and the run has stages left."""
        now = time.perf_counter()
        if self.disabled or sim.done or now - self._last < max(self.every_s,
                                                               self.stretch * self._cost):
            return
        try:
            save_checkpoint(sim, self.path, sim.wall_before_s + now - self._start)
        except (pickle.PicklingError, TypeError, AttributeError) as exc:
            self.disabled = True
            if self.on_skip is not None:
                self.on_skip(f"this run cannot be checkpointed ({type(exc).__name__}: "
                             f"{str(exc).splitlines()[0] if str(exc) else ''}); it runs on "
                             "without checkpoints")
            return
        self.written += 1
        self._last = time.perf_counter()
        self._cost = self._last - now

    def discard(self) -> None:
        """Remove the checkpoint (the run is written whole)."""
        self.path.unlink(missing_ok=True)
