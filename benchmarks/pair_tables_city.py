"""The pair tables of CoCo with network information in the ``city`` preset: the cache as it
was (16 384 tables, each game's tables copied out of it) against the tables read in place
(:meth:`~cocogames.game.fast.PairCache.lend`) and the cache sized to the swarm
(:func:`~cocogames.game.fast.pairs.cache_tables`), in one process: three simulators of the
same scenario stepped in turn, the whole ``Simulator.step`` the user waits for timed (wall
time, and this process's CPU time, the fairer measure on a machine shared with other jobs).
All three must fly the same trajectory (checked every stage: positions and velocities equal).

Usage: ``PYTHONPATH=src python benchmarks/pair_tables_city.py N [STAGES]`` (default 6 stages;
the first is left out of the medians). Wall times depend on the machine and its load: report
the medians and their ratios, and say what else ran.
"""

from __future__ import annotations

import statistics
import sys
import time

import numpy as np

from cocogames.config import Scenario, SwarmParams
from cocogames.game.fast import PairCache
from cocogames.sim import Simulator


def main() -> None:
    n = int(sys.argv[1])
    stages = int(sys.argv[2]) if len(sys.argv) > 2 else 6
    sc = Scenario(preset="city", swarm=SwarmParams(n_uavs=n)).replace(controller="coco",
                                                                      game__threads=1)
    lend, plan = PairCache.lend, type(Simulator(sc).controller.solver).plan_for
    variants = {  # name: (lend in place, size the cache to the swarm)
        "copied, 16384 tables": (False, False),
        "in place, 16384 tables": (True, False),
        "in place, sized": (True, True)}
    sims = {name: Simulator(sc) for name in variants}
    times = {name: [] for name in variants}
    cpu = {name: [] for name in variants}
    solver_type = type(next(iter(sims.values())).controller.solver)
    for stage in range(stages):
        for name, (in_place, sized) in variants.items():
            PairCache.lend = lend if in_place else (lambda self, *a: None)
            solver_type.plan_for = plan if sized else (lambda self, n_uavs: None)
            cache = sims[name].controller.solver.pair_cache
            hits, misses = cache.hits, cache.misses
            t, c = time.perf_counter(), time.process_time()
            sims[name].step()
            times[name].append(time.perf_counter() - t)
            cpu[name].append(time.process_time() - c)
            print(f"stage {stage + 1}, {name}: {times[name][-1]:.2f} s "
                  f"({cpu[name][-1]:.2f} s of CPU), "
                  f"{cache.hits - hits} hits, {cache.misses - misses} misses "
                  f"({cache.max_tables} tables)", flush=True)
        PairCache.lend, solver_type.plan_for = lend, plan
        first = next(iter(sims.values()))
        for sim in sims.values():
            assert np.array_equal(sim.uav_pos, first.uav_pos), "the trajectories differ"
            assert np.array_equal(sim.uav_vel, first.uav_vel), "the trajectories differ"
    base = statistics.median(times["copied, 16384 tables"][1:])
    base_cpu = statistics.median(cpu["copied, 16384 tables"][1:])
    for name, t in times.items():
        med, med_cpu = statistics.median(t[1:]), statistics.median(cpu[name][1:])
        print(f"{name}: median {med:.2f} s a stage (stages 2-{stages}), {base / med:.2f}x; "
              f"CPU {med_cpu:.2f} s, {base_cpu / med_cpu:.2f}x")


if __name__ == "__main__":
    main()
