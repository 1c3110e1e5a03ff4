"""Hop counts over link graphs: the routing view a network gives a swarm."""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import shortest_path

__all__ = ["hop_counts_from_links", "neighbourhoods"]


def hop_counts_from_links(links: np.ndarray) -> np.ndarray:
    """Shortest-hop counts over an undirected link graph.

    Parameters
    ----------
    links : ``[n, n]`` bool, symmetric

    Returns
    -------
    ``[n, n]`` float: hop counts, 0 on the diagonal, ``inf`` where unreachable.
    """
    links = np.asarray(links, dtype=bool)
    return shortest_path(csr_matrix(links.astype(np.int8)), method="D", directed=False,
                         unweighted=True)


def neighbourhoods(hop_counts: np.ndarray, hop_limit: int) -> list[np.ndarray]:
    """``N_i = {j != i : hop_counts[i, j] <= hop_limit}`` for every i, as sorted int arrays."""
    hop_counts = np.asarray(hop_counts, dtype=float)
    n = hop_counts.shape[0]
    return [np.flatnonzero((hop_counts[i] <= hop_limit) & (np.arange(n) != i)) for i in range(n)]
