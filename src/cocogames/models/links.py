"""Sampling the UAV link graph and the faded UE metric: pure functions of positions, a channel
and a passed ``numpy.random.Generator`` (the analytic network backend's maths).

A link (i, j) exists iff ``psi_R + F >= S`` with one symmetric fading draw per link per stage.
Nothing is ``n x n`` but the dense helpers for small swarms and tests (:func:`link_graph`,
:func:`faded_hop_counts`): the pairs that can link at all (within 5 fading standard deviations
of the sensitivity, :func:`~cocogames.models.channel.link_cutoff_m`) come from a k-d tree, and
the draws follow the dense ones' order, so a small swarm (every pair within the cutoff) sees
exactly the links of the dense model.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from .channel import (
    DEFAULT_CHANNEL,
    ChannelParams,
    distance_for_rss_m,
    distance_for_ue_rss_m,
    link_cutoff_m,
    rss_between_dbm,
    sample_fading_db,
    ue_link_cutoff_m,
    ue_rss_between_dbm,
)
from .graph import HopCounts, LinkGraph

__all__ = ["link_graph", "candidate_pairs", "sample_links", "best_faded_rss_dbm", "faded_hop_counts",
           "physical_range_m", "physical_links", "lmst_neighbours", "keep_link_actions"]


def link_graph(uav_pos: np.ndarray, fading_db: np.ndarray | None = None,
               channel: ChannelParams = DEFAULT_CHANNEL) -> np.ndarray:
    """Which UAV pairs can hear each other (dense: small swarms and tests; the backend uses
    :func:`sample_links`).

    Parameters
    ----------
    uav_pos : ``[n, 3]``, metres
    fading_db : ``[n, n]`` symmetric dB realisation, or None for the expected channel.

    Returns
    -------
    ``[n, n]`` bool, symmetric, False on the diagonal.
    """
    pos = np.asarray(uav_pos, dtype=float)
    rss = rss_between_dbm(pos[:, None, :], pos[None, :, :], channel)
    if fading_db is not None:
        rss = rss + fading_db
    links = rss >= channel.sensitivity_dbm
    np.fill_diagonal(links, False)
    return links


def candidate_pairs(pos: np.ndarray, radius: float) -> np.ndarray:
    """``[P, 2]`` the pairs ``i < j`` within ``radius`` m (a hair more), sorted row-major."""
    if pos.shape[0] < 2 or radius <= 0:
        return np.zeros((0, 2), np.int64)
    pairs = cKDTree(pos).query_pairs(radius * (1 + 1e-9) + 1e-9, output_type="ndarray")
    n = pos.shape[0]
    keys = np.sort(pairs[:, 0].astype(np.int64) * n + pairs[:, 1])
    return np.column_stack([keys // n, keys % n])


def sample_links(uav_pos: np.ndarray, rng: np.random.Generator | None,
                 channel: ChannelParams = DEFAULT_CHANNEL) -> LinkGraph:
    """One faded realisation of the UAV link graph, sparse.

    Candidates are the pairs within :func:`~cocogames.models.channel.link_cutoff_m` (5 fading
    standard deviations; the exact range without fading), from a k-d tree. The draw is one
    normal per *ordered* candidate pair ``(i, j)``, the diagonal included, in row-major order,
    and the link (i, j) uses the draw of ``(min, max)``: when every pair is a candidate (a
    small swarm) this consumes the stream as ``sample_link_fading_db(rng, n)`` does and gives
    the links of ``link_graph(pos, that draw)`` exactly. ``rng`` None (or no fading): the
    expected channel, no draws.
    """
    pos = np.asarray(uav_pos, dtype=float)
    n = pos.shape[0]
    pairs = candidate_pairs(pos, link_cutoff_m(channel))
    i, j = pairs[:, 0], pairs[:, 1]
    rss = rss_between_dbm(pos[i], pos[j], channel)
    if rng is not None and channel.fading and channel.fading_var_db2 > 0:
        # row i of the ordered candidates: its partners j < i, itself, its partners j > i
        lower = np.bincount(j, minlength=n)
        upper = np.bincount(i, minlength=n)
        row_start = np.concatenate([[0], np.cumsum(lower + upper + 1)[:-1]])
        first_upper = np.concatenate([[0], np.cumsum(upper)[:-1]])  # pairs sorted by (i, j)
        at = row_start[i] + lower[i] + 1 + (np.arange(len(i)) - first_upper[i])
        draws = sample_fading_db(rng, int(row_start[-1] + lower[-1] + upper[-1] + 1) if n
                                 else 0, channel)
        rss = rss + draws[at]
    keep = rss >= channel.sensitivity_dbm
    return LinkGraph(n, i[keep] * n + j[keep])


def best_faded_rss_dbm(uav_pos: np.ndarray, ue_pos: np.ndarray, rng: np.random.Generator | None,
                       channel: ChannelParams = DEFAULT_CHANNEL, sigmas: float = 5.0,
                       first: int = 64, nearest: int = 256) -> np.ndarray:
    """Every UE's best faded RSS over the UAVs, ``[m]`` dBm, from one fading draw per
    candidate (UE, UAV) pair, without the ``[m, n]`` table.

    The candidates come in two rounds, each drawn in row-major (UE, UAV) order: first the
    UE's ``first`` nearest UAVs within :func:`~cocogames.models.channel.link_cutoff_m` (its
    nearest one where none is that close); then, for a UE whose best so far leaves room, every
    further UAV among its ``nearest`` whose expected RSS plus ``sigmas`` standard deviations
    reaches that best (one farther out would need a draw above ``sigmas`` standard deviations
    to win; the cap keeps the metric O(m) for a UE far from a large swarm, which has thousands
    of such UAVs: on the ``scale`` preset's first stage at 10 000 UAVs, 256 against every UAV
    moves the mean by 0.04 dB). When at most ``first`` UAVs fly, all within the cutoff of
    every UE (the paper's swarms), this is ``(rss + sample_fading_db(rng, (m, n))).max(1)``
    exactly, draw for draw.
    """
    uav = np.asarray(uav_pos, dtype=float)
    ue = np.asarray(ue_pos, dtype=float)
    m, n = ue.shape[0], uav.shape[0]
    if m == 0:
        return np.zeros(0)
    tree = cKDTree(uav)
    # the UE links' model (ChannelParams.ue_model); with the air-to-ground one the cutoffs are
    # taken at the largest height difference, where a link at a given distance is strongest
    height = max(uav[:, 2].max() - ue[:, 2].min(), ue[:, 2].max() - uav[:, 2].min())
    r0 = ue_link_cutoff_m(channel, height, sigmas)

    def nearest_k(rows, k, radius):
        """``(keys, farthest)``: the pairs (UE, UAV) of the ``k`` nearest UAVs within
        ``radius`` of each UE of ``rows`` (the nearest always), and the distance beyond which
        a UE's UAVs were left out (inf where none were)."""
        k = min(n, k)
        dist, idx = tree.query(ue[rows], k=k)
        dist, idx = np.asarray(dist).reshape(len(rows), k), np.asarray(idx).reshape(len(rows), k)
        use = dist <= np.asarray(radius, dtype=float).reshape(-1, 1) * (1 + 1e-9)
        use[:, 0] = True
        radius = np.broadcast_to(np.asarray(radius, dtype=float), (len(rows),))
        left = np.where(use[:, -1], np.inf if k == n else dist[:, -1],
                        np.maximum(radius, dist[:, 0]))
        return np.sort((rows[:, None] * n + idx)[use].astype(np.int64)), left

    best = np.full(m, -np.inf)
    fading = rng is not None and channel.fading and channel.fading_var_db2 > 0

    def draw(keys):
        u, a = keys // n, keys % n
        rss = ue_rss_between_dbm(ue[u], uav[a], channel)
        if fading:
            rss = rss + sample_fading_db(rng, len(keys), channel)
        starts = np.flatnonzero(np.concatenate([[True], u[1:] != u[:-1]]))
        best[u[starts]] = np.maximum(best[u[starts]], np.maximum.reduceat(rss, starts))

    rows = np.arange(m, dtype=np.int64)
    keys, left = nearest_k(rows, first, np.full(m, r0))
    draw(keys)
    if fading:
        reach = distance_for_ue_rss_m(best - sigmas * channel.fading_std_db, height, channel)
        more = np.flatnonzero(reach > left * (1 + 1e-9))
        if len(more):
            extra, _ = nearest_k(more, nearest, reach[more])
            at = np.minimum(np.searchsorted(keys, extra), len(keys) - 1)
            extra = extra[keys[at] != extra]                     # not drawn in the first round
            if len(extra):
                draw(extra)
    return best


def faded_hop_counts(uav_positions, rng: np.random.Generator | None = None,
                     channel: ChannelParams = DEFAULT_CHANNEL) -> np.ndarray:
    """Hop counts over one faded realisation of the UAV link graph (dense: small swarms).

    Parameters
    ----------
    uav_positions : ``[n, 3]``, metres
    rng : numpy.random.Generator or None
        Source of the fading draw; None (or ``channel.fading`` False) uses the expected channel.
    channel : ChannelParams

    Returns
    -------
    ``[n, n]`` float: hops, 0 on the diagonal, ``inf`` where unreachable.
    """
    pos = np.asarray(uav_positions, dtype=float)
    links = sample_links(pos, rng if channel.fading else None, channel)
    return HopCounts.from_links(links).toarray()


# --- connectivity (issue 23): the physical link graph and the links a UAV keeps ------------

def physical_range_m(channel: ChannelParams = DEFAULT_CHANNEL, margin_db: float = 0.0) -> float:
    """The distance up to which a UAV link is *physical*: its expected (unfaded) RSS reaches
    the sensitivity plus ``margin_db`` (``[network] physical_margin_db``). At 0 dB a frame over
    such a link gets through with probability 1/2 or more (the fading is a zero-mean normal in
    dB); at ``m`` dB with probability ``Phi(m / sigma)`` or more (0.81 at 5 dB with the
    default 5.66 dB fading). 51.5 m with the defaults at 0 dB; 0 where even ``d0`` falls
    short."""
    if channel.tx_power_dbm - channel.ref_loss_db < channel.sensitivity_dbm + margin_db:
        return 0.0
    return float(distance_for_rss_m(channel.sensitivity_dbm + margin_db, channel))


def physical_links(uav_pos: np.ndarray, channel: ChannelParams = DEFAULT_CHANNEL,
                   margin_db: float = 0.0) -> LinkGraph:
    """The physical UAV link graph: the pairs whose expected (unfaded) RSS reaches the
    sensitivity plus ``margin_db`` dB (:func:`physical_range_m`), from a k-d tree; no draws,
    no hold. Positions ``[n, 3]`` m."""
    pos = np.asarray(uav_pos, dtype=float)
    n = pos.shape[0]
    pairs = candidate_pairs(pos, physical_range_m(channel, margin_db))
    i, j = pairs[:, 0], pairs[:, 1]
    keep = rss_between_dbm(pos[i], pos[j], channel) >= channel.sensitivity_dbm + margin_db
    return LinkGraph(n, i[keep] * n + j[keep])


def lmst_neighbours(pos: np.ndarray, radius: float) -> np.ndarray:
    """Node 0's neighbours in its local minimum spanning tree (Li, Hou and Sha, "Design and
    analysis of an MST-based topology control algorithm", IEEE INFOCOM 2003).

    Node 0 knows the positions ``pos`` ``[K, 3]`` m of itself (row 0) and of the other nodes;
    its *visible neighbourhood* is the nodes within ``radius`` m of it. It builds the minimum
    spanning tree of itself and its visible neighbourhood, edge weights the Euclidean distance
    over every pair within ``radius``, ties broken by the node indices as in the paper (weight
    ``(d, max id, min id)`` lexicographically; here the rows' order), and keeps as neighbours
    the nodes adjacent to it in that tree. Li et al.'s Theorem 1: when every node keeps
    these links, the kept graph connects every pair the radius graph connects.

    Returns
    -------
    ``[L]`` int, rows of ``pos`` (ascending), 0 excluded.
    """
    pos = np.asarray(pos, dtype=float)
    d0 = np.linalg.norm(pos - pos[0], axis=1)
    vis = np.flatnonzero(d0 <= radius)            # includes 0 itself (distance 0)
    if len(vis) < 2:
        return np.zeros(0, np.int64)
    p = pos[vis]
    d = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=2)
    k = len(vis)
    # ties by the indices: add a lexicographic tie-break far below any real difference, so
    # every weight differs and the tree is unique (any MST algorithm finds the same one)
    rank = np.maximum.outer(np.arange(k), np.arange(k)) * k + np.minimum.outer(np.arange(k),
                                                                               np.arange(k))
    w = d * (1.0 + 1e-12) + 1e-9 + rank * 1e-12
    edge = d <= radius                            # the radius graph's edges
    np.fill_diagonal(edge, False)
    return np.sort(vis[_prim_root_neighbours(w, edge)]).astype(np.int64)


def _prim_root_neighbours(w: np.ndarray, edge: np.ndarray) -> np.ndarray:
    """The nodes adjacent to node 0 in the minimum spanning tree of the graph ``edge``
    ``[k, k]`` bool with weights ``w`` (Prim's algorithm grown from node 0: O(k²) in numpy,
    about twenty times faster than scipy's sparse MST on the few nodes of a visible
    neighbourhood; ``tests/test_connectivity.py`` checks it against scipy's)."""
    k = len(w)
    key = np.where(edge[0], w[0], np.inf)
    parent = np.zeros(k, np.int64)
    done = np.zeros(k, bool)
    done[0] = True
    key[0] = np.inf
    for _ in range(k - 1):
        open_key = np.where(done, np.inf, key)
        v = int(np.argmin(open_key))
        if not np.isfinite(open_key[v]):
            break                                 # the rest is not connected to node 0
        done[v] = True
        better = edge[v] & ~done & (w[v] < key)
        key[better] = w[v][better]
        parent[better] = v
    return np.flatnonzero(done & (parent == 0) & (np.arange(k) != 0))


def keep_link_actions(own_points: np.ndarray, feasible: np.ndarray, targets: np.ndarray,
                      reach: float) -> tuple[np.ndarray, int]:
    """Which of a UAV's actions keep the most of its links, each end holding its half.

    A link to neighbour j is *kept* by own action a when the own point after a (``own_points``
    ``[A, 3]`` m; the controller passes braking points) lies within ``reach / 2`` of the
    link's target ``m_j`` (``targets`` ``[K, 3]`` m: the midpoint of the two ends' points
    now). When both ends keep the link this way, whatever each does, their points are within
    ``reach`` of each other (the triangle inequality through ``m_j``). Of the
    ``feasible`` ``[A]`` actions, those that keep the most links stay feasible; where some link
    cannot be kept by any of them, only those of the least total excess distance beyond
    ``reach / 2`` over the links not kept (the UAV turns back toward them); the game's payoff
    picks among what is left.

    Returns
    -------
    feasible : ``[A]`` bool, a subset of ``feasible`` (never empty where ``feasible`` is not)
    kept : int, how many links the remaining actions keep
    """
    feasible = np.asarray(feasible, dtype=bool)
    if len(targets) == 0 or not feasible.any():
        return feasible.copy(), 0
    d = np.linalg.norm(np.asarray(own_points, float)[:, None, :]
                       - np.asarray(targets, float)[None, :, :], axis=2)
    excess = np.maximum(d - 0.5 * reach, 0.0)
    count = (excess == 0.0).sum(axis=1)
    best = int(count[feasible].max())
    keep = feasible & (count == best)
    if best < len(targets):
        total = excess.sum(axis=1)
        keep &= total <= total[keep].min() * (1 + 1e-12) + 1e-12
    return keep, best
