"""The embedded network model: faded links over the log-distance channel, shortest-hop routes.

A link (i, j) exists iff ``psi_R + F >= S`` with one symmetric fading draw per link per stage;
hop counts are shortest-hop paths over that undirected graph, which is what OLSR converges to.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import shortest_path

from cocogames.config.sections import NetworkParams
from cocogames.config.streams import DELIVERY_STREAM, METRIC_STREAM, NETWORK_STREAM, stream
from cocogames.models.channel import (
    DEFAULT_CHANNEL,
    ChannelParams,
    rss_between_dbm,
    sample_fading_db,
    sample_link_fading_db,
)
from cocogames.models.graph import hop_counts_from_links
from cocogames.world.beliefs import Beacons, Deliveries

from .base import NetworkBackend, NetworkState

__all__ = ["AnalyticBackend", "faded_hop_counts", "link_graph"]


def link_graph(uav_pos: np.ndarray, fading_db: np.ndarray | None = None,
               channel: ChannelParams = DEFAULT_CHANNEL) -> np.ndarray:
    """Which UAV pairs can hear each other.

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


def faded_hop_counts(uav_positions, rng: np.random.Generator | None = None,
               channel: ChannelParams = DEFAULT_CHANNEL) -> np.ndarray:
    """Hop counts over one faded realisation of the UAV link graph.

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
    fading = None
    if rng is not None and channel.fading:
        fading = sample_link_fading_db(rng, pos.shape[0], channel)
    return hop_counts_from_links(link_graph(pos, fading, channel))


class AnalyticBackend(NetworkBackend):
    """Routing over sampled faded links (no protocol delay), each link kept ``link_hold`` s
    after it was last heard (the ``[network]`` section; default: :class:`NetworkParams`)."""

    name = "analytic"
    options_section = "network"

    def __init__(self, n_uavs: int, channel: ChannelParams = DEFAULT_CHANNEL, seed: int = 0,
                 stage_period: float = 1.0, link_hold: float | None = None,
                 hop_latency: float | None = None):
        super().__init__(n_uavs, channel, seed, stage_period)
        self._rng = stream(self.seed, NETWORK_STREAM)
        self._metric_rng = stream(self.seed, METRIC_STREAM)
        self.link_hold = float(NetworkParams().link_hold if link_hold is None else link_hold)
        self._last_heard = np.full((self.n_uavs, self.n_uavs), -np.inf)
        self.hop_latency = float(NetworkParams().hop_latency if hop_latency is None
                                 else hop_latency)
        self._msg_rng = stream(self.seed, DELIVERY_STREAM)
        self._routed: np.ndarray | None = None     # the routing view's links, [n, n] bool
        self._pred: np.ndarray | None = None       # shortest-hop predecessors, [n, n] int
        self._pos: np.ndarray | None = None
        self._deferred: list = []                  # rounds sent before the first step
        self._delivered: list[Deliveries] = []

    def step(self, uav_pos: np.ndarray, t: float) -> NetworkState:
        pos = np.asarray(uav_pos, dtype=float)
        fading = sample_link_fading_db(self._rng, pos.shape[0], self.channel)
        links = link_graph(pos, fading, self.channel)
        self._last_heard[links] = t
        routed = (t - self._last_heard) <= self.link_hold + 1e-9
        np.fill_diagonal(routed, False)
        hop_counts, pred = shortest_path(csr_matrix(routed.astype(np.int8)), method="D",
                                         directed=False, unweighted=True,
                                         return_predecessors=True)
        self._routed, self._pred, self._pos = routed, pred, pos
        deferred, self._deferred = self._deferred, []
        for beacons, hop_limit, view in deferred:
            self._route(beacons, hop_limit, hop_counts if view is None else view)
        self._hop_counts = hop_counts
        return NetworkState(hop_counts=hop_counts, links=links)

    carries_messages = True

    def send(self, beacons: Beacons, hop_limit: int) -> None:
        """Route a round of messages over the current routing view (a round sent before the
        first :meth:`step` is routed over that step's view)."""
        if self._routed is None:
            self._deferred.append((beacons, hop_limit, None))
            return
        self._route(beacons, hop_limit, self._hop_counts)

    def _route(self, beacons: Beacons, hop_limit: int, hop_counts: np.ndarray) -> None:
        """Every message along the shortest-hop route of its sender's routing view, one hop at a
        time: a hop succeeds iff that link's faded RSS for this packet (a fresh draw per packet
        per hop) reaches the sensitivity; each hop costs ``hop_latency``. Vectorised over all
        (message, destination) pairs: at most ``hop_limit`` passes."""
        s = beacons.sender.astype(np.int64)
        reach = (hop_counts[s] <= hop_limit) & (np.arange(self.n_uavs)[None, :] != s[:, None])
        msg, dest = np.nonzero(reach)
        src = s[msg]
        ok = np.ones(len(msg), dtype=bool)
        cur = dest.copy()
        hops = np.zeros(len(msg), dtype=np.int64)
        ch, pos = self.channel, self._pos
        active = cur != src
        while active.any():
            a = np.flatnonzero(active)
            prev = self._pred[src[a], cur[a]]
            rss = rss_between_dbm(pos[prev], pos[cur[a]], ch)
            if ch.fading:
                rss = rss + self._msg_rng.normal(0.0, ch.fading_std_db, len(a))
            ok[a] &= rss >= ch.sensitivity_dbm
            hops[a] += 1
            cur[a] = prev
            active = cur != src
        got = np.flatnonzero(ok)
        self._delivered.append((beacons, Deliveries(
            msg[got], dest[got], beacons.send_time[msg[got]] + hops[got] * self.hop_latency,
            sent=len(msg))))

    def receive(self) -> list[tuple[Beacons, Deliveries]]:
        delivered, self._delivered = self._delivered, []
        return delivered

    def ue_rss_faded_dbm(self, uav_pos: np.ndarray, ue_pos: np.ndarray) -> np.ndarray:
        rss = rss_between_dbm(np.asarray(ue_pos)[:, None, :], np.asarray(uav_pos)[None, :, :],
                              self.channel)
        return rss + sample_fading_db(self._metric_rng, rss.shape, self.channel)
