"""The fast solver and one local game's solution, over the stage's shared work.

Part of :mod:`cocogames.game.fast` (see its notes)."""

from __future__ import annotations

import numpy as np

from ..horizon import bounded_horizon_m
from ..solver import LocalGame, SolverResult, StageSolver, StageTables
from ..stage import pair_scale
from .classify import _classify_tiled_kernel, _game_cells
from .contested import contested_cells
from .coverage import (
    _fixed_coverage,
    _own_coverage,
    _own_distances,
    _reach_scale_kernel,
    _scale_coverage,
    _weighted_rows,
)
from .mean_field import _mean_field_kernel
from .pairs import PairCache, _pair_tables, cache_tables
from .rss import _to_rss, _to_ue_rss
from .stage import FastStage
from .structures import Candidates, Discs, Neighbours, Pairs, Payoff

__all__ = ["FastSolver", "solve_local"]


class FastSolver(StageSolver):
    """The fast solver: locality, fixed supports and shared tables (see the module notes);
    the same marginals (to rounding) and actions as :class:`~cocogames.game.reference.
    ReferenceSolver`."""

    name = "fast"

    def __init__(self):
        self.pair_cache = PairCache()

    def plan_for(self, n_uavs: int) -> None:
        self.pair_cache.resize(cache_tables(n_uavs))

    def prepare(self, tables: StageTables) -> FastStage:
        return FastStage.build(tables, cache=self.pair_cache)

    def warm_up(self) -> None:
        """The per-game pair tables (used only where a game's pair is missing from the
        stage's shared store, which a small warm-up game may never meet), on a two-player
        game of two actions: the same argument types as in a run."""
        pos = np.zeros((2, 2, 3))
        pos[1, :, 0] = 10.0
        _pair_tables(Candidates(pos, np.ones((2, 2), dtype=bool), 0, 1.0),
                     Neighbours(np.array([0, 1, 2], dtype=np.int64),
                                np.array([1, 0], dtype=np.int64)))

    def solve(self, game: LocalGame, prepared: FastStage | None = None) -> SolverResult:
        if prepared is None or prepared.tables is not game.tables:
            prepared = FastStage.build(game.tables, share_pairs=False)
        return solve_local(prepared, game)


def solve_local(stage: FastStage, game: LocalGame) -> SolverResult:
    """Solve one local game over the stage's shared :class:`FastStage`."""
    import time

    t0 = time.perf_counter()
    tables, params = stage.tables, game.params
    members = game.members
    ch = tables.channel
    nb = Neighbours(*game.neighbour_lists())
    cand = stage.candidates(game)
    cen = stage.centres[members]
    own = Discs(np.ascontiguousarray(cen[:, 0]), np.ascontiguousarray(cen[:, 1]),
                np.ascontiguousarray(cen[:, 2]), np.ascontiguousarray(stage.radii[members]),
                np.ascontiguousarray(stage.zhi[members]))
    horizon = stage.game_horizon(game)
    if params.horizon == "bounded":  # this game's own horizon (docs/horizon-bound.md)
        horizon = bounded_horizon_m(tables.roi, cand.pos, cand.feas, cand.coast, nb.ptr,
                                    nb.idx, params, tables.ue_height, ch)
    cells, tiles = _game_cells(stage, own, tables.ue_height, horizon)
    expected = params.coverage == "expected"
    if expected:  # as a neighbour, a member is its cylinder of candidates ...
        nbd = own
    else:  # ... or, in fixed mode, its coasting point
        cp = cand.pos[:, tables.coast_action, :]
        cz = np.ascontiguousarray(cp[:, 2])
        nbd = Discs(np.ascontiguousarray(cp[:, 0]), np.ascontiguousarray(cp[:, 1]), cz,
                    np.full(len(members), 1e-9), cz)
    cls = _classify_tiled_kernel(cells, tiles, own, nb, nbd, cand, horizon ** 2)
    con, mcoast = contested_cells(cls, cells, cand, own, nb, nbd, expected, ch, stage.ue_gap,
                                  stage.eq)
    if tiles is stage.tiles:  # the whole ROI: sum the own-only cells
        d_own, owner, cell = _own_distances(cls, cells, cand)
        lin = _weighted_rows(_to_ue_rss(d_own, ch, stage.ue_gap, stage.eq), owner, cell,
                             cells.w, len(members))
    else:  # cropped to the horizon: the cheaper side per player (_own_coverage)
        lin = _own_coverage(stage, cls, cells, cand, own, con, horizon)
    if not expected:
        lin = _fixed_coverage(lin, con, mcoast)
    if params.coverage_norm == "reach":  # each player's weights over its own reach
        lin, con = _scale_coverage(lin, con, _reach_scale_kernel(cls, cells.w,
                                                                 len(stage.cells)))
    if tables.energy is not None:  # alpha_a (lin - E / alpha_a) = alpha_a lin - E
        lin = lin - tables.energy[members] / float(params.alpha_a)
    # pairwise tables: the stage's shared store, or one per directed edge of this game
    E = len(nb.idx)
    pairs = None
    if stage.pair_id is not None and E:
        gp = members[np.repeat(np.arange(len(members)), np.diff(nb.ptr))]
        gq = members[nb.idx]
        pid = stage.pair_id[gp, gq].astype(np.int64)
        if (pid >= 0).all():
            outer = gp > gq  # the table is (min, max)'s, unless the stage stores it flipped
            flip = outer ^ stage.pair_flip[gp, gq] if stage.pair_flip is not None else outer
            pairs = Pairs(stage.pairs, pid, flip, outer)
    if pairs is None:
        none = np.zeros(E, dtype=bool)
        pairs = Pairs(_to_rss(_pair_tables(cand, nb), ch), np.arange(E, dtype=np.int64),
                      none, none)
    scale = pair_scale(np.diff(nb.ptr), params.pairwise_norm or "sum")
    pay = Payoff(lin, tables.effort, float(params.alpha_a), float(params.alpha_b), expected,
                 np.ones(len(members)) if scale is None else scale)
    t1 = time.perf_counter()
    pinned, pinned_q = game.pins()
    q, sweeps, converged, expected_payoffs = _mean_field_kernel(
        pay, cand.feas, nb, pairs, con, float(params.tol), int(params.max_sweeps), pinned,
        pinned_q)
    t2 = time.perf_counter()
    return StageSolver.finish(game, q, expected_payoffs, sweeps, converged, t1 - t0, t2 - t1,
                              n_contested=int(con.cstart[-1]))
