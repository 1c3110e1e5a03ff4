"""Lloyd's own-cell scan in the ``city`` preset with network information: the kernel with the
cut at twice a cell's distance (:func:`cocogames.models.coverage_control.voronoi_cell_of_first`)
against the same scan without it (every point tried for every cell of the UAV's own cell, the
kernel before the cut), over every UAV's view of one stage, in one process; then the whole
``Simulator.step`` the user waits for.

Usage: ``PYTHONPATH=src python benchmarks/lloyd_city_cells.py N [STAGES]`` (default 3 stages
flown first, then 3 repeats of the scan and 3 timed stages). Both scans must give the same
cells (checked here, and against the ``[R, n]`` argmin on every 50th UAV). Wall times depend on
the machine and its load: report the medians and their ratio, and say what else ran.
"""

from __future__ import annotations

import statistics
import sys
import time

import numpy as np
from numba import njit

from cocogames.config import Scenario, SwarmParams
from cocogames.models import coverage_control as cc
from cocogames.sim import Simulator


@njit(cache=True, nogil=True)
def _scan_without_cut(cells, points):
    """The own-cell scan without the cut: each cell tries the points, nearest to point 0
    first, until one is strictly nearer (all of them for a cell of point 0's own cell)."""
    m = points.shape[0]
    x0, y0 = points[0, 0], points[0, 1]
    gap = np.empty(max(m - 1, 0))
    for j in range(1, m):
        gap[j - 1] = (points[j, 0] - x0) ** 2 + (points[j, 1] - y0) ** 2
    order = np.argsort(gap, kind="mergesort") + 1
    out = np.ones(cells.shape[0], dtype=np.bool_)
    for r in range(cells.shape[0]):
        cx, cy = cells[r, 0], cells[r, 1]
        d0 = (cx - x0) ** 2 + (cy - y0) ** 2
        for j in order:
            if (cx - points[j, 0]) ** 2 + (cy - points[j, 1]) ** 2 < d0:
                out[r] = False
                break
    return out


def main() -> None:
    n = int(sys.argv[1])
    stages = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    sc = Scenario(preset="city", swarm=SwarmParams(n_uavs=n)).replace(controller="lloyd",
                                                                      game__threads=1)
    sim = Simulator(sc)
    for _ in range(stages):
        sim.step()
    obs = sim.observe()
    cells = np.ascontiguousarray(obs.roi.cells[:, :2])
    views = [np.ascontiguousarray(np.asarray(obs.view(i).pos, float)[:, :2]) for i in range(n)]
    print(f"n = {n}, stage {sim.stage}: {len(cells)} ROI cells, median view "
          f"{np.median([len(v) for v in views]):.0f} UAVs")
    _scan_without_cut(cells, views[0])
    cc.voronoi_cell_of_first(cells, views[0])
    slow, fast = [], []
    for _ in range(3):
        t0 = time.perf_counter()
        a = [_scan_without_cut(cells, v) for v in views]
        t1 = time.perf_counter()
        b = [cc.voronoi_cell_of_first(cells, v) for v in views]
        t2 = time.perf_counter()
        slow.append(t1 - t0)
        fast.append(t2 - t1)
        assert all(np.array_equal(x, y) for x, y in zip(a, b)), "the scans differ"
    assert all(np.array_equal(cc.voronoi_assign(cells, views[i]) == 0, b[i])
               for i in range(0, n, 50)), "the scan differs from the argmin"
    s, f = statistics.median(slow), statistics.median(fast)
    print(f"own cells of all {n} UAVs: {s:.3f} s without the cut, {f:.3f} s with it "
          f"(median of 3; {s / f:.1f}x), the same cells")
    sim.apply(sim.controller.act(obs))
    whole = []
    for _ in range(3):
        t0 = time.perf_counter()
        sim.step()
        whole.append(time.perf_counter() - t0)
    print(f"whole Simulator.step: {statistics.median(whole):.2f} s (median of 3)")


if __name__ == "__main__":
    main()
