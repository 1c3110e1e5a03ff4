"""The coverage horizon's effect (issue 12): the paper's configurations (n = 3, 5, 8 UAVs,
presets stationary and moving, network information, seeds 0..N-1), each run with
``[game] horizon`` "auto" and "none" (the exact paper game).

Per configuration: the mean final average UE RSS under each, their mean difference and its
standard error (the requirement: within 0.05 dB), the largest difference of one run, and how
many runs are bit-identical (every metric but the wall times equal). ``--horizon 450`` tests
a distance in metres instead of "auto". ``--scale N`` adds the ``scale`` preset with N UAVs for ``--scale-stages``
stages (few seeds: a large swarm is slow without the horizon).

    PYTHONPATH=src python benchmarks/horizon_effect.py --seeds 20
    PYTHONPATH=src python benchmarks/horizon_effect.py --seeds 3 --scale 256 --no-paper
"""

from __future__ import annotations

import argparse
import hashlib
import time

import pandas as pd

from cocogames import Scenario, simulate
from cocogames.config.sections import SwarmParams

TIMES = ("stage_time_s", "coverage_time_s", "mean_field_time_s")


def one(preset, n, seed, horizon, stages=None):
    sc = Scenario(preset=preset, seed=seed, swarm=SwarmParams(n_uavs=n)).replace(
        game__horizon=horizon)
    if stages is not None:
        sc = sc.replace(duration=(stages - 1) * sc.stage_period)
    t0 = time.perf_counter()
    res = simulate(sc)
    m = res.metrics.drop(columns=[c for c in TIMES if c in res.metrics])
    digest = hashlib.sha256(pd.util.hash_pandas_object(m, index=True).values.tobytes())
    return {"preset": preset, "n": n, "seed": seed, "horizon": str(horizon),
            "final_rss_dbm": float(res.metrics["avg_ue_rss_dbm"].iloc[-1]),
            "digest": digest.hexdigest(), "wall_s": time.perf_counter() - t0}


def table(rows):
    df = pd.DataFrame(rows)
    a = df[df.horizon != "none"].set_index(["preset", "n", "seed"])
    b = df[df.horizon == "none"].set_index(["preset", "n", "seed"])
    j = a.add_suffix("_auto").join(b.add_suffix("_none"), how="inner")
    j["diff_db"] = j.final_rss_dbm_auto - j.final_rss_dbm_none
    j["abs_diff_db"] = j.diff_db.abs()
    j["identical"] = j.digest_auto == j.digest_none
    g = j.groupby(level=["preset", "n"])
    return pd.DataFrame({
        "runs": g.size(),
        "rss_h_dbm": g.final_rss_dbm_auto.mean(), "rss_none_dbm": g.final_rss_dbm_none.mean(),
        "mean_diff_db": g.diff_db.mean(), "se_diff_db": g.diff_db.std() / g.size() ** 0.5,
        "max_abs_diff_db": g.abs_diff_db.max(),
        "bit_identical": g.identical.sum(),
        "wall_h_s": g.wall_s_auto.mean(), "wall_none_s": g.wall_s_none.mean()})


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--scale", type=int, nargs="*", default=[])
    ap.add_argument("--scale-seeds", type=int, default=2)
    ap.add_argument("--scale-stages", type=int, default=10)
    ap.add_argument("--no-paper", action="store_true")
    ap.add_argument("--horizon", default="auto", help='the horizon compared with "none" '
                    '("auto" or metres)')
    ap.add_argument("--csv", default=None, help="also write every run's row here")
    args = ap.parse_args()
    h_test = args.horizon if args.horizon == "auto" else float(args.horizon)
    rows = []
    if not args.no_paper:
        for preset in ("stationary", "moving"):
            for n in (3, 5, 8):
                for seed in range(args.seeds):
                    for h in (h_test, "none"):
                        rows.append(one(preset, n, seed, h))
        if args.csv:
            pd.DataFrame(rows).to_csv(args.csv, index=False)
        print(f"horizon {args.horizon} against none:")
        print(table(rows).to_string(float_format=lambda x: f"{x:.4f}"), flush=True)
    srows = []
    for n in args.scale:
        for seed in range(args.scale_seeds):
            for h in (h_test, "none"):
                srows.append(one("scale", n, seed, h, args.scale_stages))
    if srows:
        print(f"scale preset, {args.scale_stages} stages:")
        print(table(srows).to_string(float_format=lambda x: f"{x:.4f}"), flush=True)


if __name__ == "__main__":
    main()
