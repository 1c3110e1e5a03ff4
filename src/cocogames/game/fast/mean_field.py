"""The mean-field sweeps over a local game's payoff structures (expected payoffs, softmax).

Part of :mod:`cocogames.game.fast` (see its notes)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def _contested_expectation(p, q, con, out, cdf, part, F):
    """out[a] += sum over p's contested cells (:class:`Contested` ``con``, sorted) of
    p(r) E[max(own[a, r], M_r)] under the marginals q (``[P, A]``); ``cdf``, ``part``
    (longest support) and ``F`` (``[P + 1]``) are scratch."""
    A = con.ownv.shape[1]
    for c in range(con.cstart[p], con.cstart[p + 1]):
        s0, s1 = con.sstart[c], con.sstart[c + 1]
        m = con.nslot[c]
        wr = con.cw[c]
        if s1 == s0:  # no neighbour reaches this cell after all: own only
            for a in range(A):
                out[a] += wr * con.ownv[c, a]
            continue
        for j in range(m):
            F[j] = 0.0
        prev = 0.0
        acc = 0.0
        for t in range(s0, s1):
            F[con.sslot[t]] += q[con.snb[t], con.sact[t]]
            prod = 1.0
            for j in range(m):
                prod *= F[j]
            cdf[t - s0] = prod
            acc += (prod - prev) * con.sval[t]
            part[t - s0] = acc
            prev = prod
        mean_max = acc
        for a in range(A):
            i = con.idx[c, a]
            if i > 0:
                e = con.ownv[c, a] * cdf[i - 1] + (mean_max - part[i - 1])
            else:
                e = mean_max
            out[a] += wr * e


@njit(cache=True, nogil=True)
def _softmax(values, feas, out):
    A = values.shape[0]
    vmax = -np.inf
    for a in range(A):
        if feas[a] and values[a] > vmax:
            vmax = values[a]
    tot = 0.0
    for a in range(A):
        if feas[a]:
            out[a] = math.exp(values[a] - vmax)
            tot += out[a]
        else:
            out[a] = 0.0
    for a in range(A):
        out[a] /= tot


@njit(cache=True, nogil=True)
def _payoffs(p, q, pay, nb, pairs, con, cdf, part, F, with_pairs, out):
    """out[a] = player p's expected payoff of action a (``[A]``, up to a constant) under the
    marginals q (``[P, A]``), from :class:`Payoff` ``pay``, :class:`Neighbours` ``nb``,
    :class:`Pairs` ``pairs`` and :class:`Contested` ``con``; the coverage term only unless
    ``with_pairs`` (then less the effort). ``cdf``, ``part``, ``F``: scratch of
    :func:`_contested_expectation`."""
    A = pay.lin.shape[1]
    cov = np.empty(A)
    for a in range(A):
        cov[a] = pay.lin[p, a]
    if pay.expected:
        _contested_expectation(p, q, con, cov, cdf, part, F)
    for a in range(A):
        out[a] = pay.alpha_a * cov[a]
    if with_pairs:
        pw = np.zeros(A)
        col = np.empty(A)  # scratch: one edge's sums, taken along T's rows
        for t in range(nb.ptr[p], nb.ptr[p + 1]):
            j = nb.idx[t]
            T = pairs.tables[pairs.pid[t]]
            # psi(a, b) is T[a, b], or T[b, a] where the stored table is psi(e_j(b), e_p(a));
            # the order of the sum is the edge's own (Pairs.outer_b), wherever T is stored
            # (each pw[a] and col[a] takes its terms in the order of b whichever loop is
            # outside, so the loops run along T's rows: the same floats, read in order)
            if pairs.outer_b[t]:
                if pairs.transposed[t]:
                    for b in range(A):
                        qb = q[j, b]
                        if qb != 0.0:
                            for a in range(A):
                                pw[a] += T[b, a] * qb
                else:
                    for a in range(A):
                        x = pw[a]
                        for b in range(A):
                            qb = q[j, b]
                            if qb != 0.0:
                                x += T[a, b] * qb
                        pw[a] = x
            elif pairs.transposed[t]:
                for a in range(A):
                    col[a] = 0.0
                for b in range(A):
                    qb = q[j, b]
                    for a in range(A):
                        col[a] += T[b, a] * qb
                for a in range(A):
                    pw[a] += col[a]
            else:
                for a in range(A):
                    acc = 0.0
                    for b in range(A):
                        acc += T[a, b] * q[j, b]
                    pw[a] += acc
        wb = pay.alpha_b * pay.pair_scale[p]  # alpha_b exactly where the factor is 1
        for a in range(A):
            out[a] += wb * pw[a] - pay.effort[a]


@njit(cache=True, nogil=True)
def _mean_field_kernel(pay, feas, nb, pairs, con, tol, max_sweeps, pinned, pinned_q):
    """The mean-field sweeps: starts from the coverage-only logit response to uniform
    (``expected``) or coasting (``fixed``) neighbours, then updates each player in turn
    (Gauss-Seidel) to the softmax of its expected payoffs (:func:`_payoffs`) until the largest
    change of a probability is below ``tol`` or after ``max_sweeps`` sweeps. ``feas``:
    ``[P, A]`` bool. A ``pinned`` ``[P]`` player keeps the marginal ``pinned_q[u]`` throughout
    (one it was told, for negotiation); the others are updated. Returns ``(q [P, A], sweeps,
    converged, E [P, A])``, E the expected payoffs at the final marginals (up to a per-player
    constant), for diagnostics."""
    P, A = pay.lin.shape
    sstart = con.sstart
    maxs = 1
    for c in range(sstart.shape[0] - 1):
        if sstart[c + 1] - sstart[c] > maxs:
            maxs = sstart[c + 1] - sstart[c]
    cdf = np.empty(maxs)
    part = np.empty(maxs)
    F = np.empty(P + 1)
    q = np.zeros((P, A))
    for u in range(P):
        n = 0
        for a in range(A):
            if feas[u, a]:
                n += 1
        for a in range(A):
            q[u, a] = 1.0 / n if feas[u, a] else 0.0
    e = np.empty(A)
    new = np.empty(A)
    q0 = np.zeros((P, A))
    for u in range(P):  # coverage only, neighbours uniform (expected) or coasting (fixed)
        _payoffs(u, q, pay, nb, pairs, con, cdf, part, F, False, e)
        _softmax(e, feas[u], new)
        for a in range(A):
            q0[u, a] = pinned_q[u, a] if pinned[u] else new[a]
    q = q0
    sweeps = 0
    converged = False
    while sweeps < max_sweeps:
        sweeps += 1
        delta = 0.0
        for u in range(P):
            if pinned[u]:
                continue
            _payoffs(u, q, pay, nb, pairs, con, cdf, part, F, True, e)
            _softmax(e, feas[u], new)
            for a in range(A):
                d = abs(new[a] - q[u, a])
                if d > delta:
                    delta = d
                q[u, a] = new[a]
        if delta < tol:
            converged = True
            break
    # expected payoffs at the final marginals (up to a per-player constant), for diagnostics
    E = np.empty((P, A))
    for u in range(P):
        _payoffs(u, q, pay, nb, pairs, con, cdf, part, F, True, e)
        for a in range(A):
            E[u, a] = e[a]
    return q, sweeps, converged, E
