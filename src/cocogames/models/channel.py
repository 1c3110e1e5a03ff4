"""Wireless channel: log-distance path loss with Gaussian (dB) fading.

The constants are NS-3's defaults (SPEC §1-2), so the embedded model and the NS-3 backend
describe the same channel::

    psi_R(p, q) = T0 - L0 - 10 * n_ple * log10(max(||p - q||, d0))     [dBm]

Sampling is separate from evaluation: :func:`sample_fading_db` and
:func:`sample_link_fading_db` draw realisations from a passed ``numpy.random.Generator``;
everything else is deterministic given the draw.
"""

from __future__ import annotations

import numpy as np

from cocogames.config.sections import DEFAULT_CHANNEL, ChannelParams

__all__ = [
    "ChannelParams",
    "DEFAULT_CHANNEL",
    "expected_rss_dbm",
    "rss_between_dbm",
    "sample_fading_db",
    "sample_link_fading_db",
    "link_cutoff_m",
    "distance_for_rss_m",
]




def expected_rss_dbm(distance_m, params: ChannelParams = DEFAULT_CHANNEL) -> np.ndarray:
    """Expected received signal strength at a distance.

    Parameters
    ----------
    distance_m : array_like, any shape
        Transmitter-receiver distance in metres; values below ``d0`` are floored to ``d0``.
    params : ChannelParams
        Channel constants.

    Returns
    -------
    numpy.ndarray, same shape as ``distance_m``, float64
        ``T0 - L0 - 10 n log10(max(d, d0) / d0)`` in dBm.
    """
    d = np.maximum(np.asarray(distance_m, dtype=float), params.ref_distance_m)
    return (params.tx_power_dbm - params.ref_loss_db
            - 10.0 * params.exponent * np.log10(d / params.ref_distance_m))


def rss_between_dbm(p, q, params: ChannelParams = DEFAULT_CHANNEL) -> np.ndarray:
    """Expected RSS between points, broadcasting over leading axes.

    Parameters
    ----------
    p, q : array_like, ``[..., 3]`` (or ``[..., 2]``), metres
        Points; the last axis is the coordinate axis.

    Returns
    -------
    numpy.ndarray, ``[...]``, dBm
    """
    diff = np.asarray(p, dtype=float) - np.asarray(q, dtype=float)
    return expected_rss_dbm(np.sqrt(np.einsum("...k,...k->...", diff, diff)), params)


def sample_fading_db(rng: np.random.Generator, shape, params: ChannelParams = DEFAULT_CHANNEL
                     ) -> np.ndarray:
    """Draw independent fading terms ``F ~ N(0, fading_var)`` in dB (zeros when fading is off)."""
    if not params.fading or params.fading_var_db2 == 0:
        return np.zeros(shape)
    return rng.normal(0.0, params.fading_std_db, size=shape)


def sample_link_fading_db(rng: np.random.Generator, n: int,
                          params: ChannelParams = DEFAULT_CHANNEL) -> np.ndarray:
    """Draw one symmetric fading realisation for the links of ``n`` nodes.

    Returns
    -------
    numpy.ndarray, ``[n, n]``, dB
        Symmetric, zero diagonal; entry (i, j) is the single draw shared by both directions.
    """
    upper = np.triu(sample_fading_db(rng, (n, n), params), k=1)
    return upper + upper.T


def distance_for_rss_m(rss_dbm, params: ChannelParams = DEFAULT_CHANNEL) -> np.ndarray:
    """The distance at which the expected RSS falls to ``rss_dbm`` (the inverse of
    :func:`expected_rss_dbm`; ``d0`` where even ``d0`` is weaker)."""
    excess = params.tx_power_dbm - params.ref_loss_db - np.asarray(rss_dbm, dtype=float)
    return params.ref_distance_m * 10.0 ** (np.maximum(excess, 0.0) / (10.0 * params.exponent))


def link_cutoff_m(params: ChannelParams = DEFAULT_CHANNEL, sigmas: float = 5.0) -> float:
    """The distance beyond which a link is practically impossible: its expected RSS plus
    ``sigmas`` fading standard deviations falls short of the sensitivity (about 451 m with the
    defaults); without fading, the exact link range (about 51.5 m). No link is possible at any
    distance when even ``d0`` falls short: then 0."""
    margin = sigmas * params.fading_std_db if params.fading and params.fading_var_db2 > 0 else 0.0
    if params.tx_power_dbm - params.ref_loss_db + margin < params.sensitivity_dbm:
        return 0.0
    return float(distance_for_rss_m(params.sensitivity_dbm - margin, params))
