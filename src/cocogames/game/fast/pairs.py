"""The pairwise RSS tables of the UAV-to-UAV term: per game, per stage, and kept by content.

Part of :mod:`cocogames.game.fast` (see its notes)."""

from __future__ import annotations

import math
import threading

import numpy as np
from numba import njit

from cocogames.config.sections import ChannelParams

from .rss import _to_rss

__all__ = ["PairCache"]


@njit(cache=True, nogil=True, inline="always")
def _pair_distances(evalp, u, v, d0, out):
    """``out[a, b] = max(|e_u(a) - e_v(b)|, d0)`` for every action pair of UAVs u and v."""
    A = evalp.shape[1]
    for a in range(A):
        for b in range(A):
            dx = evalp[u, a, 0] - evalp[v, b, 0]
            dy = evalp[u, a, 1] - evalp[v, b, 1]
            dz = evalp[u, a, 2] - evalp[v, b, 2]
            out[a, b] = max(math.sqrt(dx * dx + dy * dy + dz * dz), d0)


@njit(cache=True, nogil=True)
def _pair_tables(cand, nb):
    """Distances |e_p(a) - e_q(b)| (clamped to d0) between the :class:`Candidates` of every
    directed edge t = (p, q) of :class:`Neighbours` ``nb``, ``[E, A, A]`` m, each unordered
    pair computed once (the table of (q, p) is the transpose)."""
    evalp = cand.pos
    P, A = evalp.shape[0], evalp.shape[1]
    E = nb.idx.shape[0]
    pairs = np.empty((E, A, A))
    done = np.full((P, P), -1, dtype=np.int64)
    for p in range(P):
        for t in range(nb.ptr[p], nb.ptr[p + 1]):
            q = nb.idx[t]
            back = done[q, p]
            if back >= 0:
                for a in range(A):
                    for b in range(A):
                        pairs[t, a, b] = pairs[back, b, a]
            else:
                _pair_distances(evalp, p, q, cand.d0, pairs[t])
            done[p, q] = t
    return pairs


@njit(cache=True, nogil=True)
def _pair_store(evalp, pu, pv, d0):
    """Distances |e_u(a) - e_v(b)| (clamped to d0) for the listed UAV pairs, ``[U, A, A]``."""
    A = evalp.shape[1]
    out = np.empty((pu.shape[0], A, A))
    for i in range(pu.shape[0]):
        _pair_distances(evalp, pu[i], pv[i], d0, out[i])
    return out


class PairCache:
    """Pairwise RSS tables ``psi(e_u(a), e_v(b))`` ``[A, A]`` dBm kept by content: a table is
    found by the two UAVs' evaluation points ``[A, 3]`` (their bytes, each given a number on
    first sight) and the channel, so it serves every local game (and stage) in which the same
    two beliefs meet, and can never be stale. Tables live in one preallocated store of
    ``max_tables`` slots (19 kB each with 49 actions; pages are touched only when used),
    reused first in, first out. Thread-safe. A table comes out with the same floats whichever
    game computed it: distances are computed element-wise, the transpose is exact, and
    numpy's ``log`` does not depend on an element's position in its array
    (``tests/test_fast.py`` checks both)."""

    def __init__(self, max_tables: int = 16384):
        self.max_tables = int(max_tables)
        self._lock = threading.Lock()
        self._ids: dict = {}
        self._slot: dict = {}
        self._owner: list = [None] * self.max_tables
        self._store: np.ndarray | None = None
        self._next = 0
        self.hits = 0
        self.misses = 0

    def __getstate__(self):
        # a cache sent to another process (a pool or Ray worker) arrives empty: it is keyed by
        # content, so what it would have held is recomputed there with the same floats
        return {"max_tables": self.max_tables}

    def __setstate__(self, state):
        self.__init__(state["max_tables"])

    def _reset(self, A: int) -> None:
        self._ids.clear()
        self._slot.clear()
        self._owner = [None] * self.max_tables
        self._store = np.empty((self.max_tables, A, A))
        self._next = 0

    def tables(self, evalp: np.ndarray, pu: np.ndarray, pv: np.ndarray,
               ch: ChannelParams) -> np.ndarray:
        """The tables of the pairs ``(pu[k], pv[k])`` of ``evalp`` ``[n, A, 3]``,
        ``[K, A, A]`` dBm."""
        A = evalp.shape[1]
        K = len(pu)
        tag = (ch.tx_power_dbm, ch.ref_loss_db, ch.exponent, ch.ref_distance_m)
        rows = [(tag, evalp[u].tobytes()) for u in range(evalp.shape[0])]
        slots = np.empty(K, dtype=np.int64)
        flip = np.zeros(K, dtype=bool)
        missing = []
        with self._lock:
            if self._store is None or self._store.shape[1] != A or \
                    len(self._ids) > 4 * self.max_tables:
                self._reset(A)
            ids = []
            for row in rows:
                i = self._ids.get(row)
                if i is None:
                    i = self._ids[row] = len(self._ids)
                ids.append(i)
            for k in range(K):
                a, b = ids[pu[k]], ids[pv[k]]
                f = a > b
                flip[k] = f
                t = self._slot.get((b, a) if f else (a, b))
                if t is None:
                    missing.append(k)
                    slots[k] = -1
                else:
                    slots[k] = t
            out = self._store[np.maximum(slots, 0)]
            self.hits += K - len(missing)
            self.misses += len(missing)
        if missing:
            m = np.asarray(missing, dtype=np.int64)
            out[m] = _to_rss(_pair_store(evalp, np.asarray(pu, np.int64)[m],
                                         np.asarray(pv, np.int64)[m], ch.ref_distance_m), ch)
        hit = slots >= 0
        if hit.any():
            h = flip & hit
            out[h] = out[h].transpose(0, 2, 1)
        if missing:
            with self._lock:
                if self._store is not None and self._store.shape[1] == A:
                    for k in missing:
                        a, b = ids[pu[k]], ids[pv[k]]
                        key = (b, a) if a > b else (a, b)
                        if key in self._slot:
                            continue
                        s = self._next
                        self._next = (s + 1) % self.max_tables
                        old = self._owner[s]
                        if old is not None:
                            self._slot.pop(old, None)
                        self._owner[s] = key
                        self._slot[key] = s
                        self._store[s] = out[k].T if a > b else out[k]
        return out
