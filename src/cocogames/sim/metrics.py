"""Per-stage metrics (SPEC §9): UE coverage, payoff, network structure, solver, motion.

Pure functions of one stage's state; the simulator assembles one row per stage.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from cocogames.models.channel import DEFAULT_CHANNEL, ChannelParams, rss_between_dbm

__all__ = ["METRIC_COLUMNS", "avg_ue_rss_dbm", "best_rss_mean", "network_metrics",
           "mean_speed", "one_hop_pairs", "links_frame"]

#: the columns of ``metrics.parquet``, in order
METRIC_COLUMNS = (
    "t", "avg_ue_rss_dbm", "avg_ue_rss_faded_dbm", "mean_payoff",
    "n_components", "connected_fraction", "mean_neighbourhood_size", "mean_hop_count",
    "sweeps", "converged", "residual", "best_response_gap",
    "stage_time_s", "coverage_time_s", "mean_field_time_s", "mean_speed",
    "delivery_ratio", "mean_info_age_s", "max_info_age_s", "mean_belief_error_m",
    "decision_agreement",
)


def perfect_information_metrics() -> dict:
    """The information metrics under perfect information: nothing is sent (delivery ratio
    NaN), every state is exact and current (ages and errors 0)."""
    return {"delivery_ratio": float("nan"), "mean_info_age_s": 0.0, "max_info_age_s": 0.0,
            "mean_belief_error_m": 0.0}


def avg_ue_rss_dbm(uav_pos: np.ndarray, ue_pos: np.ndarray,
                   channel: ChannelParams = DEFAULT_CHANNEL) -> float:
    """Mean over UEs of the best expected RSS over UAVs (dBm); positions ``[n,3]``, ``[m,3]``."""
    return best_rss_mean(rss_between_dbm(np.asarray(ue_pos)[:, None, :],
                                         np.asarray(uav_pos)[None, :, :], channel))


def best_rss_mean(rss_ue_uav: np.ndarray) -> float:
    """Mean over UEs of the max over UAVs of an ``[m, n]`` RSS table (dBm)."""
    return float(np.asarray(rss_ue_uav).max(axis=1).mean())


def network_metrics(hop_counts: np.ndarray) -> dict:
    """Structure of the routing view.

    Parameters
    ----------
    hop_counts : ``[n, n]`` float, ``inf`` = no route

    Returns
    -------
    dict with ``n_components`` (of the graph "i has a route to j or j to i"),
    ``connected_fraction`` (ordered pairs i != j with a route) and ``mean_hop_count`` (over
    pairs with a route; NaN for one UAV).
    """
    hops = np.asarray(hop_counts, dtype=float)
    n = hops.shape[0]
    off = ~np.eye(n, dtype=bool)
    reach = np.isfinite(hops) & off
    n_comp, _ = connected_components(csr_matrix(reach | reach.T), directed=False)
    pairs = max(n * (n - 1), 1)
    return {
        "n_components": int(n_comp),
        "connected_fraction": float(reach.sum() / pairs) if n > 1 else 1.0,
        "mean_hop_count": float(hops[reach].mean()) if reach.any() else float("nan"),
    }


def mean_speed(uav_vel: np.ndarray) -> float:
    """Mean horizontal speed of the UAVs, m/s."""
    return float(np.linalg.norm(np.asarray(uav_vel)[:, :2], axis=1).mean())


def one_hop_pairs(hop_counts: np.ndarray) -> np.ndarray:
    """The routing view's links: pairs ``i < j`` where either routing table has the other one
    hop away, ``[L, 2]`` int32 (the links behind ``connected_fraction`` and the neighbourhoods)."""
    one = np.asarray(hop_counts, dtype=float) == 1
    return np.argwhere(np.triu(one | one.T, k=1)).astype(np.int32)


def links_frame(t, pairs_per_stage) -> pd.DataFrame:
    """``links.parquet``: one row ``(t, i, j)`` per routing-view link per stage."""
    t = np.asarray(t, dtype=float)
    counts = [len(p) for p in pairs_per_stage]
    pairs = (np.concatenate(pairs_per_stage) if counts and sum(counts)
             else np.zeros((0, 2), dtype=np.int32))
    return pd.DataFrame({"t": np.repeat(t[:len(counts)], counts),
                         "i": pairs[:, 0].astype(np.int32), "j": pairs[:, 1].astype(np.int32)})
