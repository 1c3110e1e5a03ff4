"""When does ``coco run --ray`` pay? One swarm's stages solved in this process (the thread
pool) and on a local Ray instance, on the ``scale`` preset.

    PYTHONPATH=src python benchmarks/ray_overhead.py [--uavs 256 1000] [--stages 3] [--cpus 2]

For each n: the whole ``Simulator.step`` and its controller part per stage, with the default
thread pool, with one thread and on Ray (medians over the stages after the first; the three
runs' stages interleaved, so that all see the same load), and the difference between Ray's
controller time and the pool's, with the pickled size of a stage's shared inputs. The runs
fly the same scenario; the pool's and Ray's trajectories are compared bit for bit.
"""

from __future__ import annotations

import argparse
import pickle
import time

import cloudpickle
import numpy as np


def stages(sim, count):
    out = []
    for _ in range(count):
        t0 = time.perf_counter()
        sim.step()
        out.append((time.perf_counter() - t0, sim.timings["controller"]))
    return np.array(out)


def shared_size(sim) -> int:
    """Bytes of one stage's ``(solve, shared)`` as RayExecutor puts it (the next stage)."""
    sizes = []

    class Probe:
        def map(self, solve, shared, items):
            sizes.append(len(cloudpickle.dumps((solve, shared), protocol=pickle.HIGHEST_PROTOCOL)))
            return [solve(shared, x) for x in items]

    ex = sim.controller.executor
    sim.controller.executor = Probe()
    sim.step()
    sim.controller.executor = ex
    return sizes[0]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--uavs", type=int, nargs="+", default=[256, 1000])
    ap.add_argument("--stages", type=int, default=3)
    ap.add_argument("--cpus", type=int, default=2)
    args = ap.parse_args()
    from cocogames.apps.ray_swarm import RayExecutor
    from cocogames.config import scale_scenario
    from cocogames.sim import Simulator

    ex = RayExecutor(None, num_cpus=args.cpus)
    try:
        print("| n | local stage (s) | local controller (s) | controller, 1 thread (s) "
              "| Ray stage (s) | Ray controller (s) | Ray - local controller (s) "
              "| shared inputs (MB) |")
        print("|---|---|---|---|---|---|---|---|")
        for n in args.uavs:
            sc = scale_scenario(n, duration=float(args.stages + 1))
            local = Simulator(sc)
            one = Simulator(sc.replace(game__threads=1))
            remote = Simulator(sc)
            ex.warm_up(remote.controller)
            remote.controller.executor = ex
            loc, one_t, ray_t = [], [], []
            for _ in range(args.stages + 1):  # interleaved, so that all see the same load
                loc.append(stages(local, 1)[0])
                one_t.append(stages(one, 1)[0])
                ray_t.append(stages(remote, 1)[0])
            loc, ray_t = np.array(loc)[1:], np.array(ray_t)[1:]
            one_c = float(np.median(np.array(one_t)[1:, 1]))
            same = local.traj == remote.traj
            size = shared_size(local)
            lm, rm = np.median(loc, axis=0), np.median(ray_t, axis=0)
            print(f"| {n} | {lm[0]:.2f} | {lm[1]:.2f} | {one_c:.2f} | {rm[0]:.2f} | {rm[1]:.2f} "
                  f"| {rm[1] - lm[1]:+.2f} | {size / 1e6:.1f} |"
                  + ("" if same else " (trajectories differ!)"), flush=True)
    finally:
        ex.close()


if __name__ == "__main__":
    main()
