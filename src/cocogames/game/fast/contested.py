"""The contested cells: the exact test per cell, the distances of the supports of the max, and
the sorted supports with each own action's rank.

Part of :mod:`cocogames.game.fast` (see its notes)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .rss import _bounds2, _eq_distance, _to_ue_rss
from .structures import _EPS_D2, Contested

__all__ = ["contested_cells"]


def contested_cells(cls, cells, cand, own, nb, nbd, expected: bool, ch, gap: float = 0.0,
                    eq: bool = False) -> tuple[Contested, np.ndarray]:
    """Every player's contested cells (``cls == 2``) as a complete :class:`Contested`: the
    exact test re-marks in ``cls`` the cells it finds dropped or own-only (0 or 1), the own
    values ``ownv`` are in dBm and, in ``expected`` mode, the supports' values ``sval`` too,
    sorted per cell with each own action's rank in ``idx``. Returns ``(contested, mcoast)``,
    ``mcoast`` ``[C]`` dBm being the nearest coasting neighbour's RSS at each contested cell
    (what ``fixed`` mode reads; unused in ``expected``).

    Call it before summing the own-only cells (it re-marks ``cls``). The dBm are the UE
    channel's (``ch.ue_model``), at the UAVs' height ``gap`` (m) above the UEs (``eq``: from
    equivalent distances, candidates at several altitudes)."""
    con, mcoast = _contested(cls, cells, cand, own, nb, nbd, expected)
    _to_ue_rss(con.ownv, ch, gap, eq)  # in place, like every _to_ue_rss here
    if expected:
        _to_ue_rss(con.sval, ch, gap, eq)
        _sort_supports(con)
    else:
        _to_ue_rss(mcoast, ch, gap, eq)
    return con, mcoast


@njit(cache=True, nogil=True, inline="always")
def _dist(cand, u, a, x, y, ue_h):
    """Distance (clamped to d0) from player u's candidate a to the receiver at (x, y), or its
    equivalent distance (``cand.a2g``, :class:`~cocogames.game.fast.structures.Candidates`)."""
    dx = cand.pos[u, a, 0] - x
    dy = cand.pos[u, a, 1] - y
    dz = cand.pos[u, a, 2] - ue_h
    d = max(math.sqrt(dx * dx + dy * dy + dz * dz), cand.d0)
    if cand.a2g:
        return _eq_distance(cand, d, dz)
    return d


@njit(cache=True, nogil=True, inline="always")
def _feasible_dist_range(cand, u, x, y, ue_h):
    """Nearest and farthest of player u's feasible candidates from the cell (x, y)."""
    lo = np.inf
    hi = 0.0
    for a in range(cand.pos.shape[1]):
        if cand.feas[u, a]:
            d = _dist(cand, u, a, x, y, ue_h)
            lo = min(lo, d)
            hi = max(hi, d)
    return lo, hi


@njit(cache=True, nogil=True, inline="always")
def _refine(p, x, y, ue_h, cand, own, nb, nbd, expected, keep, keepd):
    """Exact test of a cell (x, y) the ball bounds found contested for player p (``own``,
    ``nbd``: the :class:`Discs` of the members and of the members as neighbours).

    Compares exact (clamped) distances, i.e. exact RSS order: returns 0 if some neighbour's
    weakest candidate is at least p's strongest (dropped), else the number of neighbours kept
    in ``keep`` (``[P + 1, 2]`` int64 scratch: rows (neighbour, edge), those whose strongest
    candidate beats p's weakest, less those that never beat the strongest floor; ``keepd``
    ``[P + 1]`` float scratch, their nearest distances, kept so that the second test does not
    recompute them: with equivalent distances a distance costs a few transcendental calls);
    0 kept means
    own only and is returned as -1. Inlined into :func:`_contested` (a call per contested
    cell with the named tuples as arguments costs ~5 % of that kernel).
    """
    own_min, own_max = _feasible_dist_range(cand, p, x, y, ue_h)
    Dp = math.sqrt((x - own.x[p]) ** 2 + (y - own.y[p]) ** 2)
    dmax2_p = _bounds2(cand, 0.0, Dp + own.rho[p], own.z[p], own.zhi[p], ue_h)[1]
    n = 0
    floor_d = np.inf   # min over kept neighbours of their farthest candidate: the floor of M
    floor_q = -1
    for t in range(nb.ptr[p], nb.ptr[p + 1]):
        q = nb.idx[t]
        Dq = math.sqrt((x - nbd.x[q]) ** 2 + (y - nbd.y[q]) ** 2)
        lo = max(Dq - nbd.rho[q], 0.0)
        lo2 = _bounds2(cand, lo, lo, nbd.z[q], nbd.zhi[q], ue_h)[0]
        if not (lo2 < dmax2_p * (1.0 + 1e-12) + _EPS_D2):
            continue  # ball bound: q never reaches p's weakest
        if expected:
            qmin, qmax = _feasible_dist_range(cand, q, x, y, ue_h)
        else:
            qmin = _dist(cand, q, cand.coast, x, y, ue_h)
            qmax = qmin
        if qmax <= own_min:
            return 0  # q's weakest >= p's strongest: max(own, M) = M for every action
        if qmin < own_max:
            keep[n, 0] = q
            keep[n, 1] = t
            keepd[n] = qmin
            n += 1
            if qmax < floor_d:
                floor_d = qmax
                floor_q = q
    if n == 0:
        return -1
    # drop kept neighbours that never beat the floor set by another kept neighbour
    m = 0
    for i in range(n):
        q = keep[i, 0]
        if q != floor_q and keepd[i] >= floor_d:
            continue
        keep[m, 0] = keep[i, 0]
        keep[m, 1] = keep[i, 1]
        m += 1
    return m


@njit(cache=True, nogil=True)
def _contested(cls, cells, cand, own, nb, nbd, expected):
    """The contested cells of every player (``cls == 2``), as a :class:`Contested` of
    distances: own candidates' distances, the neighbours that matter there and their
    candidates' distances (``expected``), and ``mcoast`` (``[C]`` m), the distance of the
    nearest coasting neighbour (``fixed``). Distances are clamped to d0; :func:`_to_rss`
    turns them into dBm in one vectorised call (numpy's natural log, half the cost of its
    log10 or of a compiled scalar log10 loop's). Returns ``(contested, mcoast)``.

    Cells the exact test (:func:`_refine`) finds dropped or own-only are re-marked in
    ``cls`` (0 or 1), so call this before summing the own-only cells."""
    cxy, ue_h, w = cells.xy, cells.ue_h, cells.w
    feas = cand.feas
    P, R = cls.shape
    A = cand.pos.shape[1]
    nfeas = np.zeros(P, dtype=np.int64)
    for u in range(P):
        for a in range(A):
            if feas[u, a]:
                nfeas[u] += 1
    keep = np.empty((P + 1, 2), dtype=np.int64)
    keepd = np.empty(P + 1)
    # pass 1: exact refinement and sizes
    C = 0
    S = 0
    for p in range(P):
        for r in range(R):
            if cls[p, r] != 2:
                continue
            m = _refine(p, cxy[r, 0], cxy[r, 1], ue_h, cand, own, nb, nbd, expected, keep,
                        keepd)
            if m == 0:
                cls[p, r] = 0
            elif m < 0:
                cls[p, r] = 1
            else:
                C += 1
                for i in range(m):
                    S += nfeas[keep[i, 0]] if expected else 1
    cstart = np.zeros(P + 1, dtype=np.int64)
    cw = np.empty(C)
    ownv = np.empty((C, A))
    mcoast = np.full(C, np.inf)
    sstart = np.zeros(C + 1, dtype=np.int64)
    sval = np.empty(S)
    snb = np.empty(S, dtype=np.int64)
    sact = np.empty(S, dtype=np.int64)
    sslot = np.empty(S, dtype=np.int64)
    nslot = np.zeros(C, dtype=np.int64)
    c = 0
    s = 0
    for p in range(P):
        cstart[p] = c
        for r in range(R):
            if cls[p, r] != 2:
                continue
            x, y = cxy[r, 0], cxy[r, 1]
            m = _refine(p, x, y, ue_h, cand, own, nb, nbd, expected, keep,
                        keepd)
            cw[c] = w[r]
            for a in range(A):
                ownv[c, a] = _dist(cand, p, a, x, y, ue_h)
            for i in range(m):
                q = keep[i, 0]
                if expected:
                    for b in range(A):
                        if not feas[q, b]:
                            continue
                        sval[s] = _dist(cand, q, b, x, y, ue_h)
                        snb[s] = q
                        sact[s] = b
                        sslot[s] = i
                        s += 1
                else:
                    v = _dist(cand, q, cand.coast, x, y, ue_h)
                    if v < mcoast[c]:
                        mcoast[c] = v
                    s += 1
            nslot[c] = m
            sstart[c + 1] = s
            c += 1
    cstart[P] = c
    idx = np.empty((C if expected else 0, A), dtype=np.int64)  # filled by _sort_supports
    return Contested(cstart, cw, ownv, sstart, sval, snb, sact, sslot, nslot, idx), mcoast


@njit(cache=True, nogil=True)
def _sort_supports(con):
    """Sort each contested cell's support (of :class:`Contested` ``con``, values in dBm) by
    value, in place, and rank every own value in it, filling ``con.idx`` (``idx[c, a]`` =
    number of support points strictly below ``ownv[c, a]``)."""
    ownv, sstart, sval, idx = con.ownv, con.sstart, con.sval, con.idx
    C, A = ownv.shape
    gaps = np.array([57, 23, 10, 4, 1])
    kmax = 1
    for c in range(C):
        kmax = max(kmax, sstart[c + 1] - sstart[c])
    key = np.empty(kmax)
    perm = np.empty(kmax, dtype=np.int64)
    tmp = np.empty(kmax, dtype=np.int64)
    for c in range(C):
        s0, s1 = sstart[c], sstart[c + 1]
        K = s1 - s0
        if K == 0:
            for a in range(A):
                idx[c, a] = 0
            continue
        for i in range(K):  # Shell sort of (key, perm), Ciura's gaps
            key[i] = sval[s0 + i]
            perm[i] = i
        for g in gaps:
            for i in range(g, K):
                v = key[i]
                pi = perm[i]
                j = i
                while j >= g and key[j - g] > v:
                    key[j] = key[j - g]
                    perm[j] = perm[j - g]
                    j -= g
                key[j] = v
                perm[j] = pi
        for i in range(K):
            sval[s0 + i] = key[i]
        for arr in (con.snb, con.sact, con.sslot):
            for i in range(K):
                tmp[i] = arr[s0 + perm[i]]
            for i in range(K):
                arr[s0 + i] = tmp[i]
        for a in range(A):
            u = ownv[c, a]
            lo, hi = s0, s1
            while lo < hi:  # first support point >= u
                mid = (lo + hi) // 2
                if sval[mid] < u:
                    lo = mid + 1
                else:
                    hi = mid
            idx[c, a] = lo - s0
