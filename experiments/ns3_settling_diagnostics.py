"""Why a swarm does not settle over NS-3 (issue 15): diagnostics recorded inside the stages.

The configurations are the variants of ``experiments/ns3_settling.toml`` (whose sweep makes
the table of settling, RSS, connectivity and information: ``coco sweep
experiments/ns3_settling.toml``). This script stays a script because what it measures is not
in a run's summary: it wraps each run's controller (and, over NS-3, the backend) to record
every stage. It writes one JSON line per run (``--jsonl``; a rerun skips the runs already
there; ``experiments/ns3_parity.py`` reads them), then the tables (``--out``).

    python experiments/ns3_settling_diagnostics.py --configs fast,paper --seeds 20 \
        --jsonl runs/ns3_settling.jsonl --out runs/ns3_settling.md

Per run: the summary numbers (``settled`` and the others from the run's summary, the one
definition) and diagnostics of *why* a swarm keeps moving, recorded every stage by wrapping
the controller:

* ``churn_nbhd``: |N_i(t) xor N_i(t-1)| per UAV and stage, over the last 15 s (the game's
  neighbourhood changing under it);
* ``churn_route``, ``churn_fresh``: the same for the two sets N_i is the intersection of: the
  UAVs within k hops in i's routing table, and the UAVs i holds a fresh belief of;
* ``route_not_fresh``, ``fresh_not_route``: per UAV and stage, members of one set missing from
  the other (what each condition removes from N_i);
* ``churn_1hop``: changes of the routing view's one-hop pairs per stage (link flapping);
* ``true_connected``: the connected fraction of the expected-channel (unfaded) link graph at the
  UAVs' true positions, last 15 s (whether the formation itself is connected);
* ``grey_pairs``: UAV pairs whose expected RSS lies within one fading standard deviation of the
  sensitivity, last 15 s (links that per-packet fading makes unreliable).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from cocogames.experiments import load_sweep

#: the configurations: the variants of the sweep file beside this script
SWEEP = load_sweep(Path(__file__).with_name("ns3_settling.toml"))
CONFIGS = {v.name: v.scenario for v in SWEEP.variants}

TAIL_S = 15.0


def _sym(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (a != b).sum(axis=1)


def one(name: str, seed: int, scenario) -> dict:
    from cocogames.models.channel import rss_between_dbm
    from cocogames.models.graph import hop_counts_from_links
    from cocogames.sim.metrics import network_metrics
    from cocogames.sim.simulator import Simulator

    sc = scenario.replace(seed=seed)
    sim = Simulator(sc)
    n, k = sc.swarm.n_uavs, sc.game.hop_limit
    ch = sc.channel
    max_age = sc.information.max_age
    rec = []
    shadow = []
    if sc.backend == "ns3":  # the analytic view at the same positions, hold = OLSR's
        from cocogames.network.analytic import AnalyticBackend
        net = sim.backend
        twin = AnalyticBackend(n, ch, seed, sc.stage_period, link_hold=3 * net.hello_interval)
        step = net.step

        def shadow_step(pos, t):
            state = step(pos, t)
            other = np.asarray(twin.step(pos, t).hop_counts)
            off = ~np.eye(n, dtype=bool)
            shadow.append((np.mean(np.asarray(state.hop_counts)[off] == other[off]),
                           np.mean((np.asarray(state.hop_counts)[off] <= k) == (other[off] <= k)),
                           np.mean(np.isfinite(np.asarray(state.hop_counts)[off])),
                           np.mean(np.isfinite(other[off]))))
            return state

        net.step = shadow_step
    act = sim.controller.act

    def recording_act(obs):
        decision = act(obs)
        eye = np.eye(n, dtype=bool)
        route = (np.asarray(obs.hop_counts) <= k) & ~eye
        if obs.knowledge is not None:
            fresh = np.zeros((n, n), bool)
            for i in range(n):
                view = obs.view(i)
                fresh[i, view.ids[1:]] = view.age[1:] <= max_age + 1e-9
        else:
            fresh = ~eye
        nbhd = np.zeros((n, n), bool)
        if decision.neighbourhoods is not None:
            for i, nb in enumerate(decision.neighbourhoods):
                nbhd[i, np.asarray(nb, int)] = True
        else:
            nbhd = route
        rss = rss_between_dbm(obs.uav_pos[:, None, :], obs.uav_pos[None, :, :], ch)
        expected_links = (rss >= ch.sensitivity_dbm) & ~eye
        grey = (np.abs(rss - ch.sensitivity_dbm) <= ch.fading_std_db) & ~eye
        rec.append(dict(t=obs.t, route=route, fresh=fresh, nbhd=nbhd,
                        one=(np.asarray(obs.hop_counts) == 1),
                        true_conn=network_metrics(hop_counts_from_links(expected_links))[
                            "connected_fraction"],
                        grey=int(np.triu(grey).sum())))
        return decision

    sim.controller.act = recording_act
    start = time.perf_counter()
    res = sim.run()
    wall = time.perf_counter() - start
    s = res.summary()
    m = res.metrics
    t_end = float(m["t"].iloc[-1])
    tail = [r for r in rec if r["t"] >= t_end - TAIL_S - 1e-9]
    pairs = list(zip(tail[:-1], tail[1:]))

    def churn(key):
        return float(np.mean([_sym(a[key], b[key]).mean() for a, b in pairs])) if pairs else 0.0

    out = {
        "config": name, "seed": seed,
        "speed_last_5s": s["mean_speed_last_5s"], "rss_gain_db": s["rss_gain_db"],
        "final_rss_dbm": s["final_avg_ue_rss_dbm"],
        "settled": s["settled"],
        "min_connected": s["min_connected_fraction"],
        "mean_connected": float(m["connected_fraction"].mean()),
        "delivery_ratio": s["mean_delivery_ratio"], "info_age_s": s["mean_info_age_s"],
        "decision_agreement": s["mean_decision_agreement"],
        "churn_nbhd": churn("nbhd"), "churn_route": churn("route"),
        "churn_fresh": churn("fresh"),
        "churn_1hop": float(np.mean([(a["one"] != b["one"]).sum() / 2 for a, b in pairs]))
        if pairs else 0.0,
        "route_not_fresh": float(np.mean([(r["route"] & ~r["fresh"]).sum(1).mean()
                                          for r in tail])),
        "fresh_not_route": float(np.mean([(r["fresh"] & ~r["route"]).sum(1).mean()
                                          for r in tail])),
        "true_connected": float(np.mean([r["true_conn"] for r in tail])),
        "grey_pairs": float(np.mean([r["grey"] for r in tail])),
        "belief_error_m": s["mean_belief_error_m"],
        "hops_agree": float(np.mean([x[0] for x in shadow])) if shadow else float("nan"),
        "k_agree": float(np.mean([x[1] for x in shadow])) if shadow else float("nan"),
        "reach_ns3": float(np.mean([x[2] for x in shadow])) if shadow else float("nan"),
        "reach_analytic": float(np.mean([x[3] for x in shadow])) if shadow else float("nan"),
        "wall_s": wall,
        "speed": [float(v) for v in m["mean_speed"]],
        "connected": [float(v) for v in m["connected_fraction"]],
    }
    return out


def load(path: str) -> list[dict]:
    if not path or not os.path.exists(path):
        return []
    with open(path) as fh:
        return [json.loads(line) for line in fh if line.strip()]


def _num(v: float, digits: int) -> str:
    """``v`` to ``digits`` decimals, or a dash where it does not apply (nan: no messages
    under perfect information)."""
    return "—" if not np.isfinite(v) else f"{v:.{digits}f}"


def table(rows: list[dict], configs: list[str]) -> str:
    head = ("| configuration | seeds | settled (at rest and ≥ 4 dB) | speed last 5 s, median / max "
            "(m/s) | final RSS, mean ± std (dBm) | connected, min / mean | delivery ratio | "
            "info age (s) | decision agreement |")
    lines = [head, "|---|---|---|---|---|---|---|---|---|"]
    diag = ["", "| configuration | N_i churn | route-set churn | fresh-set churn | 1-hop flips "
            "/ stage | in route, no fresh belief | fresh belief, no route | true connected "
            "| grey-zone pairs |", "|---|---|---|---|---|---|---|---|---|"]
    for c in configs:
        r = [x for x in rows if x["config"] == c]
        if not r:
            continue
        sp = np.array([x["speed_last_5s"] for x in r])
        rss = np.array([x["final_rss_dbm"] for x in r])

        def mean(key, rr=r):
            v = np.array([x[key] for x in rr], float)
            return float(np.nanmean(v)) if np.isfinite(v).any() else float("nan")
        lines.append(
            f"| {c} | {len(r)} | {sum(x['settled'] for x in r)}/{len(r)} | "
            f"{np.median(sp):.2f} / {sp.max():.2f} | {rss.mean():.2f} ± {rss.std(ddof=1) if len(r) > 1 else 0:.2f} | "
            f"{min(x['min_connected'] for x in r):.2f} (mean of minima {mean('min_connected'):.2f}) "
            f"/ {mean('mean_connected'):.3f} | {_num(mean('delivery_ratio'), 3)} | "
            f"{mean('info_age_s'):.3f} | {mean('decision_agreement'):.3f} |")
        diag.append(f"| {c} | {mean('churn_nbhd'):.3f} | {mean('churn_route'):.3f} | "
                    f"{mean('churn_fresh'):.3f} | {mean('churn_1hop'):.3f} | "
                    f"{mean('route_not_fresh'):.3f} | {mean('fresh_not_route'):.3f} | "
                    f"{mean('true_connected'):.3f} | {mean('grey_pairs'):.2f} |")
    seeds = sorted({x["seed"] for x in rows})
    per = ["", "| seed | " + " | ".join(configs) + " |", "|---|" + "---|" * len(configs)]
    by = {(x["config"], x["seed"]): x for x in rows}
    for s in seeds:
        cells = []
        for c in configs:
            x = by.get((c, s))
            cells.append("" if x is None else
                         f"{x['speed_last_5s']:.2f} m/s, {x['final_rss_dbm']:.2f} dBm, "
                         f"min conn {x['min_connected']:.2f}")
        per.append(f"| {s} | " + " | ".join(cells) + " |")
    return "\n".join(lines + diag + per) + "\n"


def record(configs: list[str], seeds: list[int], jsonl: str, workers: int) -> None:
    """Run every (configuration, seed) not yet in ``jsonl`` on a pool of ``workers``
    processes, appending each run's record as it finishes (a failed run is reported, the
    others go on)."""
    done = {(x["config"], x["seed"]) for x in load(jsonl)}
    jobs = [(c, s) for c in configs for s in seeds if (c, s) not in done]
    os.makedirs(os.path.dirname(os.path.abspath(jsonl)), exist_ok=True)
    start = time.perf_counter()
    with ProcessPoolExecutor(workers) as pool:  # NS-3 runs repeat exactly in one process
        futures = {pool.submit(one, c, s, CONFIGS[c]): (c, s) for c, s in jobs}
        for f in as_completed(futures):
            c, s = futures[f]
            try:
                row = f.result()
            except Exception as exc:  # keep the others going
                print(f"{c} seed {s} failed: {exc!r}", flush=True)
                continue
            with open(jsonl, "a") as fh:
                fh.write(json.dumps(row) + "\n")
            print(f"{c} seed {s}: speed {row['speed_last_5s']:.2f}, rss "
                  f"{row['final_rss_dbm']:.2f}, min conn {row['min_connected']:.2f} "
                  f"({row['wall_s']:.0f} s)", flush=True)
    print(f"wall {time.perf_counter() - start:.0f} s", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--configs", default="analytic,fast,paper")
    ap.add_argument("--seeds", default="20", help="N (seeds 0..N-1) or a comma list")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--jsonl", default="runs/ns3_settling.jsonl")
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    configs = args.configs.split(",")
    seeds = (list(range(int(args.seeds))) if "," not in args.seeds
             else [int(s) for s in args.seeds.split(",")])
    record(configs, seeds, args.jsonl, args.workers)
    rows = [x for x in load(args.jsonl) if x["seed"] in seeds]
    report = table(rows, configs)
    print(report)
    if args.out:
        with open(args.out, "w") as fh:
            fh.write(report)


if __name__ == "__main__":
    main()
