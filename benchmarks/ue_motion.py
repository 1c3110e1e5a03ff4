"""UE motion at scale: ``goal_walk`` with ORCA (pyrvo) for many UEs, per stage.

    PYTHONPATH=src python benchmarks/ue_motion.py [--ues 1000 10000] [--stages 3]

The UEs of the ``scale`` preset's layout for that many (its spread), walking (``goal_walk``,
ORCA on, after the hold). For each stage of 1 s (10 steps of dt = 0.1 s): the whole
``advance``, and inside it the three parts per step, timed separately on a copy: setting the
preferred velocities (one pyrvo call per UE), ORCA's ``do_step``, reading the positions back
(one call per UE). Medians over the stages.
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--ues", type=int, nargs="+", default=[1000, 10000])
    ap.add_argument("--stages", type=int, default=3)
    args = ap.parse_args()
    from cocogames.config import scale_scenario
    from cocogames.world.ues import GoalWalk

    print("| UEs | advance per stage (s) | set preferred velocities | ORCA do_step "
          "| read positions | without ORCA (s) |")
    print("|---|---|---|---|---|---|")
    for m in args.ues:
        sc = scale_scenario(m).replace(ues__motion="goal_walk", ues__hold=0.0)
        walk = GoalWalk(sc)
        t_adv = []
        for s in range(args.stages):
            t0 = time.perf_counter()
            walk.advance(float(s), 1.0)
            t_adv.append(time.perf_counter() - t0)
        # the parts, on the same simulator, one stage's worth of steps
        sim, parts = walk._sim, np.zeros(3)
        steps = round(1.0 / sc.dt)
        for _ in range(steps):
            t0 = time.perf_counter()
            pref = walk._preferred_velocity(sc.dt)
            for i, (vx, vy) in enumerate(pref):
                sim.set_agent_pref_velocity(i, (float(vx), float(vy)))
            t1 = time.perf_counter()
            sim.do_step()
            t2 = time.perf_counter()
            for i in range(m):
                p = sim.get_agent_position(i)
                walk.pos[i, 0], walk.pos[i, 1] = p.x, p.y
            t3 = time.perf_counter()
            parts += (t1 - t0, t2 - t1, t3 - t2)
        plain = GoalWalk(sc.replace(ues__avoidance="none"))
        t0 = time.perf_counter()
        plain.advance(0.0, 1.0)
        t_plain = time.perf_counter() - t0
        print(f"| {m} | {np.median(t_adv):.3f} | {parts[0]:.3f} | {parts[1]:.3f} "
              f"| {parts[2]:.3f} | {t_plain:.4f} |", flush=True)


if __name__ == "__main__":
    main()
