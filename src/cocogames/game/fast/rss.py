"""Distances to dBm in one vectorised numpy call, and the bounds on a member's distances to a
receiver (the cell classes' and the horizon's).

Part of :mod:`cocogames.game.fast` (see its notes)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from cocogames.config.sections import ChannelParams
from cocogames.models.channel import ue_rss_dbm

#: ``1 / ln 10``: ``log10 x = ln x / ln 10``. numpy's natural log costs half its log10 (4.1
#: against 8.2 ns an element on the machine of docs/speed.md), and the RSS tables are most of
#: the fast solver's transcendental calls; the two differ by a few ulp, far inside the
#: solvers' 1e-9 agreement
_INV_LN10 = 1.0 / math.log(10.0)


def _to_rss(d, ch: ChannelParams) -> np.ndarray:
    """dBm from distances already clamped to d0 (``inf`` -> ``-inf``), in place: the
    reference's ``T0 - L0 - 10 n log10(d / d0)`` without its temporaries, through the natural
    log (:data:`_INV_LN10`)."""
    d = np.asarray(d, dtype=float)
    if ch.ref_distance_m != 1.0:
        d /= ch.ref_distance_m
    with np.errstate(divide="ignore"):
        np.log(d, out=d)
    d *= 10.0 * ch.exponent * _INV_LN10
    np.subtract(ch.tx_power_dbm - ch.ref_loss_db, d, out=d)
    return d


def _to_ue_rss(d, ch: ChannelParams, gap: float, eq: bool = False) -> np.ndarray:
    """dBm of UAV-UE links from distances already clamped to d0, in place: :func:`_to_rss`
    with the log-distance UE channel (the same floats), else
    :func:`~cocogames.models.channel.ue_rss_dbm` at the height difference ``gap`` (m). Both
    fall with the distance, which is what the cell classes rest on. ``eq``: the distances are
    equivalent ones (candidates at several altitudes under the air-to-ground channel,
    :class:`~cocogames.game.fast.structures.Candidates`): ``T0 - FSPL(1 m) - 20 log10 d_eq``."""
    if eq:
        d = np.asarray(d, dtype=float)
        with np.errstate(divide="ignore"):
            np.log(d, out=d)
        d *= 20.0 * _INV_LN10
        np.subtract(_eq_constant_dbm(ch), d, out=d)
        return d
    if ch.ue_model == "log_distance":
        return _to_rss(d, ch)
    d = np.asarray(d, dtype=float)
    d[...] = ue_rss_dbm(d, gap, ch)
    return d


def _ue_gap(tables) -> float:
    """The UAVs' height above the UEs (m) of :class:`~cocogames.game.solver.StageTables`. The
    cells' classes compare distances, which order the air-to-ground channel's RSS only at one
    height: with that channel and candidates at several altitudes the kernels compare
    equivalent distances instead (:func:`a2g_fields`), and the gap is not read."""
    z = np.asarray(tables.candidates)[..., 2]
    if z.size == 0:
        return 0.0
    return float(np.abs(z - tables.ue_height).max())


@njit(cache=True, nogil=True, inline="always")
def _dz_range(zlo, zhi, ue_h):
    """Smallest and largest height difference (m) between a point at a height in
    [zlo, zhi] and a receiver at ``ue_h`` (at one height, ``|z - ue_h|`` twice)."""
    near = max(zlo - ue_h, ue_h - zhi, 0.0)
    far = max(abs(zlo - ue_h), abs(zhi - ue_h))
    return near, far


@njit(cache=True, nogil=True, inline="always")
def _excess_db(cand, h, r):
    """Al-Hourani's mean excess loss ``eta(theta)``, dB, at the elevation ``atan2(h, r)``
    (h, r >= 0, m; :func:`~cocogames.models.a2g.al_hourani_loss_db` less the free space)."""
    theta = math.degrees(math.atan2(h, r))
    p = 1.0 / (1.0 + cand.los_a * math.exp(-cand.los_b * (theta - cand.los_a)))
    return cand.eta_nlos + (cand.eta_los - cand.eta_nlos) * p


@njit(cache=True, nogil=True, inline="always")
def _excess_factor2(cand, h, r):
    """``10^(eta(theta) / 10)``: the square of the factor from a distance to the equivalent
    one (:class:`~cocogames.game.fast.structures.Candidates`), at the elevation
    ``atan2(h, r)``."""
    return 10.0 ** (_excess_db(cand, h, r) / 10.0)


@njit(cache=True, nogil=True, inline="always")
def _eq_distance(cand, d, dz):
    """The equivalent distance of a link of (clamped) 3D distance ``d`` and height difference
    ``dz`` (m), at the elevation the reference computes (``atan2(|dz|, sqrt(d² - dz²))``,
    :func:`~cocogames.models.a2g.elevation_deg`)."""
    h = abs(dz)
    r = math.sqrt(max(d * d - h * h, 0.0))
    return d * 10.0 ** (_excess_db(cand, h, r) / 20.0)


@njit(cache=True, nogil=True, inline="always")
def _geo_bounds2(lo, hi, zlo, zhi, ue_h):
    """:func:`_bounds2` of plain 3D distances (the horizon's)."""
    near, far = _dz_range(zlo, zhi, ue_h)
    return lo * lo + near * near, hi * hi + far * far


@njit(cache=True, nogil=True, inline="always")
def _bounds2(cand, lo, hi, zlo, zhi, ue_h):
    """Smallest and largest squared (equivalent, :class:`~cocogames.game.fast.structures.
    Candidates`) distance, m², from a point of a cylinder to a receiver at ``ue_h``, given
    the horizontal distances' range [lo, hi] (m) and the cylinder's heights [zlo, zhi] (m).

    Geometric: ``lo² + dz_near²`` and ``hi² + dz_far²``. Equivalent (``cand.a2g``): the
    distance (clamped to d0) bound times the excess loss bound: a point's elevation is at
    most ``atan2(dz_far, lo)`` (its horizontal distance is at least ``lo``, also after the
    clamp, which only lengthens it) and at least ``atan2(dz_near, max(hi, d0))``, and the
    excess falls with the elevation (``eta_los <= eta_nlos``)."""
    lo2, hi2 = _geo_bounds2(lo, hi, zlo, zhi, ue_h)
    if not cand.a2g:
        return lo2, hi2
    near, far = _dz_range(zlo, zhi, ue_h)
    d02 = cand.d0 * cand.d0
    return (max(lo2, d02) * _excess_factor2(cand, far, lo),
            max(hi2, d02) * _excess_factor2(cand, near, max(hi, cand.d0)))


def _eq_constant_dbm(ch: ChannelParams) -> float:
    """``T0 - FSPL(1 m)``, dBm: the RSS at an equivalent distance of 1 m."""
    from cocogames.models.a2g import free_space_loss_db

    return float(ch.tx_power_dbm - free_space_loss_db(1.0, ch.carrier_hz))


def a2g_fields(ch: ChannelParams) -> dict:
    """The :class:`~cocogames.game.fast.structures.Candidates` fields of equivalent distances
    under the scenario's air-to-ground UE channel."""
    from cocogames.models.a2g import AL_HOURANI_ENVIRONMENTS

    env = AL_HOURANI_ENVIRONMENTS[ch.environment]
    if env.eta_los_db > env.eta_nlos_db:  # every row of Al-Hourani's Table I has LoS <= NLoS
        raise ValueError("the fast solver's bounds need eta_los_db <= eta_nlos_db")
    return dict(a2g=True, los_a=float(env.a), los_b=float(env.b),
                eta_los=float(env.eta_los_db), eta_nlos=float(env.eta_nlos_db))
