"""pytest-benchmark suite of the stage-game kernels (the same cases as `coco bench`).

Run with ``pytest benchmarks --benchmark-enable --benchmark-only`` (the project's default
options pass ``--benchmark-disable`` so that ordinary test runs skip timing; ``-enable``
overrides it). Timings are reported, never asserted: these are not tests of answers (those
are ``tests/test_fast.py``), so no case has an oracle.

The local cases time what ``coco bench`` times (:func:`cocogames.apps.bench.local_stage_times`:
the stage tables, the solver's preparation and game build, then the sweeps) for one local game
of :func:`cocogames.apps.bench.local_instance`; the swarm cases one whole ``Simulator.step`` of
the ``scale`` preset (:func:`cocogames.apps.bench.swarm_stage`).
"""

import pytest

from cocogames.apps.bench import local_instance, local_stage_times, swarm_stage


@pytest.mark.parametrize("coverage", ["fixed", "expected"])
@pytest.mark.parametrize("neighbours", [1, 2, 4, 8, 16, 32])
def test_local_stage_vs_neighbours(benchmark, coverage, neighbours):
    """One local stage, fast solver, 1000 cells, |N_i| neighbours. Oracle: none (a timing;
    the answers are tested against the reference in tests/test_fast.py)."""
    inst = local_instance(neighbours, 1000)
    local_stage_times(*inst, coverage, "fast")  # warm-up (compilation)
    benchmark(local_stage_times, *inst, coverage, "fast")


@pytest.mark.parametrize("coverage", ["fixed", "expected"])
@pytest.mark.parametrize("cells", [100, 1000, 10000])
def test_local_stage_vs_cells(benchmark, coverage, cells):
    """One local stage, fast solver, |N_i| = 8, the given number of cells. Oracle: none (a
    timing; the answers are tested against the reference in tests/test_fast.py)."""
    inst = local_instance(8, cells)
    local_stage_times(*inst, coverage, "fast")  # warm-up (compilation)
    benchmark(local_stage_times, *inst, coverage, "fast")


@pytest.mark.parametrize("coverage", ["fixed", "expected"])
def test_local_stage_reference(benchmark, coverage):
    """One local stage, reference solver, |N_i| = 4, 1000 cells. Oracle: none (a timing)."""
    inst = local_instance(4, 1000)
    benchmark.pedantic(local_stage_times, args=(*inst, coverage, "reference"), rounds=3,
                       iterations=1, warmup_rounds=1)


@pytest.mark.parametrize("coverage", ["default", "expected"])
@pytest.mark.parametrize("n", [8, 64, 256])
def test_swarm_stage(benchmark, n, coverage):
    """One whole Simulator.step of the scale preset with n UAVs. Oracle: none (a timing)."""
    swarm_stage(8, coverage)  # warm-up (compilation)
    benchmark.pedantic(swarm_stage, args=(n, coverage), rounds=3, iterations=1,
                       warmup_rounds=0)
