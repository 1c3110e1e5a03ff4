"""The CoCo and disk experiments of the reproduction over NS-3, with the analytic numbers beside.

    python benchmarks/ns3_reproduce.py --trials 10 --workers 2 --out runs/ns3-reproduce

Plans, through :func:`cocogames.apps.reproduce.plan_runs`, CoCo and disk on the stationary and
moving presets at n = 3, 5, 8 (k = 3), seeds ``0 .. trials-1``, once per backend (``ns3`` and
``analytic``, each in its own folder under ``--out``); runs them on a process pool as
``coco reproduce`` does (resumable: finished runs are skipped), and writes ``table.md``: final
average UE RSS (mean ± std over seeds), speed over the last 5 s, the share of stationary runs
at rest (speed < 0.5 m/s over the last 5 s and RSS gain >= 4 dB), the minimum connected
fraction, and the wall time of each backend's runs.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from cocogames.apps.reproduce import Experiment, execute, load_tables, plan_runs
from cocogames.config import Scenario

EXPERIMENTS = {Experiment(c, p): [(3, 3), (5, 3), (8, 3)]
               for c in ("coco", "disk") for p in ("stationary", "moving")}
BACKENDS = ("ns3", "analytic")


def run_backend(backend: str, trials: int, workers: int, root: Path) -> tuple[object, float]:
    specs = plan_runs(trials=trials, backend=backend, experiments=EXPERIMENTS,
                      base=Scenario().replace(game__threads=1))
    start = time.perf_counter()
    done = [0]

    def progress(o):
        done[0] += 1
        state = "skipped" if o.skipped else ("ok" if o.ok else f"FAILED {o.error}")
        print(f"[{backend}] {done[0]}/{len(specs)} {o.spec.label} {state} "
              f"({o.wall_time_s:.1f} s)", flush=True)

    outcomes = execute(specs, root, workers=workers, resume=True, progress=progress)
    wall = time.perf_counter() - start
    failed = [o for o in outcomes if not o.ok]
    if failed:
        print(f"[{backend}] {len(failed)} runs failed", flush=True)
    runs, _ = load_tables(specs, root)
    return runs, wall


def cell(runs, exp: Experiment, n: int) -> dict:
    r = runs[(runs["controller"] == exp.controller) & (runs["preset"] == exp.preset)
             & (runs["n_uavs"] == n)]
    if r.empty:
        return {}
    rss = r["final_avg_ue_rss_dbm"]
    rest = (r["mean_speed_last_5s"] < 0.5) & (r["rss_gain_db"] >= 4.0)
    return {"trials": len(r), "rss": f"{rss.mean():.2f} ± {rss.std(ddof=1):.2f}",
            "speed": f"{r['mean_speed_last_5s'].mean():.2f}",
            "rest": f"{int(rest.sum())}/{len(r)}",
            "conn": f"{r['min_connected_fraction'].min():.2f} / "
                    f"{r['min_connected_fraction'].mean():.2f}"}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=10)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default="runs/ns3-reproduce")
    ap.add_argument("--backends", default=",".join(BACKENDS))
    args = ap.parse_args()
    out = Path(args.out)
    tables, walls = {}, {}
    for backend in args.backends.split(","):
        tables[backend], walls[backend] = run_backend(backend, args.trials, args.workers,
                                                      out / backend)
    lines = ["| experiment | n | " + " | ".join(
        f"{b}: final RSS (dBm) | {b}: speed last 5 s (m/s) | {b}: at rest and ≥ 4 dB "
        f"| {b}: min connected, lowest / mean" for b in tables) + " |",
        "|---|---|" + "---|---|---|---|" * len(tables)]
    for exp in EXPERIMENTS:
        for n, _ in EXPERIMENTS[exp]:
            cells = []
            for b in tables:
                c = cell(tables[b], exp, n)
                rest = c.get("rest", "") if exp.preset == "stationary" else "—"
                cells += [c.get("rss", ""), c.get("speed", ""), rest, c.get("conn", "")]
            lines.append(f"| {exp.controller} {exp.preset} | {n} | " + " | ".join(cells) + " |")
    runs_total = {b: len(t) for b, t in tables.items()}
    lines.append("")
    for b in tables:
        lines.append(f"{b}: {runs_total[b]} runs, wall {walls[b]:.0f} s "
                     f"({args.workers} workers)")
    report = "\n".join(lines) + "\n"
    print(report)
    (out / "table.md").write_text(report)


if __name__ == "__main__":
    main()
