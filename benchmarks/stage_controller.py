"""Per-stage controller and metrics time of the ``scale`` preset (issue 12, game layer).

Usage: ``PYTHONPATH=src python benchmarks/stage_controller.py N [N ...] [--stages S]
[--threads T] [--horizon H]``. Runs one warm-up stage, then S timed stages of
``Simulator.step`` and prints the median controller time, metrics time and whole stage.
The machine the numbers come from is shared: report medians, say so.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

from cocogames.config.scenario import Scenario
from cocogames.config.sections import SwarmParams
from cocogames.sim.simulator import Simulator


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("n", type=int, nargs="+")
    ap.add_argument("--stages", type=int, default=3)
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--horizon", default=None)
    ap.add_argument("--coverage", default=None)
    ap.add_argument("--no-preflight", action="store_true",
                    help="skip the simulator's memory preflight (its estimate predates the "
                         "horizon)")
    a = ap.parse_args()
    if a.no_preflight:
        import cocogames.sim.simulator as simulator
        simulator.check_fits = lambda scenario: None
    for n in a.n:
        sc = Scenario(preset="scale", swarm=SwarmParams(n_uavs=n))
        game = dataclasses.replace(sc.game, threads=a.threads)
        if a.horizon is not None:
            h = a.horizon if a.horizon in ("auto", "none") else float(a.horizon)
            game = dataclasses.replace(game, horizon=h)
        if a.coverage is not None:
            game = dataclasses.replace(game, coverage=a.coverage)
        sim = Simulator(dataclasses.replace(sc, game=game))
        sim.step()
        ctl, met, whole = [], [], []
        for _ in range(a.stages):
            t = time.perf_counter()
            sim.step()
            whole.append(time.perf_counter() - t)
            ctl.append(sim.timings["controller"])
            met.append(sim.timings["metrics"])
        print(f"n={n} cells={sim.rois[-1].n_cells} controller={statistics.median(ctl):.3f}s "
              f"metrics={statistics.median(met):.3f}s stage={statistics.median(whole):.3f}s "
              f"(median of {a.stages}, threads={a.threads})", flush=True)


if __name__ == "__main__":
    main()
