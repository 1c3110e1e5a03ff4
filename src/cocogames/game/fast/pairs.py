"""The pairwise RSS tables of the UAV-to-UAV term: per game, per stage, and kept by content.

Part of :mod:`cocogames.game.fast` (see its notes)."""

from __future__ import annotations

import math
import threading
import weakref

import numpy as np
from numba import njit

from cocogames.config.sections import ChannelParams

from .rss import _to_rss

__all__ = ["PairCache", "PairLease", "cache_tables"]

#: the tables :class:`PairCache` holds per UAV of the swarm, within ``[MIN_TABLES,
#: MAX_TABLES]``: a stage of network information reads a pair's table in every view that
#: holds the same two beliefs, and a cache smaller than a stage's tables evicts them before
#: they are read again (the city preset at n = 1000: 34 600 misses a stage with 16 384 tables,
#: 11 100 with 32 per UAV, 3 100 with 64 and with 128). A miss costs about 36 us (the
#: distances and their logarithms); a table 19 kB with 49 actions, so the bound keeps the
#: store to 1.2 GiB (at n = 4000, 262 144 tables saved 7 % of a stage over 16 384, for
#: 4.7 GiB: docs/speed.md)
TABLES_PER_UAV = 64
MIN_TABLES = 16384
MAX_TABLES = 65536


def cache_tables(n_uavs: int) -> int:
    """The tables a :class:`PairCache` holds for a swarm of ``n_uavs`` UAVs."""
    return int(min(MAX_TABLES, max(MIN_TABLES, TABLES_PER_UAV * int(n_uavs))))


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


class PairLease:
    """Tables lent by :meth:`PairCache.lend`, read in place: pair k's table is
    ``store[slots[k]]``, transposed where ``flip[k]``. Its slots are not reused while the
    lease lives: they are given back when it is garbage-collected."""

    __slots__ = ("store", "slots", "flip", "__weakref__")

    def __init__(self, store: np.ndarray, slots: np.ndarray, flip: np.ndarray):
        self.store = store  #: ``[max_tables, A, A]`` dBm, the cache's own store
        self.slots = slots  #: ``[K]`` int64
        self.flip = flip  #: ``[K]`` bool: the stored table is (pv[k], pu[k])'s


class PairCache:
    """Pairwise RSS tables ``psi(e_u(a), e_v(b))`` ``[A, A]`` dBm kept by content: a table is
    found by the two UAVs' evaluation points ``[A, 3]`` (their bytes, each given a number on
    first sight) and the channel, so it serves every local game (and stage) in which the same
    two beliefs meet, and can never be stale. Tables live in one preallocated store of
    ``max_tables`` slots (19 kB each with 49 actions; pages are touched only when used),
    reused first in, first out, except slots lent (:meth:`lend`) and not yet given back.
    Thread-safe. A table comes out with the same floats whichever game computed it: distances
    are computed element-wise, the transpose is exact, and numpy's ``log`` does not depend on
    an element's position in its array (``tests/test_fast.py`` checks both)."""

    def __init__(self, max_tables: int = 16384):
        self.max_tables = int(max_tables)
        self._lock = threading.Lock()
        self._ids: dict = {}
        self._slot: dict = {}
        self._owner: list = [None] * self.max_tables
        self._store: np.ndarray | None = None
        self._next = 0
        self._pins = np.zeros(self.max_tables, dtype=np.int64)  # leases holding each slot
        self._lent = 0  # tables in leases not given back (at most half the store)
        self._generation = 0  # a reset starts a new one: older leases then hold nothing here
        self.hits = 0
        self.misses = 0

    def resize(self, max_tables: int) -> None:
        """Hold up to ``max_tables`` tables from now on; a new size starts the store afresh
        (tables lent before stay readable)."""
        with self._lock:
            if int(max_tables) != self.max_tables:
                self.max_tables = int(max_tables)
                self._store = None  # the next lookup resets to the new size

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
        self._pins = np.zeros(self.max_tables, dtype=np.int64)
        self._lent = 0
        self._generation += 1

    def _find(self, evalp, pu, pv, ch):
        """Under the lock: ``(ids, slots, flip, missing)`` of the pairs ``(pu[k], pv[k])``:
        each row's content number, each pair's slot (``-1``: missing, listed in
        ``missing``) and whether the stored table is (pv[k], pu[k])'s."""
        A = evalp.shape[1]
        K = len(pu)
        tag = (ch.tx_power_dbm, ch.ref_loss_db, ch.exponent, ch.ref_distance_m)
        rows = [(tag, evalp[u].tobytes()) for u in range(evalp.shape[0])]
        if self._store is None or self._store.shape[1] != A or \
                len(self._ids) > 4 * self.max_tables:
            self._reset(A)
        ids = []
        for row in rows:
            i = self._ids.get(row)
            if i is None:
                i = self._ids[row] = len(self._ids)
            ids.append(i)
        slots = np.empty(K, dtype=np.int64)
        flip = np.zeros(K, dtype=bool)
        missing = []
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
        self.hits += K - len(missing)
        self.misses += len(missing)
        return ids, slots, flip, missing

    def _insert(self, key, table: np.ndarray) -> int:
        """Under the lock: store ``table`` as ``key``'s in the next slot not lent (first in,
        first out), or find it there already; its slot."""
        s = self._slot.get(key)
        if s is not None:
            return s
        s = self._next
        while self._pins[s]:  # at most half the slots are lent
            s = (s + 1) % self.max_tables
        self._next = (s + 1) % self.max_tables
        old = self._owner[s]
        if old is not None:
            self._slot.pop(old, None)
        self._owner[s] = key
        self._slot[key] = s
        self._store[s] = table
        return s

    def _insert_pair(self, a: int, b: int, table: np.ndarray) -> int:
        """Under the lock: :meth:`_insert` the table of the rows numbered ``a``, ``b``
        (``psi(e_a, e_b)``), kept as (min, max)'s: transposed where ``a > b``; its slot."""
        return self._insert((b, a), table.T) if a > b else self._insert((a, b), table)

    @staticmethod
    def _compute(evalp, pu, pv, missing, ch) -> np.ndarray:
        m = np.asarray(missing, dtype=np.int64)
        return _to_rss(_pair_store(evalp, np.asarray(pu, np.int64)[m],
                                   np.asarray(pv, np.int64)[m], ch.ref_distance_m), ch)

    def tables(self, evalp: np.ndarray, pu: np.ndarray, pv: np.ndarray,
               ch: ChannelParams) -> np.ndarray:
        """The tables of the pairs ``(pu[k], pv[k])`` of ``evalp`` ``[n, A, 3]``,
        ``[K, A, A]`` dBm (a copy)."""
        A = evalp.shape[1]
        with self._lock:
            ids, slots, flip, missing = self._find(evalp, pu, pv, ch)
            out = self._store[np.maximum(slots, 0)]
        if missing:
            out[missing] = self._compute(evalp, pu, pv, missing, ch)
        hit = slots >= 0
        if hit.any():
            h = flip & hit
            out[h] = out[h].transpose(0, 2, 1)
        if missing:
            with self._lock:
                if self._store is not None and self._store.shape[1] == A:
                    for k in missing:
                        self._insert_pair(ids[pu[k]], ids[pv[k]], out[k])
        return out

    def lend(self, evalp: np.ndarray, pu: np.ndarray, pv: np.ndarray,
             ch: ChannelParams) -> PairLease | None:
        """The tables of :meth:`tables`, read in place instead of copied (a table is 19 kB
        with 49 actions, and a local game reads hundreds of them): their slots are kept from
        reuse while the lease lives. None when lending would hold more than half the store,
        or the store was reset meanwhile (then call :meth:`tables`)."""
        K = len(pu)
        with self._lock:
            if self._lent + K > self.max_tables // 2:
                return None
            ids, slots, flip, missing = self._find(evalp, pu, pv, ch)
            np.add.at(self._pins, slots[slots >= 0], 1)  # a hit is not reused while read
            generation = self._generation
            self._lent += K
            store = self._store
        if missing:
            fresh = self._compute(evalp, pu, pv, missing, ch)
            with self._lock:
                if generation != self._generation:  # another thread reset the store
                    return None
                for j, k in enumerate(missing):
                    s = self._insert_pair(ids[pu[k]], ids[pv[k]], fresh[j])
                    slots[k] = s
                    self._pins[s] += 1
        lease = PairLease(store, slots, flip)
        weakref.finalize(lease, self._give_back, generation, slots, K)
        return lease

    def _give_back(self, generation: int, slots: np.ndarray, K: int) -> None:
        with self._lock:
            if generation == self._generation:
                np.subtract.at(self._pins, slots, 1)
                self._lent -= K
