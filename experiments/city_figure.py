"""docs/city.md's figure and table from a finished (or interrupted) ``coco sweep
experiments/city.toml`` folder: the average UE RSS against time, one panel per swarm size, one
line per controller (seed 0, or the mean over the seeds run), written to OUT/city.png, and on
standard output a table of the summary fields of every run that finished (time to 90 % of the gain, UAVs at rest, stage times), and a second one of who moved (below):

    python experiments/city_figure.py runs/city --out docs --keep docs/city_runs

Several sweep folders may be given (their finished runs are pooled). ``--keep DIR`` writes
each run's record to ``DIR/<variant>_seed-<s>.json``: its ``summary.json``, its row of the
second table (``movement``) and its RSS series (``series``: ``t``, ``avg_ue_rss_dbm``, one
value a stage); such a folder can be given in place of a sweep folder, so that runs made on
another day (or machine) join the table and the figure without their run folders. A kept run
without a series (one kept before there were series) is in the tables but not in the figure.

The second table, one row per run, says how many UAVs had an ROI cell within their coverage
horizon at t = 0, the first stage at which any UAV has one and the first at which any UAV flies,
how many UAVs end more than 100 m from where they started (of those in reach at t = 0 and of the
others), and their median displacement (see :func:`movement`).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd

_FIELDS = (("initial_avg_ue_rss_dbm", "start RSS (dBm)", 1, 2),
           ("final_avg_ue_rss_dbm", "final RSS (dBm)", 1, 2),
           ("rss_gain_db", "gain (dB)", 1, 2),
           ("time_to_90pct_gain_s", "time to 90 % of the gain (s)", 1, 0),
           ("uavs_at_rest_fraction", "UAVs at rest at the end (%)", 100, 0),
           ("stage_time_dispersal_s", "stage time, dispersal (ms)", 1000, 0),
           ("stage_time_after_s", "stage time, after (ms)", 1000, 0),
           ("duration_s", "duration (s)", 1, 0))
_ORDER = {"coco": 0, "disk": 1, "lloyd": 2}


def finished_runs(root: Path) -> list[tuple[dict, pd.DataFrame | None, Path | dict]]:
    """(summary, metrics, run folder) of every run under ``root/runs`` that wrote its
    summary; for a folder of kept records (``--keep``), (summary, its series or None, its
    movement row)."""
    out = []
    if not (root / "runs").is_dir():
        for kept in sorted(root.glob("*.json")):
            s = json.loads(kept.read_text())
            series = s.pop("series", None)
            out.append((s, None if series is None else pd.DataFrame(series),
                        s.pop("movement", None)))
        return out
    for summary in sorted((root / "runs").glob("*/seed-*/summary.json")):
        s = json.loads(summary.read_text())
        if s.get("partial"):
            continue
        out.append((s, pd.read_parquet(summary.parent / "metrics.parquet"), summary.parent))
    return out


def keep(runs, folder: Path) -> None:
    """Each run's record (summary, movement row, RSS series) as ``folder/<name>.json``, from
    ``(summary, metrics or None, movement row or None)``."""
    folder.mkdir(parents=True, exist_ok=True)
    for s, metrics, movement in runs:
        record = dict(s)
        record["movement"] = movement
        if metrics is not None:
            record["series"] = {c: metrics[c].tolist() for c in ("t", "avg_ue_rss_dbm")}
        name = f"n_uavs-{s['n_uavs']}_controller-{s['controller']}_seed-{s['seed']}.json"
        (folder / name).write_text(json.dumps(record, indent=None) + "\n")


def _stages(folder: Path):
    """(t, UAV positions ``[n, 3]``, UAV horizontal speeds ``[n]``, UE positions ``[m, 2]``) of
    every recorded stage of a run, in time order."""
    traj = pd.read_parquet(folder / "trajectory.parquet")
    for t, g in traj.groupby("t", sort=True):
        uav = g[g["kind"] == "uav"].sort_values("id")
        ue = g[g["kind"] == "ue"].sort_values("id")
        yield (float(t), uav[["x", "y", "z"]].to_numpy(), np.hypot(uav["vx"], uav["vy"]).to_numpy(),
               ue[["x", "y"]].to_numpy())


def movement(folder: Path) -> dict:
    """Who had the city within reach, and who moved, in one run: ``in_reach`` ``[n]`` bool
    (an ROI cell within the UAV's coverage horizon at t = 0: 3D distance from its position to
    the cell centres, ``game.horizon_m``, the stage's ROI rebuilt from the run's config.toml and
    the UEs' recorded positions), ``displacement`` ``[n]`` m (first to last stage,
    horizontal), ``first_reach_t`` (the first stage at which any UAV has an ROI cell in reach)
    and ``first_move_t`` (the first stage at which any UAV flies faster than 0.5 m/s); None
    where there is none."""
    from scipy.spatial import cKDTree

    from cocogames.config.scenario import load_scenario
    from cocogames.world.ues import roi_of
    sc = load_scenario(folder / "config.toml")
    h2 = sc.game.horizon_m(sc.channel) ** 2
    out = {"first_reach_t": None, "first_move_t": None}
    for k, (t, uav, speed, ue) in enumerate(_stages(folder)):
        if k == 0:
            first = uav
        last = uav
        if out["first_move_t"] is None and (speed > 0.5).any():
            out["first_move_t"] = t
        if out["first_reach_t"] is None:  # the ROI is rebuilt only until a UAV reaches it
            cells = roi_of(sc, ue).cells_3d(sc.ues.height)
            # the cells a k-d tree finds within a hair more than the horizon, then the same
            # test as over every cell on those (n = 4000: 4000 UAVs and 10^5 cells a stage)
            close = cKDTree(cells).query_ball_point(uav, r=np.sqrt(h2) * (1 + 1e-9) + 1e-9)
            near = np.array([len(c) > 0 and bool((((cells[c] - p) ** 2).sum(axis=1) <= h2).any())
                             for p, c in zip(uav, close)])
            if k == 0:
                out["in_reach"] = near
            if near.any():
                out["first_reach_t"] = t
    out["displacement"] = np.hypot(*(last - first)[:, :2].T)
    return out


def movement_row(where) -> dict | None:
    """The second table's numbers of one run: from its folder (:func:`movement`), or as kept."""
    if not isinstance(where, Path):
        return where
    m = movement(where)
    near, moved = m["in_reach"], m["displacement"] > 100.0
    return {"in_reach": int(near.sum()), "first_reach_t": m["first_reach_t"],
            "first_move_t": m["first_move_t"], "moved": int(moved.sum()),
            "moved_in_reach": int((moved & near).sum()),
            "moved_others": int((moved & ~near).sum()), "others": int((~near).sum()),
            "median_displacement_m": float(np.median(m["displacement"]))}


def movement_table(runs) -> str:
    """One row per run: who had the city within reach at the start, who moved, and when
    (``runs``: ``(summary, metrics, movement row or None)``)."""
    lines = ["| n | controller | seed | ROI cell in reach at t = 0 | first t with an ROI cell in "
             "reach (s) | first t a UAV flies > 0.5 m/s (s) | moved > 100 m | moved, of those in "
             "reach at t = 0 | moved, of the others | median displacement (m) |",
             "|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for s, _, m in sorted(runs, key=lambda r: (r[0]["n_uavs"],
                                                _ORDER.get(r[0]["controller"], 3), r[0]["seed"])):
        if m is None:  # kept before the records had it
            continue
        when = ["—" if m[k] is None else f"{m[k]:g}" for k in ("first_reach_t", "first_move_t")]
        lines.append(f"| {s['n_uavs']} | {s['controller']} | {s['seed']} | {m['in_reach']} | "
                     f"{when[0]} | {when[1]} | {m['moved']} | {m['moved_in_reach']} of "
                     f"{m['in_reach']} | {m['moved_others']} of {m['others']} | "
                     f"{m['median_displacement_m']:.0f} |")
    return "\n".join(lines) + "\n"


def table(runs) -> str:
    """One row per (n, controller) of the mean over its seeds."""
    rows = pd.DataFrame([s for s, *_ in runs])
    head = "| n | controller | seeds | " + " | ".join(label for _, label, _, _ in _FIELDS) + " |"
    lines = [head, "|" + "---:|---|---:|" + "---:|" * len(_FIELDS)]
    rows["order"] = rows["controller"].map(_ORDER)
    for (n, _, ctrl), g in rows.groupby(["n_uavs", "order", "controller"]):
        cells = []
        for field, _, scale, digits in _FIELDS:
            v = pd.to_numeric(g[field], errors="coerce").mean()
            cells.append("—" if pd.isna(v) else f"{v * scale:.{digits}f}")
        lines.append(f"| {n} | {ctrl} | {len(g)} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def figure(runs, path: Path) -> None:
    """Average UE RSS against time, a panel per n, a line per controller (mean over seeds)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    sizes = sorted({s["n_uavs"] for s, *_ in runs})
    fig, axes = plt.subplots(1, len(sizes), figsize=(4.2 * len(sizes), 3.4), squeeze=False)
    for ax, n in zip(axes[0], sizes):
        for ctrl in sorted({s["controller"] for s, *_ in runs}, key=_ORDER.get):
            ms = [m for s, m, _ in runs if s["n_uavs"] == n and s["controller"] == ctrl
                  and m is not None]
            if not ms:
                continue
            mean = pd.concat([m.set_index("t")["avg_ue_rss_dbm"] for m in ms], axis=1).mean(axis=1)
            ax.plot(mean.index, mean.to_numpy(), color=f"C{_ORDER.get(ctrl, 3)}",
                    label=f"{ctrl} ({len(ms)} seed{'s' if len(ms) > 1 else ''})")
        durations = sorted({s["duration_s"] for s, *_ in runs if s["n_uavs"] == n})
        ax.set_title(f"n = {n}, {', '.join(f'{d:g}' for d in durations)} s")
        ax.set_xlabel("t (s)")
        ax.grid(alpha=0.3)
        ax.legend(loc="lower right", fontsize=8)  # each panel: the controllers run differ
    axes[0][0].set_ylabel("average UE RSS (dBm)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("roots", type=Path, nargs="+")
    ap.add_argument("--out", type=Path, default=Path("docs"))
    ap.add_argument("--keep", type=Path, default=None,
                    help="write each run's record (summary, movement row, RSS series) here")
    args = ap.parse_args(argv)
    runs = [run for root in args.roots for run in finished_runs(root)]
    if not runs:
        raise SystemExit(f"no finished runs under {', '.join(str(r) for r in args.roots)}")
    args.out.mkdir(parents=True, exist_ok=True)
    # each run folder's movement row once (it rebuilds ROIs stage by stage): for both outputs
    runs = [(s, m, movement_row(where)) for s, m, where in runs]
    if args.keep is not None:
        keep(runs, args.keep)
    unseen = sum(m is None for _, m, _ in runs)
    if unseen:
        print(f"{unseen} of {len(runs)} runs are not in the figure (kept without a series)")
    if unseen < len(runs):
        figure([r for r in runs if r[1] is not None], args.out / "city.png")
    print(table(runs))
    print(movement_table(runs))


if __name__ == "__main__":
    main()
