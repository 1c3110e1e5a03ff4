"""The coverage terms that do not depend on the marginals: every player's weighted own RSS
over its own-only cells (whole ROI, or cropped to the horizon), and fixed mode's contested
cells against the coasting neighbours.

Part of :mod:`cocogames.game.fast` (see its notes)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from .classify import _beyond_horizon
from .contested import _dist
from .rss import _to_ue_rss
from .structures import Candidates, Cells, Contested, Discs

if TYPE_CHECKING:
    from .stage import FastStage


@njit(cache=True, nogil=True)
def _own_distances(cls, cells, cand):
    """Distances (clamped to d0) from every player's candidates to its own-only cells, as
    ``[n_own, A]`` rows with their player in ``owner`` and cell in ``cell`` (infeasible
    actions: d0)."""
    return _own_rows_by_side(cls, cells, cand, np.ones(cls.shape[0], dtype=cls.dtype))


@njit(cache=True, nogil=True)
def _own_rows_by_side(cls, cells, cand, side):
    """:func:`_own_distances` with a side per player: the rows of its own-only cells
    (``side[p] == 1``) or of its dominated cells within the horizon (``side[p] == 0``, class
    0; :func:`_own_coverage` subtracts them from the player's total)."""
    cxy, ue_h = cells.xy, cells.ue_h
    evalp, feas, d0 = cand.pos, cand.feas, cand.d0  # _dist: distances or equivalent ones
    P, R = cls.shape
    A = evalp.shape[1]
    n = 0
    for p in range(P):
        for r in range(R):
            if cls[p, r] == side[p]:
                n += 1
    d = np.empty((n, A))
    owner = np.empty(n, dtype=np.int64)
    cell = np.empty(n, dtype=np.int64)
    i = 0
    for p in range(P):
        for r in range(R):
            if cls[p, r] != side[p]:
                continue
            owner[i] = p
            cell[i] = r
            for a in range(A):
                if feas[p, a]:
                    d[i, a] = _dist(cand, p, a, cxy[r, 0], cxy[r, 1], ue_h)
                else:
                    d[i, a] = d0
            i += 1
    return d, owner, cell


@njit(cache=True, nogil=True)
def _class_counts(cls, con):
    """Per player: own-only cells, and dominated plus contested cells within the horizon."""
    P, R = cls.shape
    own = np.zeros(P, dtype=np.int64)
    other = np.zeros(P, dtype=np.int64)
    for p in range(P):
        for r in range(R):
            if cls[p, r] == 1:
                own[p] += 1
            elif cls[p, r] == 0:
                other[p] += 1
        other[p] += con.cstart[p + 1] - con.cstart[p]
    return own, other


@njit(cache=True, nogil=True)
def _subtract_contested(lin, con, feas):
    """``lin[p, a] -= sum of cw * ownv[c, a]`` over p's contested cells, feasible a."""
    P, A = lin.shape
    for p in range(P):
        for c in range(con.cstart[p], con.cstart[p + 1]):
            for a in range(A):
                if feas[p, a]:
                    lin[p, a] -= con.cw[c] * con.ownv[c, a]


@njit(cache=True, nogil=True)
def _horizon_rows(cells, tiles, own, cand, hz2):
    """Distances (clamped to d0; d0 for infeasible actions) from the single player of
    ``cand`` to every cell of ``cells`` within its horizon, tile by tile: ``[n, A]`` rows and
    their cells."""
    cxy, ue_h = cells.xy, cells.ue_h
    A = cand.pos.shape[1]
    C = cxy.shape[0]
    d = np.empty((C, A))
    cell = np.empty(C, dtype=np.int64)
    n = 0
    for t in range(tiles.ptr.shape[0] - 1):
        for k in range(tiles.ptr[t], tiles.ptr[t + 1]):
            r = tiles.cells[k]
            x, y = cxy[r, 0], cxy[r, 1]
            if _beyond_horizon(0, x, y, ue_h, own, cand, hz2):
                continue
            cell[n] = r
            for a in range(A):
                d[n, a] = _dist(cand, 0, a, x, y, ue_h) if cand.feas[0, a] else cand.d0
            n += 1
    return d[:n], cell[:n]


@njit(cache=True, nogil=True)
def _weighted_rows(rss, owner, cell, w, P):
    """lin[p, a] = sum of w[cell] * rss[row, a] over p's rows."""
    A = rss.shape[1]
    lin = np.zeros((P, A))
    for i in range(rss.shape[0]):
        p = owner[i]
        wr = w[cell[i]]
        for a in range(A):
            lin[p, a] += wr * rss[i, a]
    return lin


@njit(cache=True, nogil=True)
def _fixed_coverage(lin, con, mcoast):
    """``lin`` (``[P, A]`` dBm sums) plus each contested cell's ``cw * max(own, coasting
    neighbours)`` (:class:`Contested` ``con`` in dBm, ``mcoast`` ``[C]`` dBm): the
    ``fixed``-mode coverage, which does not depend on the marginals."""
    P, A = lin.shape
    out = lin.copy()
    for p in range(P):
        for c in range(con.cstart[p], con.cstart[p + 1]):
            m = mcoast[c]
            for a in range(A):
                v = con.ownv[c, a]
                out[p, a] += con.cw[c] * (v if v > m else m)
    return out


@njit(cache=True, nogil=True)
def _reach_scale_kernel(cls, w, n_roi):
    """Per player: 1 / (the weight of its cells within the horizon, classes 0, 1, 2) of
    ``w``, exactly 1 where those are all ``n_roi`` ROI cells or none
    (``coverage_norm = "reach"``)."""
    P, R = cls.shape
    out = np.ones(P)
    for p in range(P):
        mass = 0.0
        count = 0
        for r in range(R):
            if cls[p, r] >= 0:
                mass += w[r]
                count += 1
        if count < n_roi and mass > 0.0:
            out[p] = 1.0 / mass
    return out


def _scale_coverage(lin: np.ndarray, con: Contested, scale: np.ndarray):
    """``lin`` and the contested cells' weights of each player times its ``scale`` ``[P]``
    (``coverage_norm = "reach"``); unchanged where every factor is 1."""
    if (scale == 1.0).all():
        return lin, con
    per_cell = np.repeat(scale, np.diff(con.cstart))
    return lin * scale[:, None], con._replace(cw=con.cw * per_cell)


def _own_coverage(stage: FastStage, cls, cells: Cells, cand: Candidates, own: Discs,
                  con: Contested, horizon: float | None = None) -> np.ndarray:
    """``lin[p, a]``: player p's weighted own RSS over its own-only cells (class 1), ``[P, A]``
    dBm. A player with more own-only cells than dominated and contested ones within its
    horizon (a member at the edge of the game owns everything out to its horizon) takes its
    total over the cells within its horizon (:meth:`FastStage.horizon_total`, once per
    belief, shared by every game the belief is in) less the dominated (class 0) and
    contested cells: the same sum, to rounding (its terms are summed in another order).
    ``horizon``: the game's (m; default the stage's)."""
    P = cls.shape[0]
    n_own, n_other = _class_counts(cls, con)
    side = np.where(n_other < n_own, 0, 1).astype(np.int8)
    d, owner, cell = _own_rows_by_side(cls, cells, cand, side)
    lin = _weighted_rows(_to_ue_rss(d, stage.tables.channel, stage.ue_gap, stage.eq), owner,
                         cell, cells.w, P)
    flip = np.flatnonzero(side == 0)
    if len(flip):
        sub = np.zeros_like(lin)
        _subtract_contested(sub, con, cand.feas)  # sub = -(contested sums)
        for p in flip:
            lin[p] = stage.horizon_total(cand, own, p, horizon) - lin[p] + sub[p]
    return lin
