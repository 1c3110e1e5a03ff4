"""What the fast solver computes once per stage and every local game shares.

Part of :mod:`cocogames.game.fast` (see its notes)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cocogames.models.channel import coverage_horizon_m

from ..horizon import TileGrid, Tiles, crop_to_discs, roi_structures
from ..solver import StageTables
from .coverage import _horizon_rows, _weighted_rows
from .pairs import PairCache, PairLease, _pair_store
from .rss import _to_rss, _to_ue_rss, _ue_gap, a2g_fields
from .structures import Candidates, Cells, Discs

__all__ = ["FastStage"]


@dataclass(frozen=True)
class FastStage:
    """What :meth:`FastSolver.prepare` computes once per stage and every local game shares.

    Attributes
    ----------
    tables : StageTables
    centres, radii : ``[n, 3]`` m, ``[n]`` m: a horizontal disc around each UAV's evaluated
        candidates (feasible ones and the coasting one), for the locality bounds; the
        centre's height is the lowest candidate's
    zhi : ``[n]`` m, the highest candidate's height (with ``centres[:, 2]``, the altitude
        interval of a UAV's cylinder; equal at a fixed altitude)
    cells : ``[R, 2]`` m, contiguous; weights : ``[R]``
    tiles : Tiles, the cells grouped into square tiles (:func:`~cocogames.game.horizon.tiles`)
    horizon : m, the coverage horizon (``inf``: none), ``tables.game.horizon_m``
    grid : TileGrid, the cells on the global tile grid, to crop each game's cells to the box
        its members' horizons reach (:func:`~cocogames.game.horizon.crop`)
    pairs, pair_id : the pairwise RSS tables ``[U, A, A]`` dBm of every UAV pair within the
        hop limit (either way) and the id of each ordered pair's table (``-1``: none); a pair
        sits in ~|N_i| local games, so its table is computed once here. The table of (u, v)
        is ``psi(e_min(a), e_max(b))`` of the two ids, or its transpose where ``pair_flip``
        (``[n, n]`` bool; None: nowhere), as when ``pairs`` is a :class:`PairCache`'s store
        read in place (``pair_lease`` holds its slots for as long as this stage lives)
    """

    tables: StageTables
    centres: np.ndarray
    radii: np.ndarray
    cells: np.ndarray
    weights: np.ndarray
    tiles: Tiles
    horizon: float = math.inf
    grid: TileGrid | None = None
    pairs: np.ndarray | None = None
    pair_id: np.ndarray | None = None
    totals: dict | None = None
    ue_gap: float = 0.0  #: m, the UAVs' height above the UEs (the air-to-ground UE channel's)
    zhi: np.ndarray | None = None
    #: the air-to-ground UE channel with candidates at several altitudes: the kernels compare
    #: equivalent distances (:class:`~cocogames.game.fast.structures.Candidates`)
    eq: bool = False
    horizons: dict | None = None  #: per-game horizons (``eq``), by height gap
    pair_flip: np.ndarray | None = None
    pair_lease: PairLease | None = None

    def game_horizon(self, game) -> float:
        """The coverage horizon (m) of a local game: the stage's, or with ``eq`` the one at
        the largest height gap of the members' evaluation points (the reference's,
        :meth:`~cocogames.game.stage.StageGame.from_local`), kept by gap."""
        if not self.eq:
            return self.horizon
        from ..stage import height_gap

        gap = height_gap(game.eval_positions, self.tables.ue_height)
        hit = self.horizons.get(gap)
        if hit is None:
            hit = self.horizons[gap] = coverage_horizon_m(game.params, self.tables.channel,
                                                          gap)
        return hit

    def candidates(self, game) -> Candidates:
        """The :class:`Candidates` of a local game's members (equivalent distances with
        ``eq``)."""
        ch = self.tables.channel
        extra = a2g_fields(ch) if self.eq else {}
        return Candidates(np.ascontiguousarray(game.eval_positions),
                          np.ascontiguousarray(game.feasible), self.tables.coast_action,
                          ch.ref_distance_m, **extra)

    def horizon_total(self, cand: Candidates, own: Discs, p: int,
                      horizon: float | None = None) -> np.ndarray:
        """``sum_r p(r) psi(e_p(a), r)`` over the ROI cells within member p's horizon, ``[A]``
        dBm (infeasible actions: at d0), summed tile by tile over p's own crop, so that it
        depends on p's belief alone; kept per ROI by content (the evaluation points and
        feasibility), shared by every local game of the stage that holds the same belief.
        ``horizon``: the game's (m; default the stage's)."""
        ch, ue_h = self.tables.channel, self.tables.ue_height
        horizon = self.horizon if horizon is None else horizon
        key = (horizon, ue_h, ch, cand.pos[p].tobytes(), cand.feas[p].tobytes())
        hit = self.totals.get(key) if self.totals is not None else None
        if hit is not None:
            return hit
        one = Discs(own.x[p:p + 1], own.y[p:p + 1], own.z[p:p + 1], own.rho[p:p + 1],
                    own.zhi[p:p + 1])
        c1 = cand._replace(pos=np.ascontiguousarray(cand.pos[p:p + 1]),
                           feas=np.ascontiguousarray(cand.feas[p:p + 1]))
        _, xy, w, tl = crop_to_discs(self.grid, self.cells, self.weights, one, ue_h, horizon)
        cl = Cells(xy, w, ue_h)
        d, cell = _horizon_rows(cl, tl, one, c1, horizon ** 2)
        total = _weighted_rows(_to_ue_rss(d, ch, self.ue_gap, self.eq),
                               np.zeros(len(cell), np.int64), cell, w, 1)[0]
        if self.totals is not None:
            self.totals[key] = total
        return total

    @classmethod
    def build(cls, tables: StageTables, share_pairs: bool = True,
              cache: PairCache | None = None) -> FastStage:
        """The stage's shared work; ``cache`` (optional) keeps pairwise tables across builds
        (the per-UAV tables of network information share the pairs of the same beliefs)."""
        evalp = tables.eval_positions
        use = tables.feasible.copy()
        use[:, tables.coast_action] = True
        xy = evalp[..., :2]
        lo = np.where(use[..., None], xy, np.inf).min(axis=1)
        hi = np.where(use[..., None], xy, -np.inf).max(axis=1)
        centre = 0.5 * (lo + hi)
        rad = np.sqrt(np.where(use, ((xy - centre[:, None, :]) ** 2).sum(-1), 0.0).max(axis=1))
        zc = tables.candidates[:, 0, 2]
        z = np.concatenate([evalp[..., 2], tables.candidates[..., 2]], axis=1)
        varying = z.size > 0 and np.ptp(z) > 0.0
        if varying:  # altitude decisions: the cylinder of every UAV's used evaluation points
            zc = np.where(use, evalp[..., 2], np.inf).min(axis=1)
            zhi = np.where(use, evalp[..., 2], -np.inf).max(axis=1)
        else:
            zhi = zc
        centres = np.column_stack([centre, zc])
        cells, weights, tiles, grid, totals = roi_structures(tables.roi)
        pairs = pair_id = flip = lease = None
        if share_pairs:
            hops = tables.hop_counts
            k = tables.game.hop_limit
            near = (hops <= k) | (hops.T <= k)
            pu, pv = np.nonzero(np.triu(near, 1))
            pair_id = np.full(hops.shape, -1, dtype=np.int32)
            evalp = np.ascontiguousarray(evalp)
            ch = tables.channel
            view = cache is not None and len(pu) <= cache.max_tables // 4  # a local view's
            lease = cache.lend(evalp, pu, pv, ch) if view else None
            if lease is not None:  # read in the cache's store, not copied
                pairs = lease.store
                pair_id[pu, pv] = pair_id[pv, pu] = lease.slots
                flip = np.zeros(hops.shape, dtype=bool)
                flip[pu, pv] = flip[pv, pu] = lease.flip
            else:
                pair_id[pu, pv] = pair_id[pv, pu] = np.arange(len(pu), dtype=np.int32)
                pairs = (cache.tables(evalp, pu, pv, ch) if view else
                         _to_rss(_pair_store(evalp, pu.astype(np.int64), pv.astype(np.int64),
                                             ch.ref_distance_m), ch))
        gap = _ue_gap(tables)
        eq = bool(varying and tables.channel.ue_model != "log_distance")
        return cls(tables, centres, rad * (1.0 + 1e-12) + 1e-9, cells, weights, tiles,
                   coverage_horizon_m(tables.game, tables.channel, gap), grid, pairs, pair_id,
                   totals, gap, np.ascontiguousarray(zhi, dtype=float), eq, {} if eq else None,
                   flip, lease)
