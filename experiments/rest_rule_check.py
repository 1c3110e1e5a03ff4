"""The settle rule's check on the paper's configurations (issue 24): n = 3, 5, 8, stationary
and moving, network and perfect information, seeds 0-19, each run twice in this one process,
with one game key at its old value and at its new one: by default ``game.rest_rule =
"absolute"`` (0.02 dB, the rule before issue 24) and ``"relative"`` (``rest_fraction`` of each
player's payoff range); with ``--key game.coverage_norm --values roi reach`` the coverage
weights over the whole ROI (the paper's) and over each player's reach. Same decisions means
the two runs' trajectories (every UAV's position and velocity at every stage) are equal bit
for bit; where they are not, the final average UE RSS and the settled flag of both are kept,
and the table gives their paired differences. docs/city.md shows the tables this writes:

    python experiments/rest_rule_check.py --out runs/rest_rule_check
    python experiments/rest_rule_check.py --key game.coverage_norm --values roi reach \
        --out runs/coverage_norm_check
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from cocogames.config import Scenario, SwarmParams
from cocogames.sim.simulator import simulate

PRESETS = ("stationary", "moving")
SIZES = (3, 5, 8)
MODES = ("network", "perfect")


def pair(preset: str, n: int, mode: str, seed: int, key: str = "game.rest_rule",
         values: tuple = ("absolute", "relative")) -> dict:
    """One configuration and seed under both values of ``key``: whether every decision was
    the same, the first stage where the trajectories part, and each value's final RSS and
    settled flag."""
    base = Scenario(preset=preset, seed=seed, swarm=SwarmParams(n_uavs=n)).replace(
        game__threads=1, information__mode=mode)
    field = key.replace(".", "__")
    runs = {v: simulate(base.replace(**{field: v})) for v in values}
    cols = ["x", "y", "vx", "vy"]
    a, b = (runs[v].trajectory[cols].to_numpy() for v in values)
    same = a.shape == b.shape and bool(np.array_equal(a, b))
    first = None
    if not same:
        t = runs[values[0]].trajectory["t"].to_numpy()
        differ = np.flatnonzero((a != b).any(axis=1))
        first = float(t[differ[0]])
    row = {"preset": preset, "n_uavs": n, "information": mode, "seed": seed, "same": same,
           "first_difference_t": first}
    for rule, res in runs.items():
        s = res.summary()
        row[f"final_rss_{rule}"] = s["final_avg_ue_rss_dbm"]
        row[f"settled_{rule}"] = bool(s["settled"])
    return row


def table(rows: list[dict], values: tuple = ("absolute", "relative")) -> str:
    """Per configuration: seeds with the same decisions, and over the others the paired
    difference (new - old value) of the final RSS and the settled counts."""
    old, new = values
    out = ["| scenario | n | information | same decisions | paired Δ final RSS (dB), "
           f"mean ± se [min, max] | settled {old} → {new} |",
           "|---|---:|---|---:|---|---|"]
    for preset in PRESETS:
        for n in SIZES:
            for mode in MODES:
                rs = [r for r in rows if (r["preset"], r["n_uavs"], r["information"])
                      == (preset, n, mode)]
                if not rs:
                    continue
                same = sum(r["same"] for r in rs)
                d = [r[f"final_rss_{new}"] - r[f"final_rss_{old}"] for r in rs]
                se = np.std(d, ddof=1) / np.sqrt(len(d)) if len(d) > 1 else 0.0
                delta = "0 (all the same)" if same == len(rs) else (
                    f"{np.mean(d):+.2f} ± {se:.2f} [{min(d):+.2f}, {max(d):+.2f}]")
                sa = sum(r[f"settled_{old}"] for r in rs)
                sr = sum(r[f"settled_{new}"] for r in rs)
                out.append(f"| {preset} | {n} | {mode} | {same}/{len(rs)} | {delta} | "
                           f"{sa} → {sr} |")
    return "\n".join(out) + "\n"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("runs/rest_rule_check"))
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--key", default="game.rest_rule", help="the game key compared")
    ap.add_argument("--values", nargs=2, default=["absolute", "relative"],
                    metavar=("OLD", "NEW"), help="its old and new values")
    ap.add_argument("--table-only", action="store_true",
                    help="rewrite table.md from the pairs.jsonl already in --out")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "pairs.jsonl"
    if args.table_only:
        rows = [json.loads(line) for line in path.read_text().splitlines() if line]
        (args.out / "table.md").write_text(table(rows, tuple(args.values)))
        print(table(rows, tuple(args.values)))
        return
    rows = []
    with path.open("w") as fh:
        for preset in PRESETS:
            for n in SIZES:
                for mode in MODES:
                    for seed in range(args.seeds):
                        row = pair(preset, n, mode, seed, args.key, tuple(args.values))
                        rows.append(row)
                        fh.write(json.dumps(row) + "\n")
                        fh.flush()
    (args.out / "table.md").write_text(table(rows, tuple(args.values)))
    print(table(rows, tuple(args.values)))


if __name__ == "__main__":
    main()
