"""The fast stage-game solver: the same games and answers as :mod:`cocogames.game.stage` +
:func:`cocogames.game.reference.mean_field`, computed with locality and compiled kernels.

The reference path (``StageGame.build`` + ``mean_field``) evaluates every player's RSS field
over every ROI cell and, in ``expected`` mode, sorts the support of the max over all neighbours
at every cell in every update. This module computes the same marginals (to rounding, 1e-9 in
the tests) by three exact reductions:

1. **Locality (the paper's partitioning).** For player p and cell r, bound p's RSS over its
   candidate set, and each neighbour's, from the distance of r to the ball holding the
   candidates (RSS decreases with distance). A cell where p can never beat some neighbour adds
   the same constant to every action of p (``E[max_j Y_j(r)]``) and is dropped: a constant
   cancels in ``softmax``. A cell where p always beats every neighbour contributes p's own
   field, ``sum_r p(r) psi(c_p(a), r)``, precomputed once per game. Only *contested* cells,
   where p's range overlaps a neighbour's, need the expectation of a max, and there only the
   neighbours whose range reaches p's are kept (a neighbour that never exceeds p's own RSS at
   a cell cannot change ``max(own, M)``).
2. **Fixed supports.** Positions do not change during the sweeps, only the marginals, so each
   contested cell's support of the max is sorted once per game and each own action's rank in
   it (``F(u^-)``, ``S(u^-)``) is found once; an update then costs one pass over the support.
   Neighbours' infeasible actions have probability 0 in every marginal the solver builds and
   are left out of the supports.
3. **Sharing.** Predictions, braking points, feasibility, candidate discs and (given the hop
   matrix) the pairwise RSS tables of every UAV pair within k hops are computed once per stage
   (:class:`FastStage`) and shared by all local games that contain them; the ROI's cells,
   weights and tiles once per ROI (:func:`~cocogames.game.horizon.roi_structures`), also
   across the per-UAV tables of network information.
4. **The coverage horizon** (``[game] horizon``, :mod:`cocogames.game.horizon`). A cell
   beyond player p's horizon is dropped for p (class 0, as the reference drops it from p's
   sum), and each game reads only the tiles that meet the box of its members' horizon discs,
   found by index ranges on the global tile grid, so a game costs O(cells within reach), not
   O(R). A crop that keeps every cell is the whole ROI: with no cell beyond any horizon the
   game is computed exactly as without one.

5. **Altitude decisions** (a 3D action set, docs/altitude.md). A member's candidates lie in a
   cylinder (its disc times their altitude interval, :class:`Discs` ``z`` to ``zhi``); the
   bounds take the interval's nearest and farthest height from the receivers. Under the
   air-to-ground UE channel, where distance orders the RSS only at one height, the kernels
   compare equivalent distances (:class:`Candidates`), and each game's horizon is taken at its
   members' largest height gap, as the reference takes it. At a fixed altitude the cylinders
   are discs and nothing else changes.

Constants dropped in (1) shift ``E[M_i]`` by an amount independent of ``a``; the marginals,
the executed actions, the residual and the best-response gap of SPEC §6 are invariant to such
shifts, so :class:`FastResult` reports the same diagnostics as the reference. (The public
``StageGame.expected_payoffs`` stays the reference's, constants included.)

The per-cell loops are compiled with numba (``nogil``); RSS values are computed from
distances in one vectorised numpy natural-log call per array (``log10 x = ln x / ln 10``; on a
machine with AVX-512 numpy's SIMD ``log10`` took 0.9 ns a value against 7 ns in a scalar
compiled loop; on one with AVX2 only, as in docs/speed.md's 2026-12-18 tables, ``log10`` takes
8.2 ns and ``log`` 4.1 ns). Measured (docs/performance.md): one UAV's local stage, |N_i| = 8, 1000
cells, 49 actions, 1.9 ms (``fixed``) and 4.6 ms (``expected``) against 14 ms and 2.0 s on
the reference path.

The kernels take their data as a few named tuples (numba compiles a field access to a struct
read, and a named-tuple argument costs about a microsecond more to dispatch than the same
arrays passed one by one): :class:`Cells` (the ROI), :class:`Tiles` (the cells grouped into
tiles), :class:`Candidates` (the members' evaluated candidates), :class:`Discs` (the balls
the locality bounds use), :class:`Neighbours` (the CSR neighbour lists), :class:`Contested`
(the contested cells and their sorted supports, built complete by
:func:`~cocogames.game.fast.contested.contested_cells`), :class:`Pairs` (the pairwise RSS
tables) and :class:`Payoff` (what a player's expected payoff is made of). :func:`solve_local`
builds them.

The package's modules follow :func:`solve_local`'s call tree: :mod:`.stage` (the stage's shared
work, :class:`FastStage`), :mod:`.classify` (the cells a game reads and their classes),
:mod:`.contested` (the contested cells and their supports), :mod:`.coverage` (the own-only
cells), :mod:`.pairs` (the pairwise tables), :mod:`.mean_field` (the sweeps), over
:mod:`.structures` (the named tuples) and :mod:`.rss` (distances to dBm); :mod:`.solve` holds
:class:`FastSolver` and :func:`solve_local`.
"""

from __future__ import annotations

from .classify import (  # noqa: F401 - the module's names, as before the split
    _beyond_horizon,
    _classify,
    _classify_kernel,
    _classify_tiled,
    _classify_tiled_kernel,
    _disc_tile_bounds,
    _game_cells,
)
from .contested import (  # noqa: F401 - the module's names, as before the split
    _contested,
    _dist,
    _feasible_dist_range,
    _refine,
    _sort_supports,
    contested_cells,
)
from .coverage import (  # noqa: F401 - the module's names, as before the split
    _class_counts,
    _fixed_coverage,
    _horizon_rows,
    _own_coverage,
    _own_distances,
    _own_rows_by_side,
    _subtract_contested,
    _weighted_rows,
)
from .mean_field import (  # noqa: F401 - the module's names, as before the split
    _contested_expectation,
    _mean_field_kernel,
    _payoffs,
    _softmax,
)
from .pairs import (  # noqa: F401 - the module's names, as before the split
    PairCache,
    _pair_distances,
    _pair_store,
    _pair_tables,
)
from .rss import (  # noqa: F401 - the module's names, as before the split
    _to_rss,
)
from .solve import (  # noqa: F401 - the module's names, as before the split
    FastSolver,
    solve_local,
)
from .stage import (  # noqa: F401 - the module's names, as before the split
    FastStage,
)
from .structures import (  # noqa: F401 - the module's names, as before the split
    _EPS_D2,
    Candidates,
    Cells,
    Contested,
    Discs,
    Neighbours,
    Pairs,
    Payoff,
)

__all__ = ["FastSolver", "FastStage", "solve_local"]
