"""The named tuples the kernels take (numba compiles a field access to a struct read).

Part of :mod:`cocogames.game.fast` (see its notes)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["Cells", "Candidates", "Discs", "Neighbours", "Contested", "Pairs", "Payoff"]


_EPS_D2 = 1e-9  # m², safety margin on squared-distance comparisons (about 1e-10 dB)


class Cells(NamedTuple):
    """The ROI cells the coverage term sums over, and where their receivers are."""

    xy: np.ndarray  #: ``[R, 2]`` m, the cell centres (C-contiguous)
    w: np.ndarray  #: ``[R]``, the cell weights p(r)
    ue_h: float  #: m, the receivers' (UEs') height


class Candidates(NamedTuple):
    """The local game's members' evaluated candidate points, in player order, and how a
    distance to a receiver is measured (:func:`~cocogames.game.fast.contested._dist`).

    With ``a2g`` (the air-to-ground UE channel with candidates at several altitudes) the
    kernels' "distance" is the *equivalent distance* ``d_eq = d 10^(eta(theta) / 20)``, the
    free-space distance that has the link's mean excess loss ``eta(theta) = eta_NLoS +
    (eta_LoS - eta_NLoS) P_LoS(theta)`` (Al-Hourani's, ``theta`` the elevation angle): the
    RSS is ``T0 - FSPL(d_eq)``, so it falls with ``d_eq`` whatever the heights, which is the
    order the cell classes and supports rest on (the plain distance orders it only at one
    height). Otherwise ``d_eq`` is the 3D distance."""

    pos: np.ndarray  #: ``[P, A, 3]`` m, where each action's payoff is evaluated
    feas: np.ndarray  #: ``[P, A]`` bool, the feasible actions
    coast: int  #: the coasting (zero-acceleration) action
    d0: float  #: m, the channel's reference distance: every distance is clamped to it
    a2g: bool = False  #: equivalent distances (above); the four fields below are read then
    los_a: float = 0.0  #: degrees, Al-Hourani's S-curve ``a``
    los_b: float = 0.0  #: 1/degree, its ``b``
    eta_los: float = 0.0  #: dB, mean excess loss in LoS
    eta_nlos: float = 0.0  #: dB, in NLoS (>= eta_los: the excess falls with the elevation)


class Discs(NamedTuple):
    """One vertical cylinder per member (a horizontal disc times an altitude interval),
    holding the points it may be at: its own candidates (for the bounds on its own RSS) or,
    as a neighbour, its candidates (``expected``) or its coasting point (``fixed``, radius
    1e-9 m). At a fixed altitude ``z == zhi`` (a disc)."""

    x: np.ndarray  #: ``[P]`` m, centre
    y: np.ndarray  #: ``[P]`` m
    z: np.ndarray  #: ``[P]`` m, lowest height
    rho: np.ndarray  #: ``[P]`` m, radius
    zhi: np.ndarray  #: ``[P]`` m, highest height


class Neighbours(NamedTuple):
    """Each member's neighbours in the local game, in CSR form; edge t = (p, idx[t]) for
    ``ptr[p] <= t < ptr[p + 1]``."""

    ptr: np.ndarray  #: ``[P + 1]`` int64
    idx: np.ndarray  #: ``[E]`` int64, local player indices, each row sorted


class Contested(NamedTuple):
    """Every member's contested cells (c indexes them, player by player) and the support of
    the max over the neighbours that matter at each (s indexes the support points, cell by
    cell). Built complete in one place,
    :func:`~cocogames.game.fast.contested.contested_cells`: values in dBm and, in
    ``expected`` mode, each support sorted and ``idx`` filled (the compiled ``_contested``
    inside it computes distances, which ``_to_rss`` turns into dBm in one vectorised call).
    ``sval``, ``snb``, ``sact`` and ``sslot`` are filled, and ``idx`` has rows, in
    ``expected`` mode only (``idx`` is ``[0, A]`` in ``fixed`` mode, which reads ``cstart``,
    ``cw`` and ``ownv``, with ``mcoast``, and the support sizes)."""

    cstart: np.ndarray  #: ``[P + 1]`` int64, player p's cells are ``cstart[p]:cstart[p + 1]``
    cw: np.ndarray  #: ``[C]``, the cell's weight p(r)
    ownv: np.ndarray  #: ``[C, A]`` dBm, the player's own RSS there per action
    sstart: np.ndarray  #: ``[C + 1]`` int64, cell c's support is ``sstart[c]:sstart[c + 1]``
    sval: np.ndarray  #: ``[S]`` dBm, the support values (a kept neighbour's candidates)
    snb: np.ndarray  #: ``[S]`` int64, the neighbour (local index) of each support point
    sact: np.ndarray  #: ``[S]`` int64, its action
    sslot: np.ndarray  #: ``[S]`` int64, its neighbour's slot among the cell's kept ones
    nslot: np.ndarray  #: ``[C]`` int64, the number of neighbours kept at the cell
    idx: np.ndarray  #: ``[C, A]`` int64, support points strictly below ``ownv[c, a]``


class Pairs(NamedTuple):
    """The pairwise RSS tables the UAV-to-UAV term reads, and which one each directed edge t
    of :class:`Neighbours` reads."""

    tables: np.ndarray  #: ``[K, A, A]`` dBm, one per UAV pair (u, v): psi(e_u(a), e_v(b))
    pid: np.ndarray  #: ``[E]`` int64, the table of edge t = (p, j)
    transposed: np.ndarray  #: ``[E]`` bool, that table is (j, p)'s: read it as ``[b, a]``
    #: ``[E]`` bool, the order of edge t's sum over b: outermost (``pw[a] += psi(a, b) q_j(b)``
    #: b by b) or, where False, innermost (``sum_b psi(a, b) q_j(b)`` per a, then added). The
    #: two round differently, so the order is the game's own (its local indices: outermost
    #: for p > j, as the stage's (min, max) tables always were read), never where a shared
    #: cache happens to store the table: the floats then do not depend on the order in which
    #: games fill the cache (threads, Ray workers)
    outer_b: np.ndarray


class Payoff(NamedTuple):
    """What a player's expected payoff is made of, besides :class:`Contested` and
    :class:`Pairs`: ``alpha_a * coverage + alpha_b * pairwise - effort``. ``lin`` is the part
    of the coverage that does not depend on the marginals: the weighted own RSS over the
    own-only cells, plus (``fixed``) ``max(own, coasting neighbours)`` over the contested ones;
    in ``expected`` mode :func:`_contested_expectation` adds the contested cells per update."""

    lin: np.ndarray  #: ``[P, A]`` dBm (weighted sums over cells)
    effort: np.ndarray  #: ``[A]`` dB, the effort penalty per action
    alpha_a: float  #: weight of the coverage term
    alpha_b: float  #: weight of the pairwise term
    expected: bool  #: coverage mode ``expected`` (add the contested cells' E[max])
    #: ``[P]``, each player's factor on its pairwise sum (1, the paper's; 1 / |N_p| with
    #: ``pairwise_norm = "mean"``)
    pair_scale: np.ndarray
