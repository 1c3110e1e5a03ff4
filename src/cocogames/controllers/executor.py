"""Where a stage's local games are solved: the :class:`GameExecutor` interface.

A controller that plays one local game per UAV (:class:`~cocogames.controllers.coco.
CocoController` and the ``disk`` baseline) maps its game solves through an executor::

    solved = executor.map(solve, shared, items)    # == [solve(shared, x) for x in items]

``solve`` is a plain function of the stage's shared inputs (the stage tables, the
observation, the controller's settings) and one item (a UAV's index or its game's members);
``shared`` is what every game of the stage reads, handed over once per stage. The games are
independent, so an executor may solve them in any order and anywhere; it returns the answers
in the order of ``items``, and they do not depend on where they were computed.

:class:`ThreadExecutor` (the default) solves them in this process, on a thread pool when the
stage is large enough. :class:`ProcessExecutor` (``[game] executor = "processes"``, issue 25)
solves them in worker processes, which the GIL does not hold back: each stage's ``(solve,
shared)`` is pickled once into a shared-memory block, every worker unpickles it once per
stage, and the items go out in chunks. ``coco run --ray`` installs ``cocogames.apps.ray_swarm.RayExecutor``,
which puts ``shared`` into Ray's object store once per stage and sends the items out in
chunks. Lower layers never import Ray: an executor is handed to the controller from above.

**Stopping and progress.** A stage of a large swarm can take minutes, so whoever runs the
simulation (``Simulator.run(stop=..., games=...)``) may set two attributes for the run:
:attr:`GameExecutor.stop`, anything whose ``requested`` turns true when the run should end,
which the executor polls between games (:meth:`GameExecutor.check_stop`) and then raises
:class:`StageCancelled`, dropping the games not yet solved; and :attr:`GameExecutor.on_games`,
called as ``on_games(done, total)`` in the calling thread as the games are solved. An
executor of your own that ignores both still works: its stages are then stopped only between
stages, and show no progress inside one.
"""

from __future__ import annotations

import os
import threading
import weakref
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from typing import Any

__all__ = ["GameExecutor", "ThreadExecutor", "ProcessExecutor", "StageCancelled",
           "make_executor"]

#: how often (s) a pooled stage looks at the stop request and reports the games done
POLL_S = 0.1


class StageCancelled(BaseException):
    """Raised by an executor that saw the stop request between a stage's games: the stage in
    progress is dropped, and the simulator keeps the stages before it.

    A ``BaseException``, like ``KeyboardInterrupt``: a controller's ``except Exception``
    must not take a stop for a failed game.
    """


class GameExecutor(ABC):
    """Solves a stage's independent local games; see the module notes."""

    #: set from above for a run: anything with a ``requested`` attribute (a
    #: ``cocogames.sim.signals.StopRequest``); once it is true, :meth:`check_stop` raises
    #: :class:`StageCancelled`. None: never stop inside a stage.
    stop: Any = None
    #: set from above for a run: ``on_games(done, total)``, called in the thread that called
    #: :meth:`map` as a stage's games are solved. None: no progress inside a stage.
    on_games: Callable[[int, int], None] | None = None

    @abstractmethod
    def map(self, solve: Callable[[Any, Any], Any], shared: Any, items: Sequence) -> list:
        """``[solve(shared, x) for x in items]``, in that order."""

    def close(self) -> None:
        """Release what the executor holds (workers, connections); called once per run."""

    def __getstate__(self):
        # the run's hooks (a stop request, a progress callback) belong to the run in progress,
        # not to the executor: a copy (a checkpoint, a worker's) travels without them
        state = dict(self.__dict__)
        state.pop("stop", None)
        state.pop("on_games", None)
        return state

    def stopping(self) -> bool:
        """Whether the stop request has been made."""
        stop = self.stop
        return stop is not None and bool(stop.requested)

    def check_stop(self) -> None:
        """Raise :class:`StageCancelled` if the stop request has been made."""
        if self.stopping():
            raise StageCancelled

    def in_turn(self, solve, shared, items) -> list:
        """The games one after the other in this thread, with the stop check and the progress
        report between them (what an executor does below its pool's size)."""
        out = []
        for x in items:
            self.check_stop()
            out.append(solve(shared, x))
            self.report(len(out), len(items))
        return out

    def report(self, done: int, total: int) -> None:
        """Tell :attr:`on_games` that ``done`` of the stage's ``total`` games are solved."""
        if self.on_games is not None:
            self.on_games(done, total)


class ThreadExecutor(GameExecutor):
    """The local games in this process: on ``threads`` threads when there are at least
    ``min_games`` of them (the compiled kernels release the GIL), else one after the other.

    The stop request is polled before every game (on the pool, by each thread before it takes
    the next game, and by the calling thread every :data:`POLL_S` s): once it is made no game
    starts, the ones running finish (one per thread, a fraction of the stage) and
    :class:`StageCancelled` is raised. A ``KeyboardInterrupt`` drops the games not yet started
    and does not wait for the running ones.
    """

    def __init__(self, threads: int = 1, min_games: int = 32):
        self.threads = max(1, int(threads))
        self.min_games = int(min_games)

    def map(self, solve, shared, items) -> list:
        items = list(items)
        if self.threads <= 1 or len(items) < self.min_games:
            return self.in_turn(solve, shared, items)
        return self._pooled(solve, shared, items)

    def _pooled(self, solve, shared, items) -> list:
        """The games on ``threads`` threads that take the next game from a shared counter (no
        future per game: a stage of 10 000 games costs as little to watch as one of 40)."""
        n = len(items)
        out: list = [None] * n
        lock = threading.Lock()
        finished = threading.Event()
        state = {"next": 0, "done": 0, "error": None, "halt": False}

        def work():
            while True:
                with lock:
                    i = state["next"]
                    if state["halt"] or i >= n:
                        return
                    state["next"] = i + 1
                if self.stopping():  # the calling thread raises StageCancelled
                    with lock:
                        state["halt"] = True
                    finished.set()
                    return
                try:
                    out[i] = solve(shared, items[i])
                except BaseException as exc:  # re-raised in the calling thread
                    with lock:
                        state["halt"] = True
                        state["error"] = state["error"] or exc
                    finished.set()
                    return
                with lock:
                    state["done"] += 1
                    if state["done"] == n:
                        finished.set()

        workers = [threading.Thread(target=work, daemon=True, name=f"coco-game-{k}")
                   for k in range(min(self.threads, n))]
        for w in workers:
            w.start()
        join = True
        try:
            reported = 0
            while not finished.wait(POLL_S):
                self.check_stop()
                done = state["done"]
                if done != reported:
                    self.report(done, n)
                    reported = done
            self.check_stop()
            if state["error"] is not None:
                raise state["error"]
        except KeyboardInterrupt:  # stop at once: the running games end with the process
            join = False
            raise
        finally:
            with lock:
                state["halt"] = True
            if join:
                for w in workers:
                    w.join()
        self.report(n, n)
        return out


#: a worker's stage inputs: ``(stage key, (solve, shared))``, unpickled once per stage
_WORKER_STAGE: dict = {}


def _solve_chunk(key, shm_name: str, size: int, chunk: list) -> list:
    """In a worker: ``[solve(shared, x) for x in chunk]``, with ``(solve, shared)`` read from
    the shared-memory block ``shm_name`` the first time this worker sees stage ``key``."""
    if _WORKER_STAGE.get("key") != key:
        from multiprocessing import shared_memory

        import cloudpickle

        _WORKER_STAGE.clear()  # the last stage's inputs go before this one's are read
        block = shared_memory.SharedMemory(name=shm_name)
        try:
            value = cloudpickle.loads(block.buf[:size])
        finally:
            block.close()
        _WORKER_STAGE.update(key=key, value=value)
    solve, shared = _WORKER_STAGE["value"]
    return [solve(shared, x) for x in chunk]


def _shutdown(pool) -> None:
    pool.shutdown(wait=True, cancel_futures=True)


class ProcessExecutor(GameExecutor):
    """The local games in ``processes`` worker processes when there are at least
    ``min_games`` of them, else one after the other in this process (as
    :class:`ThreadExecutor` with one thread).

    The pool starts at the first pooled stage and lasts until :meth:`close` (or the
    executor's collection). Per stage, ``(solve, shared)`` is pickled (cloudpickle: ``solve``
    may be a local function) into one shared-memory block, which each worker reads and
    unpickles once; the items go out in about ``chunks`` chunks per worker, in order, and the
    answers come back in the order of ``items``, the same objects as a serial map's. The
    stop request is polled every :data:`POLL_S` s: once it is made, the chunks not started are
    cancelled and :class:`StageCancelled` is raised (the running chunks finish in their
    workers, unread). ``mp_context``: a :mod:`multiprocessing` context (default the
    platform's, fork on Linux).
    """

    def __init__(self, processes: int = 2, min_games: int = 32, chunks: int = 4,
                 mp_context=None):
        self.processes = max(1, int(processes))
        self.min_games = int(min_games)
        self.chunks = max(1, int(chunks))
        self.mp_context = mp_context
        self._pool = None
        self._stage = 0

    def __getstate__(self):  # a pool does not travel: a copy starts its own when it needs one
        state = super().__getstate__()
        state["_pool"] = None
        state.pop("_finalizer", None)
        return state

    def _ensure_pool(self):
        if self._pool is None:
            from concurrent.futures import ProcessPoolExecutor

            self._pool = ProcessPoolExecutor(max_workers=self.processes,
                                             mp_context=self.mp_context)
            self._finalizer = weakref.finalize(self, _shutdown, self._pool)
        return self._pool

    def close(self) -> None:
        if self._pool is not None:
            self._finalizer()
            self._pool = None

    def map(self, solve, shared, items) -> list:
        items = list(items)
        if self.processes <= 1 or len(items) < self.min_games:
            return self.in_turn(solve, shared, items)
        return self._pooled(solve, shared, items)

    def _pooled(self, solve, shared, items) -> list:
        from concurrent.futures import FIRST_COMPLETED, wait
        from multiprocessing import shared_memory

        import cloudpickle

        self.check_stop()
        pool = self._ensure_pool()
        n = len(items)
        self._stage += 1
        key = (os.getpid(), id(self), self._stage)
        payload = cloudpickle.dumps((solve, shared))
        block = shared_memory.SharedMemory(create=True, size=max(len(payload), 1))
        futures: dict = {}
        try:
            block.buf[:len(payload)] = payload
            k = min(n, self.processes * self.chunks)
            bounds = [n * j // k for j in range(k + 1)]
            for j in range(k):
                fut = pool.submit(_solve_chunk, key, block.name, len(payload),
                                  items[bounds[j]:bounds[j + 1]])
                futures[fut] = j
            parts: list = [None] * k
            pending = set(futures)
            done = 0
            while pending:
                finished, pending = wait(pending, timeout=POLL_S, return_when=FIRST_COMPLETED)
                for fut in finished:
                    j = futures[fut]
                    parts[j] = fut.result()  # a worker's exception is raised here
                    done += len(parts[j])
                if finished:
                    self.report(done, n)
                self.check_stop()
        except BaseException:
            for fut in futures:
                fut.cancel()
            raise
        finally:
            block.close()
            block.unlink()
        return [r for part in parts for r in part]


#: the choices of ``[game] executor``
EXECUTORS = ("threads", "processes")


def make_executor(kind: str, workers: int, min_games: int) -> GameExecutor:
    """The executor of ``[game] executor``: "threads" (:class:`ThreadExecutor`, the default)
    or "processes" (:class:`ProcessExecutor`), with ``workers`` threads or processes."""
    if kind == "processes":
        return ProcessExecutor(workers, min_games)
    return ThreadExecutor(workers, min_games)
