"""The ``scale`` preset under the two rest rules and the two coverage norms (issue 24,
docs/city.md): the average UE RSS and mean speed of every stage, seed 0, network information,
one thread per run.

    python experiments/scale_rest_check.py --uavs 1000 --duration 20 --rules relative --norms roi
    python experiments/scale_rest_check.py --uavs 256 --duration 8 --alpha-b 0 0.001
    python experiments/scale_rest_check.py --uavs 1000 --duration 60 --rules absolute --norms reach roi

Each run prints one JSON line: rule, norm, alpha_b, wall time, and the per-stage RSS and speed.
"""

from __future__ import annotations

import argparse
import json
import time

from cocogames.config.scenario import scale_scenario
from cocogames.sim.simulator import simulate


def run(n: int, duration: float, rule: str, alpha_b: float, norm: str = "reach",
        threads: int = 1) -> dict:
    """One ``scale`` run of ``n`` UAVs under ``rule`` and coverage ``norm`` with pairwise
    weight ``alpha_b``."""
    sc = scale_scenario(n, duration=duration, game__rest_rule=rule, game__alpha_b=alpha_b,
                        game__threads=threads, game__coverage_norm=norm)
    start = time.perf_counter()
    m = simulate(sc).metrics
    return {"n_uavs": n, "rule": rule, "norm": norm, "alpha_b": alpha_b,
            "wall_s": round(time.perf_counter() - start, 1),
            "rss_dbm": m["avg_ue_rss_dbm"].round(3).tolist(),
            "mean_speed": m["mean_speed"].round(2).tolist()}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--uavs", type=int, default=1000)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--rules", nargs="+", default=["relative", "absolute"])
    ap.add_argument("--alpha-b", nargs="+", type=float, default=[0.001])
    ap.add_argument("--norms", nargs="+", default=["reach"], help="game.coverage_norm values")
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args(argv)
    for rule in args.rules:
        for norm in args.norms:
            for ab in args.alpha_b:
                print(json.dumps(run(args.uavs, args.duration, rule, ab, norm, args.threads)),
                      flush=True)


if __name__ == "__main__":
    main()
