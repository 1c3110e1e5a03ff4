"""The ``scale`` preset under the two rest rules and the two coverage norms (issue 24,
docs/city.md): the average UE RSS and mean speed of every stage, seed 0, network information,
one thread per run, the ``scale`` preset's other defaults.

    python experiments/scale_rest_check.py --uavs 1000 --duration 20 --rules relative --norms roi
    python experiments/scale_rest_check.py --uavs 256 --duration 8 --alpha-b 0 0.001
    python experiments/scale_rest_check.py --uavs 1000 --duration 60 --rules absolute --norms reach roi
    python experiments/scale_rest_check.py --uavs 1000 --duration 30 --rules relative --pairwise mean

``--pairwise`` defaults to the paper's sum (``game.pairwise_norm``; the preset's own default
is "mean"); ``--set seed=1`` runs another seed. Each run prints one JSON line: rule, norm,
pairwise norm, alpha_b, wall time, and per stage the average UE RSS, the ROI coverage (the
game's objective: the ROI-weighted expected RSS of the best UAV at each cell, dBm) and the
mean speed; while a run runs, a line per stage on stderr says how far it is.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from cocogames.config.scenario import scale_scenario
from cocogames.models.channel import ue_rss_between_dbm
from cocogames.sim.simulator import simulate


def roi_coverage_dbm(result) -> list[float]:
    """Per stage, sum over the stage's ROI cells of p(r) max_j E[RSS_j(r)] (dBm): the
    coverage the game maximises, at the positions the swarm stands at."""
    sc = result.scenario
    traj = result.trajectory
    traj = traj[traj["kind"] == "uav"]  # the UEs' rows are receivers, not transmitters
    out = []
    for roi, (_, stage) in zip(result.rois, traj.groupby("t", sort=True), strict=False):
        cells = roi.cells_3d(sc.ues.height)
        pos = stage[["x", "y", "z"]].to_numpy()
        best = np.full(len(cells), -np.inf)
        for k in range(0, len(pos), 64):  # 64 UAVs at a time: bounded memory at n = 10 000
            rss = ue_rss_between_dbm(pos[k:k + 64, None, :], cells[None, :, :], sc.channel)
            np.maximum(best, rss.max(axis=0), out=best)
        out.append(round(float(best @ roi.weights), 4))
    return out


def run(n: int, duration: float, rule: str, alpha_b: float, norm: str = "reach",
        threads: int = 1, changes: dict | None = None, pairwise: str = "sum") -> dict:
    """One ``scale`` run of ``n`` UAVs under ``rule``, coverage ``norm`` and ``pairwise``
    norm with pairwise weight ``alpha_b`` and any other ``changes`` (``section__key``:
    value)."""
    sc = scale_scenario(n, duration=duration, game__rest_rule=rule, game__alpha_b=alpha_b,
                        game__threads=threads, game__coverage_norm=norm,
                        game__pairwise_norm=pairwise, **(changes or {}))
    start = time.perf_counter()
    label = f"n = {n}, {rule} rule, {norm} norm, {pairwise} pairwise, alpha_b = {alpha_b}"

    def progress(done, total, row):  # a run of n = 1000 takes minutes: say how far it is
        print(f"{label}: stage {done} of {total}, average UE RSS "
              f"{row['avg_ue_rss_dbm']:.2f} dBm, mean speed {row['mean_speed']:.2f} m/s, "
              f"{time.perf_counter() - start:.0f} s", file=sys.stderr, flush=True)

    res = simulate(sc, progress=progress)
    m = res.metrics
    return {"n_uavs": n, "rule": rule, "norm": norm, "pairwise": pairwise, "alpha_b": alpha_b,
            **(changes or {}),
            "wall_s": round(time.perf_counter() - start, 1),
            "roi_coverage_dbm": roi_coverage_dbm(res),
            "rss_dbm": m["avg_ue_rss_dbm"].round(3).tolist(),
            "mean_speed": m["mean_speed"].round(2).tolist()}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--uavs", type=int, default=1000)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--rules", nargs="+", default=["relative", "absolute"])
    ap.add_argument("--alpha-b", nargs="+", type=float, default=[0.001])
    ap.add_argument("--norms", nargs="+", default=["reach"], help="game.coverage_norm values")
    ap.add_argument("--pairwise", nargs="+", default=["sum"],
                    help="game.pairwise_norm values (sum: the paper's; the scale preset's "
                         "default is mean)")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                    help="other scenario keys, e.g. swarm.spacing=35")
    args = ap.parse_args(argv)
    changes = {k.replace(".", "__"): json.loads(v)
               for k, v in (item.split("=", 1) for item in args.set)}
    for rule in args.rules:
        for norm in args.norms:
            for ab in args.alpha_b:
                for pw in args.pairwise:
                    print(json.dumps(run(args.uavs, args.duration, rule, ab, norm,
                                         args.threads, changes, pw)), flush=True)


if __name__ == "__main__":
    main()
