"""A finished run (:class:`SimulationResult`) and its files: ``config.toml``,
``metrics.parquet``, ``trajectory.parquet``, ``links.parquet``, ``beliefs.parquet``,
``summary.json``, ``trajectory.png``, ``rss.png``, ``network.png``, ``report.html`` and
``manifest.json``; the folder is written into a temporary sibling and moved into place as a
whole."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from cocogames.config import Scenario, load_scenario, scenario_to_toml
from cocogames.io.files import (
    save_figure,
    staged_output_dir,
    write_json,
    write_parquet,
    write_text,
)
from cocogames.io.manifest import MANIFEST, write_manifest
from cocogames.models.energy import endurance_s
from cocogames.sim.metrics import (
    REST_WINDOW_S,
    at_rest,
    mean_speed_last,
    settled,
    stage_time_split,
    time_to_gain_share,
    uavs_at_rest_fraction,
)
from cocogames.world.ues import roi_of

__all__ = ["RUN_FILES", "SUMMARY_FIELDS", "SimulationResult", "write_run", "run_is_complete",
           "load_run"]

RUN_FILES = ("config.toml", "metrics.parquet", "trajectory.parquet", "summary.json",
             "trajectory.png", "rss.png", "network.png")
# --- run report (issue 14): the routing links and the page; figures=False runs skip the page
RUN_FILES += ("links.parquet", "report.html")
#: the scalar entries of ``summary.json`` (what tables and sweeps can aggregate), in order
SUMMARY_FIELDS = (
    "scenario", "controller", "backend", "n_uavs", "n_ues", "seed", "duration_s", "n_stages",
    "initial_avg_ue_rss_dbm", "final_avg_ue_rss_dbm", "rss_gain_db",
    "final_avg_ue_rss_faded_dbm", "ue_channel", "final_mean_sinr_db", "final_p5_sinr_db",
    "final_mean_rate_mbps", "final_outage_fraction", "mean_payoff", "final_mean_payoff",
    "final_connected_fraction", "min_connected_fraction", "mean_connected_fraction",
    "mean_stage_time_s",
    "mean_speed_last_5s", "at_rest", "settled", "all_converged", "information",
    "mean_delivery_ratio", "mean_info_age_s", "max_info_age_s", "mean_belief_error_m",
    "mean_decision_agreement", "energy_j", "mean_power_w", "final_power_w",
    "endurance_left_s", "final_mean_altitude_m", "wall_time_s", "partial")
_FIGURE_FILES = ("trajectory.png", "rss.png", "network.png", "report.html")
# ---
RUN_FILES += ("beliefs.parquet",)  # what every UAV decided from (issue 29)
RUN_FILES += (MANIFEST,)
# --- large swarms (issue 24): time to 90 % of the gain, UAVs at rest, stage time split there
SUMMARY_FIELDS += ("time_to_90pct_gain_s", "uavs_at_rest_fraction", "stage_time_dispersal_s",
                   "stage_time_after_s")
# --- connectivity (issue 23): the physical and heard graphs, before the routing view's
_AT = SUMMARY_FIELDS.index("final_connected_fraction")
SUMMARY_FIELDS = SUMMARY_FIELDS[:_AT] + (
    "final_physical_connected_fraction", "min_physical_connected_fraction",
    "mean_physical_connected_fraction", "physical_one_component_share",
    "physical_connected_throughout", "final_heard_connected_fraction",
    "min_heard_connected_fraction", "mean_heard_connected_fraction",
    "heard_one_component_share", "routing_one_component_share") + SUMMARY_FIELDS[_AT:]
#: a run *stays connected* when its physical graph is one component at every stage from this
#: time (s) on (the start's layout is the scenario's, not the controller's)
CONNECTED_AFTER_S = 5.0


@dataclass
class SimulationResult:
    """A finished run: tidy per-stage metrics and trajectories, plus what the plots need.

    Attributes
    ----------
    scenario : Scenario
    metrics : pandas.DataFrame, one row per stage, columns :data:`cocogames.sim.metrics.METRIC_COLUMNS`
    trajectory : pandas.DataFrame, one row per agent per stage: ``t, kind, id, x, y, z, vx, vy``
    final_links : ``[n, n]`` bool, the last stage's instantaneous one-hop links
    rois : list of Roi: the first stage's and the last one's (one if the run has one stage)
    wall_time_s : float
    links : pandas.DataFrame or None, the routing view's one-hop links of every stage:
        ``t, i, j`` with ``i < j`` (``links.parquet``; what the connectivity metrics use)
    partial : bool
        The run was stopped before its last stage (``metrics`` holds the stages done).
    beliefs : pandas.DataFrame or None, what every UAV decided from, per stage: one row per
        UAV i and member j of its neighbourhood N_i, ``t, i, j, age_s, heard, hops``
        (``beliefs.parquet``, :func:`cocogames.sim.metrics.beliefs_frame`)
    """

    scenario: Scenario
    metrics: pd.DataFrame
    trajectory: pd.DataFrame
    final_links: np.ndarray
    rois: list = field(repr=False)
    wall_time_s: float = 0.0
    links: pd.DataFrame | None = None
    partial: bool = False
    beliefs: pd.DataFrame | None = None

    def summary(self) -> dict:
        """The headline numbers of the run (what ``summary.json`` holds; the keys are
        :data:`SUMMARY_FIELDS` and ``final_links``).

        ``mean_speed_last_5s`` is :func:`~cocogames.sim.metrics.mean_speed_last`; ``at_rest``
        and ``settled`` are :func:`~cocogames.sim.metrics.at_rest` and
        :func:`~cocogames.sim.metrics.settled` with the scenario's ``[summary]`` thresholds
        (mean speed over the last 5 s below 0.5 m/s; that, and an RSS gain of at least 4 dB).
        """
        m = self.metrics
        limits = self.scenario.summary
        speed = mean_speed_last(m, REST_WINDOW_S)
        gain = float(m["avg_ue_rss_dbm"].iloc[-1] - m["avg_ue_rss_dbm"].iloc[0])
        return {
            "scenario": self.scenario.preset,
            "controller": self.scenario.controller,
            "backend": self.scenario.backend,
            "n_uavs": self.scenario.swarm.n_uavs,
            "n_ues": self.scenario.ues.n_ues,
            "seed": self.scenario.seed,
            "duration_s": self.scenario.duration,
            "n_stages": int(len(m)),
            "initial_avg_ue_rss_dbm": float(m["avg_ue_rss_dbm"].iloc[0]),
            "final_avg_ue_rss_dbm": float(m["avg_ue_rss_dbm"].iloc[-1]),
            "rss_gain_db": gain,
            "final_avg_ue_rss_faded_dbm": float(m["avg_ue_rss_faded_dbm"].iloc[-1]),
            "ue_channel": self.scenario.channel.ue_model,
            "final_mean_sinr_db": _last(m, "mean_sinr_db"),
            "final_p5_sinr_db": _last(m, "p5_sinr_db"),
            "final_mean_rate_mbps": _last(m, "mean_rate_mbps"),
            "final_outage_fraction": _last(m, "outage_fraction"),
            "mean_payoff": float(m["mean_payoff"].mean()),
            "final_mean_payoff": float(m["mean_payoff"].iloc[-1]),
            **_connectivity_summary(m),
            "final_connected_fraction": float(m["connected_fraction"].iloc[-1]),
            "min_connected_fraction": float(m["connected_fraction"].min()),
            "mean_connected_fraction": float(m["connected_fraction"].mean()),
            "mean_stage_time_s": float(m["stage_time_s"].mean()),
            "mean_speed_last_5s": speed,
            "at_rest": bool(at_rest(speed, limits.rest_speed)),
            "settled": bool(settled(speed, gain, limits.rest_speed, limits.settled_gain_db)),
            "all_converged": bool(m["converged"].fillna(True).astype(bool).all()),
            "information": self.scenario.information.mode,
            "mean_delivery_ratio": _mean(m, "delivery_ratio"),
            "mean_info_age_s": _mean(m, "mean_info_age_s"),
            "max_info_age_s": _max(m, "max_info_age_s"),
            "mean_belief_error_m": _mean(m, "mean_belief_error_m"),
            "mean_decision_agreement": _mean(m, "decision_agreement"),
            **_energy_summary(m, self.scenario),
            "final_mean_altitude_m": _final_altitude(self.trajectory),
            "wall_time_s": float(self.wall_time_s),
            "final_links": np.argwhere(np.triu(self.final_links)).tolist(),
            "partial": bool(self.partial),
            **self._progress_summary(),
        }

    def _progress_summary(self) -> dict:
        """Issue 24's fields: :func:`~cocogames.sim.metrics.time_to_gain_share` at 90 %,
        :func:`~cocogames.sim.metrics.uavs_at_rest_fraction` and the median stage time
        before and after that time (:func:`~cocogames.sim.metrics.stage_time_split`)."""
        m, traj = self.metrics, self.trajectory
        t90 = time_to_gain_share(m, 0.9)
        before, after = (stage_time_split(m, t90) if "stage_time_s" in m else (None, None))
        rest = (uavs_at_rest_fraction(traj, REST_WINDOW_S, self.scenario.summary.rest_speed)
                if len(traj) and "kind" in traj else None)
        return {"time_to_90pct_gain_s": t90, "uavs_at_rest_fraction": rest,
                "stage_time_dispersal_s": before, "stage_time_after_s": after}

    def write(self, out_dir, force: bool = False, exports=()) -> Path:
        """Write the run's files into ``out_dir`` (see :func:`write_run`)."""
        return write_run(self, out_dir, force=force, exports=exports)


def _connectivity_summary(m) -> dict:
    """The connectivity of a run (docs/connectivity.md): for the physical and the heard
    graphs the final, lowest and mean share of UAV pairs joined by a path; for those and the
    routing view the share of stages with one component; ``physical_connected_throughout``,
    whether the physical graph is one component at every stage from
    :data:`CONNECTED_AFTER_S` on. Null for a run written before the columns."""
    out = {}
    for graph, comp in (("physical", "physical_n_components"), ("heard", "heard_n_components")):
        col = f"{graph}_connected_fraction"
        out[f"final_{col}"] = _last(m, col)
        out[f"min_{col}"] = float(m[col].min()) if col in m else None
        out[f"mean_{col}"] = _mean(m, col)
        out[f"{graph}_one_component_share"] = float((m[comp] == 1).mean()) if comp in m else None
        if graph == "physical":
            late = m[m["t"] >= CONNECTED_AFTER_S - 1e-9]
            out["physical_connected_throughout"] = (
                bool((late[comp] == 1).all()) if comp in m else None)
    out["routing_one_component_share"] = (float((m["n_components"] == 1).mean())
                                          if "n_components" in m else None)
    return out


def _energy_summary(m, scenario) -> dict:
    """The propulsion energy of a run (docs/energy.md): ``energy_j``, the mean energy per UAV
    over the run (J; the last stage's cumulative ``energy_j``); ``mean_power_w``, its mean
    power over the stages flown (W); ``final_power_w``, the power of the last stage flown (W);
    ``endurance_left_s``, how long a battery of ``[swarm] battery_wh`` would keep a UAV flying
    at that power after the run (s; null without a battery). Null for a run without the
    columns (written before them)."""
    energy = _last(m, "energy_j")
    flown = m["power_w"].iloc[1:] if "power_w" in m else []
    mean_power = float(flown.mean()) if len(flown) else _last(m, "power_w")
    final_power = _last(m, "power_w")
    endurance = (endurance_s(scenario.swarm.battery_wh, energy, final_power)
                 if energy is not None and final_power is not None else None)
    return {"energy_j": energy, "mean_power_w": mean_power, "final_power_w": final_power,
            "endurance_left_s": endurance}


def _final_altitude(traj) -> float | None:
    """The UAVs' mean altitude at the last stage (m; docs/altitude.md)."""
    if traj is None or not len(traj):
        return None
    uav = traj[(traj["kind"] == "uav") & (traj["t"] == traj["t"].max())]
    return float(uav["z"].mean()) if len(uav) else None


def _mean(m, column):
    """Mean of a metrics column over the stages where it is defined (None if never)."""
    v = m[column].dropna() if column in m else []
    return float(v.mean()) if len(v) else None


def _last(m, column):
    """The last stage's value of a metrics column (None if absent or undefined)."""
    v = m[column].iloc[-1] if column in m and len(m) else float("nan")
    return float(v) if np.isfinite(v) else None


def _max(m, column):
    v = m[column].dropna() if column in m else []
    return float(v.max()) if len(v) else None


def write_run(result, out_dir, force: bool = False, figures: bool = True,
              plotly_js: str | None = None, exports=()) -> Path:
    """Write every output of ``result`` (a :class:`SimulationResult`) into ``out_dir``.

    The files go into a temporary sibling folder, ``manifest.json`` (checksums of the others,
    the resolved scenario, partial or not) after the data and figures and before the page
    (a view, which ``coco report`` rebuilds), and the folder is then moved into place as a
    whole: an existing ``out_dir`` is refused unless ``force``, and replaced as a whole if
    it is. A failure (a full disk) leaves ``out_dir`` as it was. ``plotly_js``: where
    ``report.html`` finds plotly.js (None: embedded; a relative URL: a shared copy).
    ``exports``: formats of :func:`cocogames.io.replay.export_run` ("mcap", "rerun") also
    written into the folder, as views, before it is moved into place.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cocogames.io.plots import plot_network, plot_rss, plot_trajectory

    with staged_output_dir(out_dir, force=force) as out:
        write_text(out / "config.toml", scenario_to_toml(result.scenario))
        write_parquet(out / "metrics.parquet", result.metrics)
        write_parquet(out / "trajectory.parquet", result.trajectory)
        if result.links is not None:
            write_parquet(out / "links.parquet", result.links)
        if getattr(result, "beliefs", None) is not None:
            write_parquet(out / "beliefs.parquet", result.beliefs)
        if figures:
            for name, draw in (("trajectory.png", plot_trajectory), ("rss.png", plot_rss),
                               ("network.png", plot_network)):
                fig = draw(result)
                try:
                    save_figure(out / name, fig)
                finally:
                    plt.close(fig)
        summary = result.summary()
        write_json(out / "summary.json", summary)
        from cocogames.io.replay import default_export_path, export_run
        exported = tuple(default_export_path(out, f).name for f in exports)
        write_manifest(out, result.scenario, partial=getattr(result, "partial", False),
                       stages_done=len(result.metrics),
                       views=(("report.html",) if figures else ()) + exported)
        if figures:  # --- run report (issue 14); a view, rebuilt by coco report
            from cocogames.io.report import write_report
            write_report(out, result, summary, plotly_js=plotly_js)
        for fmt in exports:  # --- robotics exports (issue 29); views, rebuilt by coco export
            export_run(out, fmt)
    return Path(out_dir)


def run_is_complete(out_dir, figures: bool = True) -> bool:
    """Whether ``out_dir`` holds every file of a finished run."""
    names = RUN_FILES if figures else tuple(n for n in RUN_FILES if n not in _FIGURE_FILES)
    return all((Path(out_dir) / n).is_file() for n in names)


def load_run(out_dir):
    """Read a run folder back into a :class:`SimulationResult`.

    The ROIs of the first and last stage are rebuilt from the recorded UE positions (the ROI is
    a deterministic function of them); the others are not kept. ``links`` is None for a run
    written before ``links.parquet`` existed, ``beliefs`` None before ``beliefs.parquet``.
    """
    import json

    out = Path(out_dir)
    scenario = load_scenario(out / "config.toml")
    metrics = pd.read_parquet(out / "metrics.parquet")
    traj = pd.read_parquet(out / "trajectory.parquet")
    summary = json.loads((out / "summary.json").read_text())
    n = scenario.swarm.n_uavs
    links = np.zeros((n, n), dtype=bool)
    for i, j in summary.get("final_links", []):
        links[i, j] = links[j, i] = True
    ue = traj[traj["kind"] == "ue"]
    rois = [roi_of(scenario, ue[ue["t"] == t][["x", "y"]].to_numpy())
            for t in (ue["t"].min(), ue["t"].max())]
    routing = (pd.read_parquet(out / "links.parquet") if (out / "links.parquet").is_file()
               else None)
    beliefs = (pd.read_parquet(out / "beliefs.parquet") if (out / "beliefs.parquet").is_file()
               else None)
    return SimulationResult(scenario, metrics, traj, links, rois, summary.get("wall_time_s", 0.0),
                            links=routing, partial=bool(summary.get("partial", False)),
                            beliefs=beliefs)
