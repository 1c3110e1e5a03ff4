"""How much coverage does staying connected cost at best? (issue 23)

For each run of the connectivity sweep's stationary configurations (``coco sweep
experiments/connectivity.toml``, its variants ``plain`` and ``lmst``), this takes the UEs'
positions (static in the stationary preset) and asks a centralised optimiser for the best
average UE RSS (the metric ``avg_ue_rss_dbm``: each UE's best expected RSS over the UAVs) of a
formation at the swarm's altitude whose *physical* graph (pairs within
``physical_range_m`` at 0 dB, the connectivity metric's graph) is one component. Time, speed
limits and the game play no part: it is a bound on what any connected formation can reach,
not a controller.

The optimiser: for a start, fix the tree of the start's minimum spanning tree, maximise the
average RSS with every tree edge no longer than the range (SLSQP, smooth constraints), take the
solution's own minimum spanning tree and repeat until the tree stays (at most 10 times); the
result counts only if its physical graph is one component. Starts: the final formations of
the plain and the LMST runs of the same seed (each pulled together toward its centre until
connected, where it is not), the UEs' positions pulled together likewise, and 20 random ones
(seeded). The best found is a *lower* bound on the true connected optimum (a local optimiser
can miss the best tree); the unconstrained optimum (a UAV over every UE, n UAVs for n UEs)
is exact.

    python experiments/connected_bound.py runs/connectivity --out docs/connectivity_bound.md
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.optimize import minimize
from scipy.sparse.csgraph import connected_components, minimum_spanning_tree

from cocogames.config import Scenario
from cocogames.models.links import physical_range_m
from cocogames.sim.metrics import avg_ue_rss_dbm, best_expected_rss_dbm


def _final(run: Path):
    """(UAV positions, UE positions) at the run's last stage, ``[n, 3]`` and ``[m, 3]`` m."""
    traj = pd.read_parquet(run / "trajectory.parquet")
    last = traj[traj["t"] == traj["t"].max()]
    xyz = ["x", "y", "z"]
    return (last[last["kind"] == "uav"].sort_values("id")[xyz].to_numpy(),
            last[last["kind"] == "ue"].sort_values("id")[xyz].to_numpy())


def _dist(p):
    return np.linalg.norm(p[:, None, :2] - p[None, :, :2], axis=2)


def connected(p, radius) -> bool:
    d = _dist(p)
    return connected_components((d <= radius).astype(int), directed=False)[0] == 1


def _tree(p):
    # +1 m on every pair shifts every spanning tree's weight by the same n - 1 m, so the tree
    # is the same; it keeps the edge between coincident points, which scipy would read as
    # no edge (it drops weights within 1e-8 of 0)
    t = minimum_spanning_tree(np.triu(_dist(p) + 1.0, k=1)).tocoo()
    return np.stack([t.row, t.col], axis=1)


def _pull_together(p, radius):
    """``p`` shrunk toward its centroid until its physical graph is one component."""
    c = p.mean(axis=0)
    for s in np.linspace(1.0, 0.0, 101):
        q = c + s * (p - c)
        if connected(q, radius * (1 - 1e-6)):
            return q
    return np.repeat(c[None], len(p), axis=0)


def _over_ues(ue, n, rng):
    """``[n, 2]``: n points over the UEs (k-means centres where there are fewer UAVs than
    UEs; every UE and then random UEs again where there are more)."""
    from scipy.cluster.vq import kmeans2
    xy = ue[:, :2]
    if n < len(xy):
        return kmeans2(xy, n, seed=int(rng.integers(2**31)), minit="++")[0]
    return np.concatenate([xy, xy[rng.integers(len(xy), size=n - len(xy))]])


def best_connected(uav0, ue, channel, radius, z, starts) -> tuple[float, np.ndarray]:
    """The best average UE RSS (dBm) of the connected formations the optimiser reaches from
    ``starts`` (each ``[n, 2]`` m), and the formation."""
    n = len(uav0)
    r = radius * (1 - 1e-6)

    def place(x):
        return np.column_stack([x.reshape(n, 2), np.full(n, z)])

    def f(x):
        return -avg_ue_rss_dbm(place(x), ue, channel)

    best, best_p = -np.inf, None
    for s in starts:
        x = np.asarray(s, float)[:, :2].ravel()
        tree = None
        for _ in range(10):
            new = _tree(place(x))
            if tree is not None and np.array_equal(new, tree):
                break
            tree = new
            cons = [{"type": "ineq",
                     "fun": (lambda x, a=a, b=b: r**2 - np.sum((x.reshape(n, 2)[a]
                                                               - x.reshape(n, 2)[b])**2))}
                    for a, b in tree]
            x = minimize(f, x, method="SLSQP", constraints=cons,
                         options={"maxiter": 300, "ftol": 1e-9}).x
        p = place(x)
        if connected(p, radius):
            v = avg_ue_rss_dbm(p, ue, channel)
            if v > best:
                best, best_p = v, p
    return best, best_p


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sweep", type=Path, help="the connectivity sweep's --out folder")
    ap.add_argument("--out", type=Path, default=None, help="a Markdown page to write")
    args = ap.parse_args(argv)

    rows = []
    for plain in sorted((args.sweep / "runs").glob("plain,preset=stationary,*/seed-*")):
        lmst = Path(str(plain).replace("plain,", "lmst,"))
        summary = json.loads((plain / "summary.json").read_text())
        sc = Scenario.from_dict(__import__("tomllib").loads((plain / "config.toml").read_text()))
        channel, radius = sc.channel, physical_range_m(sc.channel, 0.0)
        uav_p, ue = _final(plain)
        uav_l, _ = _final(lmst)
        z = float(uav_p[0, 2])
        rng = np.random.default_rng(summary["seed"])
        lo, hi = ue[:, :2].min(axis=0) - 20, ue[:, :2].max(axis=0) + 20
        starts = [_pull_together(uav_p, radius), _pull_together(uav_l, radius),
                  _pull_together(np.column_stack([_over_ues(ue, len(uav_p), rng),
                                                  np.full(len(uav_p), z)]), radius)]
        starts += [_pull_together(np.column_stack([rng.uniform(lo, hi, (len(uav_p), 2)),
                                                   np.full(len(uav_p), z)]), radius)
                   for _ in range(20)]
        bound, _ = best_connected(uav_p, ue, channel, radius, z, starts)
        over = np.column_stack([ue[:, :2], np.full(len(ue), z)])
        rows.append(dict(
            n=len(uav_p), seed=summary["seed"],
            plain_split=not summary["physical_connected_throughout"],
            plain=avg_ue_rss_dbm(uav_p, ue, channel),
            lmst=avg_ue_rss_dbm(uav_l, ue, channel),
            connected_best=bound,
            unconstrained=float(best_expected_rss_dbm(over, ue, channel).mean())
            if len(ue) <= len(uav_p) else float("nan")))
        r = rows[-1]
        print(f"n={r['n']} seed={r['seed']:2d} split={r['plain_split']!s:5} plain {r['plain']:.2f}"
              f" lmst {r['lmst']:.2f} connected best {r['connected_best']:.2f}"
              f" unconstrained {r['unconstrained']:.2f}", flush=True)
    df = pd.DataFrame(rows)
    if args.out:
        args.out.write_text(page(df))
    return df


def _ms(x):
    x = np.asarray(x, float)
    return f"{x.mean():+.2f} ± {x.std(ddof=1) / np.sqrt(len(x)):.2f}" if len(x) > 1 else \
        (f"{x.mean():+.2f}" if len(x) else "–")


def page(df: pd.DataFrame) -> str:
    out = ["# What staying connected costs at best",
           "",
           "The stationary runs of `coco sweep experiments/connectivity.toml` (seeds 0–19, "
           "network information, analytic backend), their UEs' positions given to a "
           "centralised optimiser that looks for the best average UE RSS of a formation whose "
           "physical graph is one component (`python experiments/connected_bound.py "
           "runs/connectivity --out docs/connectivity_bound.md`; the script's docstring says "
           "how). *Best connected* is the best the optimiser found, a lower bound on the "
           "true connected optimum. Differences are paired per seed, in dB, mean ± s.e.",
           "",
           "| n | runs the paper's game ends split | on those: paper − best connected | "
           "on those: LMST − best connected | on the others: paper − best connected | "
           "LMST − paper, split runs | LMST − paper, the others |",
           "|---|---|---|---|---|---|---|"]
    for n, g in df.groupby("n"):
        s, c = g[g.plain_split], g[~g.plain_split]
        out.append(f"| {n} | {len(s)}/{len(g)} | {_ms(s.plain - s.connected_best)} | "
                   f"{_ms(s.lmst - s.connected_best)} | {_ms(c.plain - c.connected_best)} | "
                   f"{_ms(s.lmst - s.plain)} | {_ms(c.lmst - c.plain)} |")
    out += ["", "Per run (dBm):", "",
            "| n | seed | paper's game ends split | paper's game | LMST | best connected | "
            "a UAV over every UE |", "|---|---|---|---|---|---|---|"]
    for r in df.itertuples():
        out.append(f"| {r.n} | {r.seed} | {'yes' if r.plain_split else 'no'} | {r.plain:.2f} | "
                   f"{r.lmst:.2f} | {r.connected_best:.2f} | {r.unconstrained:.2f} |")
    from cocogames.io.manifest import provenance, provenance_line
    out += ["", provenance_line(provenance())]
    return "\n".join(out) + "\n"


if __name__ == "__main__":
    main()
