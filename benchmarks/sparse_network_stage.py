"""Where a stage's time goes outside the controller, on the ``scale`` preset: the network
backend's step, the message layer, the metrics (without ``mean_payoff``, which evaluates every
UAV over the whole ROI and is timed by ``coco bench``) and the trajectory recording, with the
UAVs held still (a controller that costs nothing). Median over the stages after the first.

    python benchmarks/sparse_network_stage.py 1000 4000 10000   [--stages 5] [--payoff]

Also times the scenario's start (initial placement, UEs) and the first ROI.
"""
import argparse
import time

import numpy as np

from cocogames.config.scenario import scale_scenario
from cocogames.controllers import Controller, Decision
from cocogames.models.roi import Roi
from cocogames.sim import Simulator
from cocogames.sim import simulator as S


class Still(Controller):
    name = "still"

    def act(self, obs):
        return Decision.velocities(np.zeros((obs.n_uavs, 2)), obs)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("n", type=int, nargs="+")
    ap.add_argument("--stages", type=int, default=5)
    ap.add_argument("--payoff", action="store_true", help="keep the mean_payoff metric")
    args = ap.parse_args()
    if not args.payoff:
        S.payoff_at_positions = lambda pos, *a, **k: np.zeros(len(pos))
        S.check_fits = lambda sc: None  # its estimate counts the payoff metric's [n, R] table
    print("n  start_s  roi_s  network_s  messages_s  metrics_s  recording_s  sum_s")
    for n in args.n:
        sc = scale_scenario(n, duration=float(args.stages - 1))
        t0 = time.perf_counter()
        sim = Simulator(sc, controller=Still())
        t_start = time.perf_counter() - t0
        t0 = time.perf_counter()
        r = sc.roi
        Roi.from_ue_positions(sim.ues.pos[:, :2], r.cell_size, r.level, r.sigma_min)
        t_roi = time.perf_counter() - t0
        rows = []
        while not sim.done:
            sim.step()
            rows.append(sim.timings)
        keys = ("roi", "network", "messages", "metrics", "recording")
        med = {k: float(np.median([row[k] for row in rows[1:]])) for k in keys}
        part = med["network"] + med["messages"] + med["metrics"] + med["recording"]
        print(f"{n}  {t_start:.2f}  {t_roi:.2f}  " + "  ".join(f"{med[k]:.3f}" for k in keys[1:])
              + f"  {part:.3f}", flush=True)


if __name__ == "__main__":
    main()
