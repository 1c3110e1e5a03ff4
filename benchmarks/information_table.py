"""The README's reproduction tables in both information modes, from two `coco reproduce` folders.

    coco reproduce --trials 20 --out runs/repro-network --information network
    coco reproduce --trials 20 --out runs/repro-perfect --information perfect
    python benchmarks/information_table.py runs/repro-network runs/repro-perfect
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd


def _runs(root: Path) -> pd.DataFrame:
    rows = []
    for summary in sorted((root / "runs").glob("*/*/seed-*/summary.json")):
        s = pd.read_json(summary, typ="series")
        rows.append({"controller": s["controller"], "preset": s["scenario"],
                     "n": int(s["n_uavs"]), "config": summary.parent.parent.name,
                     "rss": s["final_avg_ue_rss_dbm"], "speed": s["mean_speed_last_5s"]})
    return pd.DataFrame(rows)


def main(network: str, perfect: str) -> None:
    runs = {"network": _runs(Path(network)), "perfect": _runs(Path(perfect))}
    print("| n | scenario | CoCo, network | disk, network | adaptive, network | CoCo, perfect "
          "| disk, perfect | adaptive, perfect |")
    print("|---|---|---|---|---|---|---|---|")
    for preset in ("stationary", "moving"):
        for n in (3, 5, 8):
            cells = []
            for mode in ("network", "perfect"):
                r = runs[mode]
                for c in ("coco", "disk", "adaptive"):
                    v = r[(r.controller == c) & (r.preset == preset) & (r.n == n)
                          & (r.config == f"n{n}-k3")]["rss"]
                    cells.append(f"{v.mean():.2f} ± {v.std():.2f}" if len(v) else "–")
            print(f"| {n} | {preset} | " + " | ".join(cells) + " |")
    print()
    print("| n | CoCo at rest, network | disk at rest, network | CoCo at rest, perfect | "
          "disk at rest, perfect |")
    print("|---|---|---|---|---|")
    for n in (3, 5, 8):
        cells = []
        for mode in ("network", "perfect"):
            r = runs[mode]
            for c in ("coco", "disk"):
                v = r[(r.controller == c) & (r.preset == "stationary") & (r.n == n)
                      & (r.config == f"n{n}-k3")]["speed"]
                cells.append(f"{(v < 0.5).mean():.0%} ({v.mean():.2f} m/s)" if len(v) else "–")
        print(f"| {n} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main(*sys.argv[1:3])
