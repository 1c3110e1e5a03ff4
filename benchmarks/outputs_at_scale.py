"""How long each output of ``coco run`` takes to write, and how big it is, for a large swarm,
from a synthetic run (``cocogames.testing.synthetic_run``: no simulation; the scale preset's
layout, UAVs drifting off the 50 m grid, about 3 routing links per UAV per stage).

    PYTHONPATH=src python benchmarks/outputs_at_scale.py [--uavs 10000] [--stages 21]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--uavs", type=int, default=10000)
    ap.add_argument("--stages", type=int, default=21)
    args = ap.parse_args()
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cocogames.io.files import save_figure, write_parquet
    from cocogames.io.plots import plot_network, plot_rss, plot_trajectory
    from cocogames.io.report import write_report
    from cocogames.testing import synthetic_run

    t0 = time.perf_counter()
    res = synthetic_run(args.uavs, args.stages)
    print(f"synthetic result of {args.uavs} UAVs x {args.stages} stages: "
          f"{time.perf_counter() - t0:.1f} s, ROI {res.rois[-1].n_cells} cells, "
          f"{len(res.links)} link rows")
    print("| output | seconds | size (MB) |\n|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)

        def timed(name, write):
            t = time.perf_counter()
            write(out / name)
            dt = time.perf_counter() - t
            size = (out / name).stat().st_size / 1e6 if (out / name).exists() else float("nan")
            print(f"| {name} | {dt:.2f} | {size:.2f} |", flush=True)

        timed("trajectory.parquet", lambda p: write_parquet(p, res.trajectory))
        timed("links.parquet", lambda p: write_parquet(p, res.links))
        for name, draw in (("trajectory.png", plot_trajectory), ("rss.png", plot_rss),
                           ("network.png", plot_network)):
            def save(p, draw=draw):
                fig = draw(res)
                try:
                    save_figure(p, fig)
                finally:
                    plt.close(fig)
            timed(name, save)
        t = time.perf_counter()
        summary = res.summary()
        print(f"| summary() | {time.perf_counter() - t:.2f} | |")
        timed("report.html", lambda p: write_report(p.parent, res, summary))


if __name__ == "__main__":
    main()
