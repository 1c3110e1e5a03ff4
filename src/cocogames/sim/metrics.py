"""Per-stage metrics (SPEC §9): UE coverage, payoff, network structure, solver, motion, and
the UEs' downlink SINR, rate and outage (:func:`sinr_metrics`).

Pure functions of one stage's state; the simulator assembles one row per stage.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from cocogames.models.channel import (
    DEFAULT_CHANNEL,
    ChannelParams,
    noise_power_dbm,
    ue_rss_between_dbm,
)
from cocogames.models.graph import HopCounts, graph_connectivity, hop_distance_sums

__all__ = ["METRIC_COLUMNS", "SINR_COLUMNS", "avg_ue_rss_dbm", "best_expected_rss_dbm",
           "best_rss_mean", "network_metrics", "graph_connectivity", "connectivity_metrics",
           "ue_sinr", "sinr_metrics",
           "mean_speed", "one_hop_pairs", "links_frame", "BELIEF_COLUMNS", "beliefs_frame",
           "REST_WINDOW_S", "mean_speed_last", "at_rest", "settled", "uavs_at_rest_fraction",
           "time_to_gain_share", "stage_time_split"]

#: the end of a run over which its mean speed says whether it came to rest (s)
REST_WINDOW_S = 5.0

#: the columns of ``metrics.parquet``, in order
METRIC_COLUMNS = (
    "t", "avg_ue_rss_dbm", "avg_ue_rss_faded_dbm",
    "mean_sinr_db", "p5_sinr_db", "mean_rate_mbps", "outage_fraction", "mean_payoff",
    "n_components", "connected_fraction", "heard_n_components", "heard_connected_fraction",
    "physical_n_components", "physical_connected_fraction",
    "mean_neighbourhood_size", "mean_hop_count",
    "sweeps", "converged", "residual", "best_response_gap",
    "stage_time_s", "coverage_time_s", "mean_field_time_s", "mean_speed",
    "delivery_ratio", "mean_info_age_s", "max_info_age_s", "mean_belief_error_m",
    "decision_agreement",
    "power_w", "energy_j",
)
#: ``power_w``: mean over UAVs of the propulsion power over the stage just flown (W; at t = 0
#: the power at the start speed, hover at rest); ``energy_j``: mean over UAVs of the
#: propulsion energy since the start (J). :mod:`cocogames.models.energy`, docs/energy.md


def perfect_information_metrics() -> dict:
    """The information metrics under perfect information: nothing is sent (delivery ratio
    NaN), every state is exact and current (ages and errors 0)."""
    return {"delivery_ratio": float("nan"), "mean_info_age_s": 0.0, "max_info_age_s": 0.0,
            "mean_belief_error_m": 0.0}


def avg_ue_rss_dbm(uav_pos: np.ndarray, ue_pos: np.ndarray,
                   channel: ChannelParams = DEFAULT_CHANNEL) -> float:
    """Mean over UEs of the best expected RSS over UAVs (dBm); positions ``[n,3]``, ``[m,3]``.

    The best is the nearest UAV's (the expected RSS falls with distance): a k-d tree query,
    O((m + n) log n), never the ``[m, n]`` table. The RSS is evaluated exactly as the dense
    table would (:func:`~cocogames.models.channel.ue_rss_between_dbm`) at the two nearest
    UAVs, so ties and rounding give the table's maximum bit for bit. Both UE channels'
    expected RSS falls with the distance at a fixed height difference, and every UAV flies at
    the swarm's one altitude, so the nearest UAV is the strongest in both.
    """
    return float(best_expected_rss_dbm(uav_pos, ue_pos, channel).mean())


def best_expected_rss_dbm(uav_pos: np.ndarray, ue_pos: np.ndarray,
                          channel: ChannelParams = DEFAULT_CHANNEL) -> np.ndarray:
    """``[m]``: every UE's best expected RSS over the UAVs (dBm), by nearest-UAV query."""
    uav = np.asarray(uav_pos, dtype=float)
    ue = np.asarray(ue_pos, dtype=float)
    if not _nearest_is_strongest(uav, channel):  # UAVs at several altitudes (docs/altitude.md)
        return np.concatenate([ue_rss_between_dbm(ue[lo:lo + 4096, None, :], uav[None], channel)
                               .max(axis=1) for lo in range(0, len(ue), 4096)] or [np.zeros(0)])
    k = min(2, uav.shape[0])
    _, idx = cKDTree(uav).query(ue, k=k)
    idx = np.asarray(idx).reshape(ue.shape[0], k)
    return ue_rss_between_dbm(ue[:, None, :], uav[idx], channel).max(axis=1)


def _nearest_is_strongest(uav: np.ndarray, channel: ChannelParams) -> bool:
    """Whether the nearest UAV (3D) is the strongest for every UE: always with the
    log-distance channel (RSS falls with the 3D distance), and with the air-to-ground one
    when every UAV flies at one altitude (its RSS falls with the distance at a fixed height
    difference). Otherwise (altitude decisions) the metrics compare every UAV."""
    return channel.ue_model == "log_distance" or uav.shape[0] == 0 or bool(
        np.ptp(uav[:, 2]) == 0.0)


#: the downlink columns of :func:`sinr_metrics`
SINR_COLUMNS = ("mean_sinr_db", "p5_sinr_db", "mean_rate_mbps", "outage_fraction")
#: :func:`sinr_metrics` is exact up to this many (UE, UAV) pairs; above, it reads the
#: interference of an evenly spaced sample of this many pairs' worth of UEs
SINR_EXACT_MAX_PAIRS = 4_000_000
_SINR_CHUNK_PAIRS = 1_000_000


def ue_sinr(uav_pos: np.ndarray, ue_pos: np.ndarray, channel: ChannelParams = DEFAULT_CHANNEL,
            rows: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Downlink SINR of the UEs from the expected (unfaded) powers of the UE channel.

    Every UE is served by the UAV of highest expected received power (cellular association
    by long-term power): the nearest, both UE channels falling with the distance at the
    swarm's one altitude. With reuse factor r (``channel.reuse``), UAV i transmits on channel
    ``i mod r``; the other UAVs on the serving UAV's channel interfere, each with its
    expected power; thermal noise is :func:`~cocogames.models.channel.noise_power_dbm`::

        SINR_u = P(s_u, u) / (sum_{j != s_u, j = s_u mod r} P(j, u) + N)         [linear]

    Parameters
    ----------
    uav_pos : ``[n, 3]`` m; ue_pos : ``[m, 3]`` m
    rows : ``[k]`` int, the UEs to evaluate (default all)

    Returns
    -------
    sinr : ``[k]`` float, linear (power ratio) of the UEs ``rows``
    serving : ``[m]`` int, every UE's serving UAV
    load : ``[n]`` int, the UEs each UAV serves

    The interference sum is exact, ``O(k n)`` in chunks of 1e6 pairs.
    """
    uav = np.asarray(uav_pos, dtype=float)
    ue = np.asarray(ue_pos, dtype=float)
    n, m = uav.shape[0], ue.shape[0]
    rows = np.arange(m) if rows is None else np.asarray(rows, dtype=np.int64)
    if m == 0 or n == 0:
        return np.zeros(len(rows)), np.zeros(m, np.int64), np.zeros(n, np.int64)
    if _nearest_is_strongest(uav, channel):
        _, serving = cKDTree(uav).query(ue, k=1)
        serving = np.asarray(serving, dtype=np.int64).reshape(m)
    else:  # UAVs at several altitudes: the strongest by the channel itself
        serving = np.concatenate([_ue_power_mw(ue[lo:lo + 4096], uav, channel).argmax(axis=1)
                                  for lo in range(0, m, 4096)]).astype(np.int64)
    load = np.bincount(serving, minlength=n)
    noise_mw = 10.0 ** (noise_power_dbm(channel) / 10.0)
    band = np.arange(n) % channel.reuse
    out = np.empty(len(rows))
    step = max(1, _SINR_CHUNK_PAIRS // n)
    for lo in range(0, len(rows), step):
        u = rows[lo:lo + step]
        s = serving[u]
        power = _ue_power_mw(ue[u], uav, channel)
        if channel.reuse > 1:
            power *= band[None, :] == band[s][:, None]
        signal = power[np.arange(len(u)), s]
        out[lo:lo + step] = signal / (power.sum(axis=1) - signal + noise_mw)
    return out, serving, load


def _ue_power_mw(ue: np.ndarray, uav: np.ndarray, channel: ChannelParams) -> np.ndarray:
    """``[k, n]`` expected received powers (mW) of the UEs ``ue`` ``[k, 3]`` from every UAV:
    ``10^(ue_rss_between_dbm / 10)``; for the log-distance channel in closed form,
    ``10^((T0 - L0) / 10) (max(d, d0) / d0)^-n`` from the squared distances (one power
    instead of a square root, a logarithm and an exponential)."""
    if channel.ue_model != "log_distance":
        return 10.0 ** (ue_rss_between_dbm(ue[:, None, :], uav[None, :, :], channel) / 10.0)
    diff = ue[:, None, :] - uav[None, :, :]
    d2 = np.einsum("ukx,ukx->uk", diff, diff)
    d0 = channel.ref_distance_m
    np.maximum(d2, d0 * d0, out=d2)
    d2 /= d0 * d0
    scale = 10.0 ** ((channel.tx_power_dbm - channel.ref_loss_db) / 10.0)
    return scale * d2 ** (-0.5 * channel.exponent)


def sinr_metrics(uav_pos: np.ndarray, ue_pos: np.ndarray,
                 channel: ChannelParams = DEFAULT_CHANNEL) -> dict:
    """The stage's downlink metrics (:data:`SINR_COLUMNS`) from :func:`ue_sinr`.

    ``mean_sinr_db``: mean over UEs of the SINR in dB; ``p5_sinr_db``: its 5th percentile
    (the cell edge; numpy's linear interpolation); ``mean_rate_mbps``: mean over UEs of the
    Shannon rate ``(B / r) / L_s log2(1 + SINR)`` in Mbit/s, the channel's bandwidth shared
    equally among the ``L_s`` UEs its UAV serves; ``outage_fraction``: the fraction of UEs
    whose SINR is below ``channel.outage_sinr_db``. NaN without UEs.

    Cost: exact (every UE, every interferer) up to :data:`SINR_EXACT_MAX_PAIRS` (UE, UAV)
    pairs; above (the ``scale`` preset's 10 000 UAVs and UEs: 1e8 pairs), the four numbers
    are estimated from ``SINR_EXACT_MAX_PAIRS // n`` evenly spaced UEs, each still with its
    exact interference from every UAV (the serving loads always count every UE). Free-space
    interference decays too slowly to truncate: a plane of interferers at exponent 2 adds
    about as much from every doubling of the distance.
    """
    uav = np.asarray(uav_pos, dtype=float)
    ue = np.asarray(ue_pos, dtype=float)
    m, n = ue.shape[0], uav.shape[0]
    if m == 0 or n == 0:
        return {c: float("nan") for c in SINR_COLUMNS}
    rows = None
    if m * n > SINR_EXACT_MAX_PAIRS:
        k = max(1, SINR_EXACT_MAX_PAIRS // n)
        rows = np.unique(np.linspace(0, m - 1, k).astype(np.int64))
    sinr, serving, load = ue_sinr(uav, ue, channel, rows)
    sel = serving if rows is None else serving[rows]
    with np.errstate(divide="ignore"):
        sinr_db = 10.0 * np.log10(sinr)
    rate = channel.bandwidth_hz / channel.reuse / load[sel] * np.log2(1.0 + sinr) / 1e6
    return {
        "mean_sinr_db": float(sinr_db.mean()),
        "p5_sinr_db": float(np.percentile(sinr_db, 5)),
        "mean_rate_mbps": float(rate.mean()),
        "outage_fraction": float((sinr_db < channel.outage_sinr_db).mean()),
    }


def best_rss_mean(rss_ue_uav: np.ndarray) -> float:
    """Mean over UEs of the max over UAVs of an ``[m, n]`` RSS table (dBm)."""
    return float(np.asarray(rss_ue_uav).max(axis=1).mean())


#: above this many UAVs ``mean_hop_count`` is estimated from this many sources (see
#: :func:`network_metrics`)
HOP_MEAN_EXACT_MAX, HOP_MEAN_SOURCES = 512, 256


def network_metrics(hop_counts) -> dict:
    """Structure of the routing view.

    Parameters
    ----------
    hop_counts : HopCounts (or an ``[n, n]`` table, ``inf`` = no route)

    Returns
    -------
    dict with ``n_components`` (of the graph "i has a route to j or j to i"),
    ``connected_fraction`` (ordered pairs i != j with a route) and ``mean_hop_count`` (over
    pairs with a route; NaN for one UAV).

    Complete tables (``k_max = inf``, e.g. NS-3's) are read as they are. Tables cut at
    ``k_max`` hops are shortest-hop tables of their one-hop graph (the analytic backend's):
    the components come from that graph (``connected_components``), a pair has a route iff it
    shares a component, and the hop counts of the routes longer than ``k_max`` come from a
    breadth-first search over that graph, from every UAV up to
    :data:`HOP_MEAN_EXACT_MAX` UAVs (exact: the same numbers as the complete tables) and from
    :data:`HOP_MEAN_SOURCES` evenly spaced UAVs above (an estimate of the mean).
    """
    hops = HopCounts.coerce(hop_counts)
    n = hops.n
    if hops.complete:
        rows = hops.entry_rows()
        graph = csr_matrix((np.ones(hops.nnz, np.int8), (rows, hops.indices)), shape=(n, n))
        n_comp, _ = connected_components(graph, directed=False)
        reached = hops.nnz
        total, count = hops.hops.sum(), hops.nnz
    else:
        graph = hops.one_hop().csr()  # what the tables are the shortest-hop tables of
        n_comp, label = connected_components(graph, directed=False)
        sizes = np.bincount(label, minlength=n_comp).astype(np.int64)
        reached = int((sizes * (sizes - 1)).sum())
        sources = (np.arange(n) if n <= HOP_MEAN_EXACT_MAX
                   else np.unique(np.linspace(0, n - 1, HOP_MEAN_SOURCES).astype(np.int64)))
        total, count = hop_distance_sums(hops.one_hop(), sources)
    pairs = max(n * (n - 1), 1)
    return {
        "n_components": int(n_comp),
        "connected_fraction": float(reached / pairs) if n > 1 else 1.0,
        "mean_hop_count": float(total / count) if count else float("nan"),
    }


def connectivity_metrics(heard, physical) -> dict:
    """The stage's ``heard_*`` and ``physical_*`` columns (:func:`graph_connectivity` of the
    links heard in the stage and of the physical link graph,
    :func:`~cocogames.models.links.physical_links`); see docs/connectivity.md."""
    h_comp, h_frac = graph_connectivity(heard)
    p_comp, p_frac = graph_connectivity(physical)
    return {"heard_n_components": h_comp, "heard_connected_fraction": h_frac,
            "physical_n_components": p_comp, "physical_connected_fraction": p_frac}


def mean_speed(uav_vel: np.ndarray) -> float:
    """Mean horizontal speed of the UAVs, m/s."""
    return float(np.linalg.norm(np.asarray(uav_vel)[:, :2], axis=1).mean())


def mean_speed_last(metrics: pd.DataFrame, window: float = REST_WINDOW_S) -> float:
    """Mean of the per-stage ``mean_speed`` (m/s) over the stages of the last ``window``
    seconds of a run: those with ``t > t_last - window`` (the last 5 stages of 1 s), so a
    stage exactly ``window`` s before the last is outside."""
    t = metrics["t"]
    tail = metrics[t >= t.iloc[-1] - window + 1e-9]
    return float(tail["mean_speed"].mean())


def at_rest(speed_last_5s, rest_speed: float = 0.5):
    """Whether a swarm ended at rest: its mean UAV speed over the last 5 s of the run
    (``mean_speed_last_5s``, :func:`mean_speed_last`) is below ``rest_speed`` m/s
    (``[summary] rest_speed``, default 0.5). Elementwise over arrays and Series."""
    return speed_last_5s < rest_speed


def settled(speed_last_5s, rss_gain_db, rest_speed: float = 0.5,
            settled_gain_db: float = 4.0):
    """Whether a swarm settled: it ended :func:`at_rest` and its RSS gain (final minus
    initial average UE RSS, ``rss_gain_db``) is at least ``settled_gain_db`` dB
    (``[summary] settled_gain_db``, default 4). Elementwise over arrays and Series."""
    return at_rest(speed_last_5s, rest_speed) & (rss_gain_db >= settled_gain_db)


def one_hop_pairs(hop_counts) -> np.ndarray:
    """The routing view's links: pairs ``i < j`` where either routing table has the other one
    hop away, ``[L, 2]`` int32, row-major (the links behind ``connected_fraction`` and the
    neighbourhoods)."""
    return HopCounts.coerce(hop_counts).one_hop().pairs().astype(np.int32)


def links_frame(t, pairs_per_stage) -> pd.DataFrame:
    """``links.parquet``: one row ``(t, i, j)`` per routing-view link per stage."""
    t = np.asarray(t, dtype=float)
    counts = [len(p) for p in pairs_per_stage]
    pairs = (np.concatenate(pairs_per_stage) if counts and sum(counts)
             else np.zeros((0, 2), dtype=np.int32))
    return pd.DataFrame({"t": np.repeat(t[:len(counts)], counts),
                         "i": pairs[:, 0].astype(np.int32), "j": pairs[:, 1].astype(np.int32)})


#: the columns of ``beliefs.parquet``, in order
BELIEF_COLUMNS = ("t", "i", "j", "age_s", "heard", "hops")


def beliefs_frame(t, per_stage: list) -> pd.DataFrame:
    """``beliefs.parquet``: one row ``(t, i, j, age_s, heard, hops)`` per UAV i and member j of
    its neighbourhood N_i per stage, from per-stage tuples of ``[P]`` arrays ``(i, j, age_s,
    heard, hops)``; ``t`` float64 s, ``i, j`` int32, ``age_s`` float64 s (NaN: no belief),
    ``heard`` bool, ``hops`` float32 (``inf``: no route in the routing view's hop limit).

    The columns are filled stage by stage, and each stage's tuple in ``per_stage`` (a list) is
    replaced by views of them as it is copied, so the rows are held once: the frame shares its
    memory with the list, and calling again gives the same frame. A run keeps a row per pair
    and stage (n = 4000 in the city: about 110 000 pairs a stage over 1765 stages, 4 GB), and
    stacking the stages into new arrays beside the old ones, then copying them into the frame,
    held the rows three times at the end of the run (docs/city.md)."""
    t = np.asarray(t, dtype=float)
    counts = np.array([len(p[0]) for p in per_stage], dtype=np.int64)
    ends = np.cumsum(counts)
    dtypes = (np.int32, np.int32, np.float64, np.bool_, np.float32)
    cols = [np.empty(int(ends[-1]) if len(ends) else 0, d) for d in dtypes]
    for k, stage in enumerate(per_stage):
        rows = slice(int(ends[k] - counts[k]), int(ends[k]))
        for col, values in zip(cols, stage, strict=True):
            col[rows] = values
        per_stage[k] = tuple(col[rows] for col in cols)
    return pd.DataFrame({"t": np.repeat(t[:len(counts)], counts), "i": cols[0], "j": cols[1],
                         "age_s": cols[2], "heard": cols[3], "hops": cols[4]},
                        columns=list(BELIEF_COLUMNS), copy=False)


# --- large swarms (issue 24): how far a swarm got and how much of it came to rest
def uavs_at_rest_fraction(trajectory: pd.DataFrame, window: float = REST_WINDOW_S,
                          rest_speed: float = 0.5) -> float:
    """The share of UAVs at rest at the end: those whose own horizontal speed, averaged over
    the stages of the last ``window`` s (as :func:`mean_speed_last`), is below
    ``rest_speed`` m/s. ``trajectory`` has the run's ``t, kind, id, vx, vy`` rows."""
    uav = trajectory[trajectory["kind"] == "uav"]
    t = uav["t"]
    tail = uav[t >= t.max() - window + 1e-9]
    speed = np.hypot(tail["vx"].to_numpy(), tail["vy"].to_numpy())
    per_uav = pd.Series(speed).groupby(tail["id"].to_numpy()).mean()
    return float((per_uav < rest_speed).mean())


def time_to_gain_share(metrics: pd.DataFrame, share: float = 0.9) -> float | None:
    """The first time (s) at which the average UE RSS has made ``share`` of its final gain
    over its start, ``rss(t) - rss(0) >= share * (rss(end) - rss(0))``; None where the final
    gain is not positive."""
    rss = metrics["avg_ue_rss_dbm"].to_numpy()
    gain = rss[-1] - rss[0]
    if not gain > 0:
        return None
    reached = np.flatnonzero(rss - rss[0] >= share * gain)
    return float(metrics["t"].to_numpy()[reached[0]])


def stage_time_split(metrics: pd.DataFrame, t_split: float | None) -> tuple:
    """Median stage time (s) before ``t_split`` (the dispersal: until
    :func:`time_to_gain_share`) and from it on; (None, None) without a split."""
    if t_split is None:
        return None, None
    t = metrics["t"].to_numpy()
    st = metrics["stage_time_s"].to_numpy()
    before, after = st[t < t_split], st[t >= t_split]
    return (float(np.median(before)) if before.size else None,
            float(np.median(after)) if after.size else None)
