"""Hop counts over link graphs: the routing view a network gives a swarm, kept sparse.

:class:`HopCounts` is the one routing-table type: for every UAV i the UAVs j it has a route to
within ``k_max`` hops and the hop count, in CSR form (no ``n x n`` array); :class:`LinkGraph`
is an undirected one-hop graph as its pairs ``i < j``. Both turn into the dense tables of the
small-swarm days (``toarray()``, ``numpy.asarray``) for tests and small runs.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components, dijkstra, reverse_cuthill_mckee
from scipy.spatial import cKDTree

__all__ = ["HopCounts", "LinkGraph", "hop_counts_from_links", "disk_hop_counts",
           "hop_distance_sums", "neighbourhoods", "graph_connectivity"]

#: the most entries of one dense block of search results (rows x n) a search works on
_BLOCK = 1 << 22
#: above this many nodes a bounded search works on local subgraphs, this many sources at once
_LOCAL_MIN, _LOCAL_SOURCES = 512, 256


def _ball(graph: csr_matrix, src: np.ndarray, k: int) -> np.ndarray:
    """The nodes within ``k`` hops of any of ``src``, sorted."""
    mark = np.zeros(graph.shape[0], dtype=bool)
    mark[src] = True
    frontier = src
    for _ in range(k):
        nb = graph[frontier].indices
        nb = nb[~mark[nb]]
        if not len(nb):
            break
        mark[nb] = True
        frontier = _sorted_unique(nb)
    return np.flatnonzero(mark)


def _tile_order(xy: np.ndarray, per_tile: int) -> np.ndarray:
    """The points in order of square tiles of about ``per_tile`` points (row of tiles by row,
    serpentine), so that consecutive points lie close together."""
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    area = max(float(np.prod(np.maximum(hi - lo, 1e-9))), 1e-9)
    side = max(np.sqrt(area * per_tile / len(xy)), 1e-9)
    tx, ty = ((xy - lo) // side).astype(np.int64).T
    tx = np.where(ty % 2 == 1, tx.max() - tx, tx)
    return np.lexsort((tx, ty)).astype(np.int64)


def _sorted_unique(x: np.ndarray) -> np.ndarray:
    x = np.sort(x)
    return x[np.concatenate([[True], x[1:] != x[:-1]])] if len(x) else x


@njit(cache=True, nogil=True)
def _bfs_distance_sums(indptr, indices, sources):  # pragma: no cover - compiled
    """Sum and count of the hop counts from each source to every node it reaches."""
    n = indptr.shape[0] - 1
    dist = np.full(n, -1, np.int64)
    queue = np.empty(n, np.int64)
    total = 0
    count = 0
    for s in sources:
        dist[:] = -1
        dist[s] = 0
        head, tail = 0, 1
        queue[0] = s
        while head < tail:
            u = queue[head]
            head += 1
            du = dist[u] + 1
            for e in range(indptr[u], indptr[u + 1]):
                v = indices[e]
                if dist[v] < 0:
                    dist[v] = du
                    total += du
                    count += 1
                    queue[tail] = v
                    tail += 1
    return total, count


def hop_distance_sums(links: LinkGraph, sources: np.ndarray) -> tuple[int, int]:
    """``(sum, count)`` of the shortest-hop counts from every source to every node it reaches
    (itself excluded), by breadth-first search: O(len(sources) * (n + L)), no ``n x n``."""
    g = links.csr()
    return _bfs_distance_sums(g.indptr.astype(np.int64), g.indices.astype(np.int64),
                              np.asarray(sources, dtype=np.int64))


def _search(graph, src_local, k_max, predecessors, src, ball):
    """One block of sources: ``(rows, cols, hops, preds)`` in global ids, diagonal dropped."""
    out = dijkstra(graph, directed=False, indices=src_local, unweighted=True, limit=k_max,
                   return_predecessors=predecessors)
    dist, pred = out if predecessors else (out, None)
    dist[np.arange(len(src_local)), src_local] = np.inf
    r, c = np.nonzero(np.isfinite(dist))
    glob = (lambda x: x) if ball is None else (lambda x: ball[x])
    p = glob(pred[r, c]) if predecessors else np.zeros(len(r), np.int64)
    return src[r], glob(c), dist[r, c], p


class LinkGraph:
    """An undirected graph on ``n`` nodes without self loops, as its sorted pairs ``i < j``.

    Attributes
    ----------
    n : int
    keys : ``[L]`` int64, sorted ``i * n + j`` of the pairs (``i < j``)
    """

    dtype = np.dtype(bool)

    def __init__(self, n: int, keys: np.ndarray | None = None):
        self.n = int(n)
        self.keys = (np.zeros(0, np.int64) if keys is None
                     else np.asarray(keys, dtype=np.int64))

    @classmethod
    def from_pairs(cls, n: int, i, j) -> LinkGraph:
        """From pairs in any order and orientation (duplicates and self loops dropped)."""
        i, j = np.asarray(i, np.int64), np.asarray(j, np.int64)
        lo, hi = np.minimum(i, j), np.maximum(i, j)
        keep = lo != hi
        return cls(n, np.unique(lo[keep] * n + hi[keep]))

    @classmethod
    def from_dense(cls, links) -> LinkGraph:
        """From an ``[n, n]`` bool matrix (its upper triangle or lower, either counts)."""
        a = np.asarray(links, dtype=bool)
        i, j = np.nonzero(a | a.T)
        return cls.from_pairs(a.shape[0], i, j)

    @classmethod
    def coerce(cls, links) -> LinkGraph:
        return links if isinstance(links, LinkGraph) else cls.from_dense(links)

    @property
    def shape(self) -> tuple[int, int]:
        return (self.n, self.n)

    @property
    def T(self) -> LinkGraph:  # noqa: N802 (numpy's name)
        return self

    def __len__(self) -> int:
        return int(self.keys.shape[0])

    def pairs(self) -> np.ndarray:
        """``[L, 2]`` int64, ``i < j``, sorted (row-major)."""
        return np.column_stack([self.keys // self.n, self.keys % self.n])

    def csr(self) -> csr_matrix:
        """The symmetric ``[n, n]`` int8 adjacency, indices sorted (as ``csr_matrix`` of the
        dense matrix gives)."""
        i, j = self.keys // self.n, self.keys % self.n
        rows, cols = np.concatenate([i, j]), np.concatenate([j, i])
        m = csr_matrix((np.ones(len(rows), np.int8), (rows, cols)), shape=self.shape)
        m.sort_indices()
        return m

    def toarray(self) -> np.ndarray:
        out = np.zeros(self.shape, dtype=bool)
        i, j = self.keys // self.n, self.keys % self.n
        out[i, j] = out[j, i] = True
        return out

    def __array__(self, dtype=None, copy=None):
        a = self.toarray()
        return a if dtype is None else a.astype(dtype)

    def __getitem__(self, ij):
        i, j = ij
        lo, hi = min(int(i), int(j)), max(int(i), int(j))
        k = lo * self.n + hi
        at = np.searchsorted(self.keys, k)
        return bool(lo != hi and at < len(self.keys) and self.keys[at] == k)

    def copy(self) -> LinkGraph:
        return LinkGraph(self.n, self.keys.copy())

    def diagonal(self) -> np.ndarray:
        return np.zeros(self.n, dtype=bool)


class HopCounts:
    """Routing tables: the hop count of i's route to j, for the routes of at most ``k_max`` hops.

    Stored sparsely, row by row (CSR): row i lists the UAVs ``j != i`` i has a route to within
    ``k_max`` hops, in id order, with the hop count (and, from a shortest-hop search, the
    predecessor of j on i's route). Anything not listed is "no route within ``k_max``" (``inf``
    in :meth:`toarray`); ``k_max = inf`` means the tables are complete. The tables need not be
    symmetric (an NS-3 OLSR view is not).

    Attributes
    ----------
    n : int
    indptr : ``[n + 1]`` int64; indices : ``[E]`` int64 (sorted within each row)
    hops : ``[E]`` float64, >= 1
    k_max : float, the largest hop count the tables hold (``inf``: all of them)
    pred : ``[E]`` int64 or None, the predecessor of ``indices[e]`` on its row's route
    """

    def __init__(self, n: int, indptr, indices, hops, k_max: float = np.inf, pred=None):
        self.n = int(n)
        self.indptr = np.asarray(indptr, dtype=np.int64)
        self.indices = np.asarray(indices, dtype=np.int64)
        self.hops = np.asarray(hops, dtype=float)
        self.k_max = float(k_max)
        self.pred = None if pred is None else np.asarray(pred, dtype=np.int64)
        self._keys: np.ndarray | None = None

    # --- construction -----------------------------------------------------------------------

    @classmethod
    def empty(cls, n: int) -> HopCounts:
        z = np.zeros(0, np.int64)
        return cls(n, np.zeros(n + 1, np.int64), z, np.zeros(0))

    @classmethod
    def from_entries(cls, n: int, rows, cols, hops, k_max: float = np.inf,
                     pred=None) -> HopCounts:
        """From entries ``(rows[e], cols[e], hops[e])`` sorted by ``(row, col)``, no diagonal."""
        rows = np.asarray(rows, np.int64)
        indptr = np.zeros(n + 1, np.int64)
        np.cumsum(np.bincount(rows, minlength=n), out=indptr[1:])
        return cls(n, indptr, cols, hops, k_max, pred)

    @classmethod
    def from_dense(cls, hop_counts, k_max: float = np.inf) -> HopCounts:
        """From an ``[n, n]`` table (0 on the diagonal, ``inf`` = no route); entries above
        ``k_max`` are dropped."""
        h = np.asarray(hop_counts, dtype=float)
        n = h.shape[0]
        keep = (h <= k_max) & np.isfinite(h)
        np.fill_diagonal(keep, False)
        rows, cols = np.nonzero(keep)
        return cls.from_entries(n, rows, cols, h[rows, cols], k_max)

    @classmethod
    def coerce(cls, hop_counts) -> HopCounts:
        return hop_counts if isinstance(hop_counts, HopCounts) else cls.from_dense(hop_counts)

    @classmethod
    def from_links(cls, links, k_max: float = np.inf, predecessors: bool = False,
                   positions: np.ndarray | None = None) -> HopCounts:
        """Shortest-hop tables over an undirected graph, routes of at most ``k_max`` hops.

        ``links``: a :class:`LinkGraph`, a ``csr_matrix`` adjacency or an ``[n, n]`` bool
        matrix. The search is scipy's Dijkstra with unit weights and ``limit = k_max``, from
        blocks of sources (never an ``n x n`` block at large n). It settles the nodes in the same
        order as the unbounded search up to the first node more than ``k_max - 1`` hops away,
        so every hop count and predecessor it returns is the unbounded search's.
        ``positions`` (``[n, >=2]``, optional) only groups the sources into compact tiles (the
        blocks' subgraphs stay small); without them, reverse Cuthill-McKee order groups them.
        """
        if isinstance(links, LinkGraph):
            graph = links.csr()
        elif isinstance(links, csr_matrix):
            graph = links
        else:
            graph = csr_matrix(np.asarray(links, dtype=bool).astype(np.int8))
        n = graph.shape[0]
        parts = []
        if np.isfinite(k_max) and n > _LOCAL_MIN:
            # blocks of nearby sources (reverse Cuthill-McKee order), each searched on the
            # subgraph induced by the nodes within k_max hops of the block: relabelling that
            # keeps the node order keeps every neighbour list's order, so the search settles
            # the same nodes in the same order as on the whole graph
            order = (_tile_order(np.asarray(positions, dtype=float)[:, :2], _LOCAL_SOURCES)
                     if positions is not None
                     else reverse_cuthill_mckee(graph, symmetric_mode=True).astype(np.int64))
            for lo in range(0, n, _LOCAL_SOURCES):
                src = np.sort(order[lo:lo + _LOCAL_SOURCES])
                ball = _ball(graph, src, int(k_max))
                sub = graph[ball][:, ball].tocsr()
                sub.sort_indices()
                parts.append(_search(sub, np.searchsorted(ball, src), k_max, predecessors,
                                     src, ball))
        else:
            block = max(1, _BLOCK // max(n, 1))
            ident = np.arange(n, dtype=np.int64)
            for lo in range(0, n, block):
                src = ident[lo:lo + block]
                parts.append(_search(graph, src, k_max, predecessors, src, None))
        rows, cols, hops, preds = (np.concatenate([p[t] for p in parts]) if parts else
                                   np.zeros(0) for t in range(4))
        order = np.lexsort((cols, rows))
        return cls.from_entries(n, rows[order].astype(np.int64), cols[order].astype(np.int64),
                                hops[order].astype(float), k_max,
                                preds[order].astype(np.int64) if predecessors else None)

    # --- reading ----------------------------------------------------------------------------

    @property
    def shape(self) -> tuple[int, int]:
        return (self.n, self.n)

    @property
    def complete(self) -> bool:
        """Whether every route is listed (``k_max`` is infinite)."""
        return not np.isfinite(self.k_max)

    @property
    def nnz(self) -> int:
        return int(self.indices.shape[0])

    def entry_rows(self) -> np.ndarray:
        """``[E]`` int64, the row of every entry."""
        return np.repeat(np.arange(self.n, dtype=np.int64), np.diff(self.indptr))

    @property
    def keys(self) -> np.ndarray:
        """``[E]`` int64, ``row * n + col`` of every entry (sorted)."""
        if self._keys is None:
            self._keys = self.entry_rows() * self.n + self.indices
        return self._keys

    def row(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """``(ids, hops)``: the UAVs i has a route to (id order) and their hop counts."""
        sl = slice(int(self.indptr[i]), int(self.indptr[i + 1]))
        return self.indices[sl], self.hops[sl]

    def entry_index(self, rows, cols) -> np.ndarray:
        """Entry of each ``(rows[t], cols[t])``, -1 where there is none."""
        keys = np.asarray(rows, np.int64) * self.n + np.asarray(cols, np.int64)
        if not self.nnz:
            return np.full(keys.shape, -1, np.int64)
        at = np.minimum(np.searchsorted(self.keys, keys), self.nnz - 1)
        return np.where(self.keys[at] == keys, at, -1)

    def lookup(self, rows, cols) -> np.ndarray:
        """Hop counts of the pairs ``(rows[t], cols[t])``: 0 where ``row == col``, ``inf``
        where there is no listed route (broadcasting ``rows`` against ``cols``)."""
        rows, cols = np.broadcast_arrays(np.asarray(rows, np.int64), np.asarray(cols, np.int64))
        at = self.entry_index(rows, cols)
        out = np.where(at >= 0, self.hops[np.maximum(at, 0)] if self.nnz else np.inf, np.inf)
        return np.where(rows == cols, 0.0, out)

    def dense_row(self, i: int) -> np.ndarray:
        """``[n]`` float: i's hop count to every UAV (0 for i, ``inf`` where unlisted)."""
        out = np.full(self.n, np.inf)
        ids, hops = self.row(i)
        out[ids] = hops
        out[i] = 0.0
        return out

    def __getitem__(self, key):
        """``h[i]`` (a dense row), ``h[i, j]`` (a number) or ``h[i, ids]`` (an array); an
        array key (e.g. a mask) indexes :meth:`toarray` (small n)."""
        if isinstance(key, np.ndarray) and key.ndim > 0:
            return self.toarray()[key]
        if isinstance(key, tuple):
            i, j = key
            out = self.lookup(i, j)
            return float(out) if np.ndim(out) == 0 else out
        return self.dense_row(int(key))

    def limited(self, k: float) -> HopCounts:
        """The same tables cut to routes of at most ``k`` hops."""
        if k >= self.k_max:
            return self
        keep = self.hops <= k
        return HopCounts.from_entries(self.n, self.entry_rows()[keep], self.indices[keep],
                                      self.hops[keep], k,
                                      None if self.pred is None else self.pred[keep])

    def pairs_within(self, k: float) -> tuple[np.ndarray, np.ndarray]:
        """``(rows, cols)`` of the routes of at most ``k`` hops, row-major."""
        keep = self.hops <= k
        return self.entry_rows()[keep], self.indices[keep]

    def one_hop(self) -> LinkGraph:
        """The pairs either of whose tables has the other one hop away."""
        rows, cols = self.pairs_within(1)
        return LinkGraph.from_pairs(self.n, rows, cols)

    def neighbourhoods(self, k: float) -> list[np.ndarray]:
        """``N_i = {j != i : hops(i, j) <= k}`` for every i, sorted int64 arrays."""
        if k > self.k_max:
            raise ValueError(f"neighbourhoods of {k} hops from tables cut at {self.k_max:g}")
        keep = self.hops <= k
        counts = np.bincount(self.entry_rows()[keep], minlength=self.n)
        ends = np.cumsum(counts)
        return np.split(self.indices[keep], ends[:-1]) if self.n else []

    def toarray(self) -> np.ndarray:
        """``[n, n]`` float: 0 on the diagonal, ``inf`` where no route is listed (small n)."""
        out = np.full(self.shape, np.inf)
        out[self.entry_rows(), self.indices] = self.hops
        np.fill_diagonal(out, 0.0)
        return out

    def __array__(self, dtype=None, copy=None):
        a = self.toarray()
        return a if dtype is None else a.astype(dtype)

    def copy(self) -> HopCounts:
        return HopCounts(self.n, self.indptr.copy(), self.indices.copy(), self.hops.copy(),
                         self.k_max, None if self.pred is None else self.pred.copy())

    def __eq__(self, other):
        if not isinstance(other, HopCounts):
            return NotImplemented
        return (self.n == other.n and self.k_max == other.k_max
                and np.array_equal(self.indptr, other.indptr)
                and np.array_equal(self.indices, other.indices)
                and np.array_equal(self.hops, other.hops))

    __hash__ = None

    def __repr__(self) -> str:
        return f"HopCounts(n={self.n}, entries={self.nnz}, k_max={self.k_max:g})"


@njit(cache=True, nogil=True)
def _hops_up_to(links, k):  # pragma: no cover - compiled
    """Hop counts over the symmetric ``[m, m]`` bool ``links`` by a breadth-first search from
    every node stopped at ``k`` hops: ``[m, m]`` float, ``inf`` beyond ``k``."""
    m = links.shape[0]
    out = np.full((m, m), np.inf)
    frontier = np.empty(m, dtype=np.int64)
    nxt = np.empty(m, dtype=np.int64)
    for s in range(m):
        out[s, s] = 0.0
        frontier[0] = s
        nf = 1
        for h in range(1, k + 1):
            nn = 0
            for f in range(nf):
                u = frontier[f]
                for v in range(m):
                    if links[u, v] and out[s, v] == np.inf:
                        out[s, v] = h
                        nxt[nn] = v
                        nn += 1
            if nn == 0:
                break
            frontier[:nn] = nxt[:nn]
            nf = nn
    return out


def hop_counts_from_links(links: np.ndarray, max_hops: float = np.inf) -> np.ndarray:
    """Shortest-hop counts over an undirected link graph, dense (for small graphs: the local
    games' member sets, tests).

    Parameters
    ----------
    links : ``[n, n]`` bool, symmetric
    max_hops : counts beyond it are ``inf``; a finite limit runs a compiled breadth-first
        search stopped there (what a local game needs: it reads only the counts within its
        hop limit)

    Returns
    -------
    ``[n, n]`` float: hop counts, 0 on the diagonal, ``inf`` where unreachable.
    """
    links = np.asarray(links, dtype=bool)
    if np.isfinite(max_hops):
        return _hops_up_to(np.ascontiguousarray(links), int(max_hops))
    return dijkstra(csr_matrix(links.astype(np.int8)), directed=False, unweighted=True)


def neighbourhoods(hop_counts, hop_limit: int) -> list[np.ndarray]:
    """``N_i = {j != i : hop_counts[i, j] <= hop_limit}`` for every i, as sorted int arrays
    (``hop_counts``: a :class:`HopCounts` or an ``[n, n]`` table)."""
    if isinstance(hop_counts, HopCounts):
        return hop_counts.neighbourhoods(hop_limit)
    hop_counts = np.asarray(hop_counts, dtype=float)
    n = hop_counts.shape[0]
    return [np.flatnonzero((hop_counts[i] <= hop_limit) & (np.arange(n) != i)) for i in range(n)]


def disk_hop_counts(uav_pos: np.ndarray, radius: float,
                    max_hops: float = np.inf) -> HopCounts:
    """Hop counts (up to ``max_hops``) whose 1-hop pairs are exactly the UAVs within ``radius``
    metres (a k-d tree; sparse)."""
    pos = np.asarray(uav_pos, dtype=float)
    if len(pos) <= _DISK_DENSE_MAX:
        return _few_disk_hop_counts(pos, radius, max_hops)
    pairs = cKDTree(pos).query_pairs(radius * (1 + 1e-9) + 1e-9, output_type="ndarray")
    pairs = pairs.reshape(-1, 2)
    d = np.linalg.norm(pos[pairs[:, 0]] - pos[pairs[:, 1]], axis=-1)
    pairs = pairs[d <= radius]
    return HopCounts.from_links(LinkGraph.from_pairs(len(pos), pairs[:, 0], pairs[:, 1]),
                                max_hops)


#: up to this many UAVs (a local disk game's members), :func:`disk_hop_counts` searches the
#: dense matrix: the k-d tree and scipy's sparse search cost about 0.6 ms to set up, most of a
#: small game's (city n = 1000, disk: a quarter of the controller's time)
_DISK_DENSE_MAX = 48


def _few_disk_hop_counts(pos: np.ndarray, radius: float, max_hops: float) -> HopCounts:
    """:func:`disk_hop_counts` of a few UAVs: the same pairs (the same norm of the same
    differences, ``<= radius``) and breadth-first hop counts on the dense ``[m, m]`` graph."""
    m = len(pos)
    a, b = np.triu_indices(m, 1)
    near = np.linalg.norm(pos[a] - pos[b], axis=-1) <= radius
    link = np.zeros((m, m), dtype=bool)
    link[a[near], b[near]] = link[b[near], a[near]] = True
    hops = np.where(np.eye(m, dtype=bool), 0.0, np.inf)
    reach = np.eye(m, dtype=bool)
    k = 0
    while k < max_hops:
        k += 1
        new = (reach.astype(np.int64) @ link > 0) & ~reach
        if not new.any():
            break
        hops[new] = k
        reach |= new
    return HopCounts.from_dense(hops, max_hops)


def graph_connectivity(links) -> tuple[int, float]:
    """``(components, fraction)`` of an undirected graph (a :class:`LinkGraph` or an
    ``[n, n]`` bool matrix): the number of its connected components and the share of the
    unordered node pairs joined by a path, ``sum_c s_c (s_c - 1) / (n (n - 1))`` over the
    component sizes ``s_c`` (1.0 for one node)."""
    graph = LinkGraph.coerce(links)
    n = graph.n
    if n < 2:
        return n, 1.0
    n_comp, label = connected_components(graph.csr(), directed=False)
    sizes = np.bincount(label, minlength=n_comp).astype(np.int64)
    return int(n_comp), float((sizes * (sizes - 1)).sum() / (n * (n - 1)))
