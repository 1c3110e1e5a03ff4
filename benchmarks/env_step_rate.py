"""Step rate of ``coco_coverage_v0``: environment steps (stages) per second.

    python benchmarks/env_step_rate.py              # n = 5 (default scenario) and n = 64 (scale)
    python benchmarks/env_step_rate.py --uavs 5 16 64

For each swarm size: one whole episode after a warm-up episode (numba compiled), with the
expert on (the CoCo controller solves every stage, as ``infos[agent]["expert_action"]``
needs, and the agents play it) and off (``expert=False``: the agents coast, nothing is
solved), next to ``Simulator.step`` of the same scenario (the CoCo controller alone, no
environment). Wall times depend on the machine and its load; nothing passes or fails on them.
"""

from __future__ import annotations

import argparse
import time

from cocogames.config import Scenario, SwarmParams
from cocogames.env import CocoCoverageEnv
from cocogames.sim import Simulator


def scenario_for(n: int) -> Scenario:
    """The default scenario for n = 5, the ``scale`` preset otherwise."""
    return Scenario() if n == 5 else Scenario(preset="scale", swarm=SwarmParams(n_uavs=n))


def env_rate(scenario: Scenario, expert: bool) -> float:
    """Steps per second over one episode (after a warm-up episode of 3 steps)."""
    env = CocoCoverageEnv(scenario, expert=expert)
    for warm in (True, False):
        _, infos = env.reset(seed=scenario.seed)
        start, steps = time.perf_counter(), 0
        while env.agents and not (warm and steps == 3):
            actions = {a: infos[a]["expert_action"] if expert else 24 for a in env.agents}
            _, _, _, _, infos = env.step(actions)
            steps += 1
    env.close()
    return steps / (time.perf_counter() - start)


def simulator_rate(scenario: Scenario) -> float:
    """``Simulator.step`` per second (the controller deciding, no environment)."""
    Simulator(scenario.replace(duration=2.0)).run()  # warm-up
    sim = Simulator(scenario)
    start = time.perf_counter()
    sim.run()
    return scenario.n_stages / (time.perf_counter() - start)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--uavs", type=int, nargs="+", default=[5, 64])
    args = p.parse_args(argv)
    print("| n | env steps/s, expert on | env steps/s, expert off | Simulator.step/s (CoCo) |")
    print("|---|---|---|---|")
    for n in args.uavs:
        sc = scenario_for(n)
        print(f"| {n} | {env_rate(sc, True):.1f} | {env_rate(sc, False):.1f} | "
              f"{simulator_rate(sc):.1f} |", flush=True)


if __name__ == "__main__":
    main()
