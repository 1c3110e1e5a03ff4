"""The embedded network model: faded links over the log-distance channel, shortest-hop routes.

A link (i, j) exists iff ``psi_R + F >= S`` with one symmetric fading draw per link per stage;
hop counts are shortest-hop paths over that undirected graph, which is what OLSR converges to.
"""

from __future__ import annotations

import numpy as np

from cocogames.config.sections import NetworkParams
from cocogames.config.streams import METRIC_STREAM, NETWORK_STREAM, stream
from cocogames.models.channel import (
    DEFAULT_CHANNEL,
    ChannelParams,
    rss_between_dbm,
    sample_fading_db,
    sample_link_fading_db,
)
from cocogames.models.graph import hop_counts_from_links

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
                 stage_period: float = 1.0, link_hold: float | None = None):
        super().__init__(n_uavs, channel, seed, stage_period)
        self._rng = stream(self.seed, NETWORK_STREAM)
        self._metric_rng = stream(self.seed, METRIC_STREAM)
        self.link_hold = float(NetworkParams().link_hold if link_hold is None else link_hold)
        self._last_heard = np.full((self.n_uavs, self.n_uavs), -np.inf)

    def step(self, uav_pos: np.ndarray, t: float) -> NetworkState:
        pos = np.asarray(uav_pos, dtype=float)
        fading = sample_link_fading_db(self._rng, pos.shape[0], self.channel)
        links = link_graph(pos, fading, self.channel)
        self._last_heard[links] = t
        routed = (t - self._last_heard) <= self.link_hold + 1e-9
        np.fill_diagonal(routed, False)
        return NetworkState(hop_counts=hop_counts_from_links(routed), links=links)

    def ue_rss_faded_dbm(self, uav_pos: np.ndarray, ue_pos: np.ndarray) -> np.ndarray:
        rss = rss_between_dbm(np.asarray(ue_pos)[:, None, :], np.asarray(uav_pos)[None, :, :],
                              self.channel)
        return rss + sample_fading_db(self._metric_rng, rss.shape, self.channel)
