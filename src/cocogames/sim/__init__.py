"""The simulation layer: the stateful :class:`Simulator` over the pure maths below it, the
per-stage metrics, and a finished run (:class:`SimulationResult`) with its files."""

from .result import SimulationResult, load_run, write_run
from .simulator import Simulator, simulate

__all__ = ["SimulationResult", "Simulator", "load_run", "simulate", "write_run"]
