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
stage is large enough. ``coco run --ray`` installs ``cocogames.apps.ray_swarm.RayExecutor``,
which puts ``shared`` into Ray's object store once per stage and sends the items out in
chunks. Lower layers never import Ray: an executor is handed to the controller from above.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

__all__ = ["GameExecutor", "ThreadExecutor"]


class GameExecutor(ABC):
    """Solves a stage's independent local games; see the module notes."""

    @abstractmethod
    def map(self, solve: Callable[[Any, Any], Any], shared: Any, items: Sequence) -> list:
        """``[solve(shared, x) for x in items]``, in that order."""

    def close(self) -> None:
        """Release what the executor holds (workers, connections); called once per run."""


class ThreadExecutor(GameExecutor):
    """The local games in this process: on ``threads`` threads when there are at least
    ``min_games`` of them (the compiled kernels release the GIL), else one after the other.

    An interrupt while the pool runs drops the games not yet started.
    """

    def __init__(self, threads: int = 1, min_games: int = 32):
        self.threads = max(1, int(threads))
        self.min_games = int(min_games)

    def map(self, solve, shared, items) -> list:
        items = list(items)
        if self.threads <= 1 or len(items) < self.min_games:
            return [solve(shared, x) for x in items]
        with ThreadPoolExecutor(self.threads) as pool:
            futures = [pool.submit(solve, shared, x) for x in items]
            try:
                return [f.result() for f in futures]
            except BaseException:  # an interrupt: drop the games not yet started
                pool.shutdown(wait=False, cancel_futures=True)
                raise
