"""Connectivity (issue 23): the physical and heard link graphs beside the routing view, and
keeping the links of each UAV's local minimum spanning tree (docs/connectivity.md).

Oracles: hand-built layouts whose components are known; a link the routing view holds after it
is physically gone; Li, Hou and Sha's theorem (the LMST links of every node connect what the
radius graph connects) and degree bound, checked by brute force on random layouts; the keep
rule against hand-computed distances; a seeded run in one process against the same run without
the option.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.sparse.csgraph import connected_components

from cocogames.config import ConfigError, Scenario
from cocogames.config.sections import DiskParams, GameParams, NetworkParams
from cocogames.controllers.coco import CocoController, DiskController, keep_lmst_links
from cocogames.game import StageTables
from cocogames.models.channel import ChannelParams
from cocogames.models.graph import LinkGraph, graph_connectivity
from cocogames.models.links import (
    keep_link_actions,
    lmst_neighbours,
    physical_links,
    physical_range_m,
)
from cocogames.models.roi import Roi
from cocogames.network.analytic import AnalyticBackend
from cocogames.sim import metrics as M
from cocogames.sim.simulator import simulate

NO_FADING = ChannelParams(fading=False)


def line(n: int, spacing: float, altitude: float = 20.0) -> np.ndarray:
    return np.column_stack([spacing * np.arange(n), np.zeros(n), np.full(n, altitude)])


# --- the metrics -------------------------------------------------------------------------

def test_components_and_fraction_of_hand_built_graphs():
    """Oracle: by hand. 0-1-2 and 3-4 on five nodes: two components, (3*2 + 2*1) / (5*4) =
    0.4 of the pairs joined by a path; no links: five components, 0; a path: one, 1; a single
    node: one, 1.0."""
    assert graph_connectivity(LinkGraph.from_pairs(5, [0, 1, 3], [1, 2, 4])) == (2, 0.4)
    assert graph_connectivity(LinkGraph(5)) == (5, 0.0)
    assert graph_connectivity(LinkGraph.from_pairs(4, [0, 1, 2], [1, 2, 3])) == (1, 1.0)
    assert graph_connectivity(LinkGraph(1)) == (1, 1.0)
    dense = np.zeros((4, 4), bool)
    dense[0, 3] = dense[3, 0] = True
    assert graph_connectivity(dense) == (3, 2 / 12)


def test_physical_range_is_the_sensitivity_distance():
    """Oracle: by hand, d0 10^((T0 - L0 - S - m) / (10 n)) = 10^((16.0206 - 46.6777 + 82) /
    30) = 51.45 m at 0 dB; 10^((51.3429 - 3) / 30) = 40.84 m at 3 dB."""
    ch = ChannelParams()
    assert physical_range_m(ch) == pytest.approx(10 ** (51.3429 / 30), rel=1e-6)
    assert physical_range_m(ch, 3.0) == pytest.approx(10 ** (48.3429 / 30), rel=1e-6)
    assert physical_range_m(ch, 200.0) == 0.0


def test_physical_links_of_a_line_and_a_margin():
    """Oracle: hand distances. UAVs at 0, 50, 103, 150 m: 0-1 (50 m) and 2-3 (47 m) are within
    51.45 m, 1-2 (53 m) is not: two pieces. With a 3 dB margin (40.8 m) none is."""
    pos = np.column_stack([[0.0, 50.0, 103.0, 150.0], np.zeros(4), np.full(4, 20.0)])
    graph = physical_links(pos)
    assert graph.pairs().tolist() == [[0, 1], [2, 3]]
    assert graph_connectivity(graph) == (2, 4 / 12)
    assert len(physical_links(pos, margin_db=3.0)) == 0


def test_a_held_link_counts_in_the_routing_view_and_not_in_the_physical_graph():
    """Oracle: the hold. Two UAVs 20 m apart link; one moves 400 m away (a link there needs a
    fading draw above 4.9 standard deviations). The analytic backend's routing view holds the
    link for link_hold = 6 s, so connected_fraction stays 1 while the physical graph (and this
    stage's draw, the heard graph) has the pair apart."""
    backend = AnalyticBackend(2, ChannelParams(), seed=0)
    near, far = line(2, 20.0), line(2, 400.0)
    state = backend.step(near, 0.0)
    assert state.links[0, 1] and state.heard[0, 1]
    state = backend.step(far, 1.0)
    assert M.network_metrics(state.hop_counts)["connected_fraction"] == 1.0
    row = M.connectivity_metrics(state.heard, physical_links(far))
    assert row == {"heard_n_components": 2, "heard_connected_fraction": 0.0,
                   "physical_n_components": 2, "physical_connected_fraction": 0.0}


def test_run_summary_and_metrics_carry_the_three_graphs(tmp_path):
    """Invariants of a seeded default run (8 s): the metric columns exist and are fractions,
    the summary's shares follow from the per-stage columns, and the CLI-facing fields are in
    summary.json."""
    sc = Scenario(duration=8.0)
    result = simulate(sc)
    m = result.metrics
    for col in ("physical_connected_fraction", "heard_connected_fraction"):
        assert m[col].between(0, 1).all()
    s = result.summary()
    assert s["physical_one_component_share"] == pytest.approx(
        (m["physical_n_components"] == 1).mean())
    assert s["min_physical_connected_fraction"] == m["physical_connected_fraction"].min()
    late = m[m["t"] >= 5.0]
    assert s["physical_connected_throughout"] == bool((late["physical_n_components"] == 1).all())
    # the physical column is a function of the positions: recompute it from the trajectory
    traj = result.trajectory
    for t, want in zip(m["t"], m["physical_connected_fraction"], strict=True):
        pos = traj[(traj["kind"] == "uav") & (traj["t"] == t)].sort_values("id")
        assert graph_connectivity(physical_links(pos[["x", "y", "z"]].to_numpy()))[1] == want
    out = result.write(tmp_path / "run")
    saved = json.loads((out / "summary.json").read_text())
    assert saved["physical_one_component_share"] == s["physical_one_component_share"]


def test_physical_margin_is_validated():
    with pytest.raises(ConfigError, match="network.physical_margin_db"):
        NetworkParams(physical_margin_db=float("nan"))
    with pytest.raises(ConfigError, match="game.keep_connected"):
        GameParams(keep_connected="mst")
    with pytest.raises(ConfigError, match="disk.keep_connected"):
        DiskParams(keep_connected="yes")
    with pytest.raises(ConfigError, match="game.keep_margin_db"):
        GameParams(keep_margin_db=float("inf"))


# --- the LMST --------------------------------------------------------------------------

def test_lmst_of_a_line_keeps_the_nearest_only():
    """Oracle: by hand. On a line 10 m apart every node within 25 m sees two nodes each side
    at most; its local MST is the path, so node 0 keeps 1 only, an inner node its two
    neighbours."""
    pos = line(5, 10.0)
    assert lmst_neighbours(pos, 25.0).tolist() == [1]
    middle = pos[[2, 0, 1, 3, 4]]
    assert sorted(np.array([2, 0, 1, 3, 4])[lmst_neighbours(middle, 25.0)].tolist()) == [1, 3]


@pytest.mark.parametrize("seed", range(6))
def test_lmst_links_of_all_nodes_connect_what_the_radius_graph_connects(seed):
    """Oracle: Li, Hou and Sha (INFOCOM 2003), their connectivity theorems and degree bound
    of 6: the union of every node's LMST links (each computed from the node's own visible
    neighbourhood, G0) and the links both ends keep (G0-, what keep_lmst_links keeps) have
    the same components as the radius graph, by brute force, and no node keeps more than 6."""
    rng = np.random.default_rng(seed)
    n, radius = 40, 30.0
    pos = np.column_stack([rng.uniform(0, 120, (n, 2)), np.full(n, 20.0)])
    d = np.linalg.norm(pos[:, None] - pos[None], axis=2)
    radius_graph = (d <= radius) & ~np.eye(n, dtype=bool)
    kept = np.zeros((n, n), bool)
    directed = np.zeros((n, n), bool)
    for i in range(n):
        order = np.concatenate([[i], np.delete(np.arange(n), i)])
        nb = order[lmst_neighbours(pos[order], radius)]
        assert len(nb) <= 6
        assert radius_graph[i, nb].all()
        kept[i, nb] = kept[nb, i] = True
        directed[i, nb] = True
    _, want = connected_components(radius_graph, directed=False)
    same = want[:, None] == want[None, :]
    _, got = connected_components(kept, directed=False)
    assert np.array_equal(same, got[:, None] == got[None, :])
    _, got = connected_components(directed & directed.T, directed=False)
    assert np.array_equal(same, got[:, None] == got[None, :])


@pytest.mark.parametrize("layout", ["uniform", "grid"])
def test_lmst_tree_is_scipys_minimum_spanning_tree(layout):
    """Oracle: scipy's minimum_spanning_tree on the same visible neighbourhood and tie-broken
    weights (the implementation before Prim's replaced it): node 0's tree neighbours are the
    same on 300 random layouts of distinct points, with exact ties (grid points) and without."""
    from scipy.sparse.csgraph import minimum_spanning_tree

    rng = np.random.default_rng(11)
    for _ in range(300):
        k, radius = int(rng.integers(1, 14)), 30.0
        # distinct points: scipy's dense conversion reads a weight within 1e-8 of 0 as no
        # edge, so it would drop the edge of two coincident nodes (Prim's keeps it)
        cells = np.stack(np.meshgrid(np.arange(5), np.arange(5)), -1).reshape(-1, 2)
        xy = (cells[rng.permutation(len(cells))[:k]] * 10.0 if layout == "grid"
              else rng.uniform(0, 60, (k, 2)))
        pos = np.column_stack([xy, np.full(k, 20.0)])
        vis = np.flatnonzero(np.linalg.norm(pos - pos[0], axis=1) <= radius)
        want = np.zeros(0, np.int64)
        if len(vis) >= 2:
            p = pos[vis]
            d = np.linalg.norm(p[:, None] - p[None], axis=2)
            m = len(vis)
            rank = (np.maximum.outer(np.arange(m), np.arange(m)) * m
                    + np.minimum.outer(np.arange(m), np.arange(m)))
            w = d * (1.0 + 1e-12) + 1e-9 + rank * 1e-12
            w[d > radius] = 0.0
            np.fill_diagonal(w, 0.0)
            tree = minimum_spanning_tree(np.triu(w)).tocoo()
            want = np.sort(vis[np.concatenate([tree.col[tree.row == 0],
                                               tree.row[tree.col == 0]])])
        assert lmst_neighbours(pos, radius).tolist() == want.tolist()


def test_keep_rule_by_hand():
    """Oracle: hand distances. Own points at x = 0, 10, 20 m, keep reach 50 m (each end
    holds 25 m of it). A link whose target is at 40: kept from 20 (20 m) and from 10 only
    if within 25 m: |10 - 40| = 30, no; from 0, no. Targets at -20 and 40: none keeps both
    (-20 needs x <= 5, 40 needs x >= 15); 0 and 20 keep one each, 10 none, so 0 and 20 stay,
    and between them the one whose other link is nearer: excess 0 + (40 - 25) = 15 at x =
    0 against 20 + 0 - 25 = 15 at x = 20: both. A target at 60 (kept by none): the least
    excess, x = 20. The infeasible action stays out."""
    own = np.array([[0.0, 0, 20], [10.0, 0, 20], [20.0, 0, 20]])
    feasible = np.array([True, True, True])
    got, kept = keep_link_actions(own, feasible, np.array([[40.0, 0, 20]]), 50.0)
    assert got.tolist() == [False, False, True] and kept == 1
    two = np.array([[-20.0, 0, 20], [40.0, 0, 20]])
    got, kept = keep_link_actions(own, feasible, two, 50.0)
    assert got.tolist() == [True, False, True] and kept == 1
    got, kept = keep_link_actions(own, feasible, np.array([[60.0, 0, 20]]), 50.0)
    assert got.tolist() == [False, False, True] and kept == 0
    got, _ = keep_link_actions(own, np.array([True, True, False]), two, 50.0)
    assert got.tolist() == [True, False, False]
    got, kept = keep_link_actions(own, feasible, np.zeros((0, 3)), 50.0)
    assert got.tolist() == [True, True, True] and kept == 0


def test_both_ends_holding_their_half_keep_the_link():
    """Oracle: the triangle inequality, by brute force. Two UAVs, each with its own random
    braking points per action; the actions each keeps (within half the reach of the midpoint
    of the coasting points) leave every pair of kept actions within the reach."""
    rng = np.random.default_rng(0)
    checked = 0
    for _ in range(200):
        a = rng.normal(0, 8, (49, 3))
        b = rng.normal(0, 8, (49, 3)) + [44, 0, 0]
        mid = 0.5 * (a[24] + b[24])[None, :]
        ka, kept_a = keep_link_actions(a, np.ones(49, bool), mid, 48.0)
        kb, kept_b = keep_link_actions(b, np.ones(49, bool), mid, 48.0)
        if kept_a and kept_b:
            checked += 1
            assert (np.linalg.norm(a[ka][:, None] - b[kb][None], axis=2) <= 48.0 + 1e-9).all()
    assert checked > 50


def test_keeping_only_narrows_the_feasible_actions():
    """Invariant: keep_lmst_links leaves every feasible set a non-empty subset of the one it
    was given, on a spread-out swarm flying apart at speed."""
    rng = np.random.default_rng(3)
    n = 12
    pos = np.column_stack([rng.uniform(0, 150, (n, 2)), np.full(n, 20.0)])
    vel = np.column_stack([rng.uniform(-5, 5, (n, 2)), np.zeros(n)])
    roi = Roi.from_ue_positions(rng.uniform(0, 150, (8, 2)))
    tables = StageTables.build(pos, vel, roi, np.zeros((n, n)) + np.inf, GameParams())
    before = tables.feasible.copy()
    out = keep_lmst_links(tables, pos, vel, range(n), ChannelParams(), 1.0)
    assert np.all(tables.feasible <= before) and tables.feasible.any(axis=1).all()
    assert np.all(out[:, 1] <= out[:, 0])


def test_every_member_of_a_game_is_held_to_the_rule_its_player_predicts():
    """Oracle: two code paths in one process. Six UAVs flying apart, every pair one hop apart,
    and views that are the truth (an Observation without beliefs): each UAV's own game (the
    network path) must give *every* member the feasible actions the perfect-information path
    gives it (the rule applied by that member from the truth), not only to its own row; a
    game that left its neighbours free would plan against actions they cannot take."""
    from cocogames.controllers.base import Observation
    from cocogames.game.fast import FastSolver

    rng = np.random.default_rng(5)
    n = 6
    pos = np.column_stack([rng.uniform(0, 90, (n, 2)), np.full(n, 20.0)])
    vel = np.column_stack([rng.uniform(-5, 5, (n, 2)), np.zeros(n)])
    roi = Roi.from_ue_positions(rng.uniform(0, 90, (5, 2)))
    hops = np.ones((n, n)) - np.eye(n)
    obs = Observation(t=0.0, uav_pos=pos, uav_vel=vel, roi=roi, hop_counts=hops, tau=1.0,
                      v_max=5.0)
    seen = []

    class Spy(FastSolver):
        def solve(self, game, prepared=None):
            seen.append((game.members.copy(), game.tables.feasible.copy()))
            return super().solve(game, prepared)

    game = GameParams(keep_connected="lmst", threads=1)
    ctrl = CocoController(game, solver=Spy())
    ctrl._act_perfect(obs)
    truth = seen[0][1]                       # one table for all: every UAV's own rule
    assert (truth.sum(axis=1) < truth.shape[1]).any()   # the rule bites somewhere
    seen.clear()
    ctrl._act_from_beliefs(obs)
    assert len(seen) == n
    for i, (members, feasible) in enumerate(seen):
        ids = np.concatenate([[i], np.delete(np.arange(n), i)])  # i first, as its view
        assert members.tolist() == list(range(n))           # rows of i's own tables
        np.testing.assert_array_equal(feasible, truth[ids])


def test_disk_has_its_own_switch():
    game = GameParams(keep_connected="lmst")
    assert DiskController(game).game.keep_connected == "none"
    assert DiskController(GameParams(), keep_connected="lmst").game.keep_connected == "lmst"
    sc = Scenario(controller="disk", disk=DiskParams(keep_connected="lmst"))
    assert DiskController.from_scenario(sc).game.keep_connected == "lmst"
    assert CocoController(game).game.keep_connected == "lmst"


def test_keeping_the_links_keeps_the_default_run_together():
    """Seeded golden run (default scenario, seed 0, network information, 20 s), the two code
    paths in one process: without the option the physical graph splits (at t = 11 s on this
    seed); with "lmst" it is one piece at every stage. (What it costs in coverage is
    measured over 20 seeds in docs/connectivity.md, not here.)"""
    plain = simulate(Scenario(duration=20.0)).metrics
    kept = simulate(Scenario(duration=20.0, game=GameParams(keep_connected="lmst"))).metrics
    assert (plain["physical_n_components"] > 1).any()
    assert (kept["physical_n_components"] == 1).all()


# --- NS-3: the links heard ------------------------------------------------------------------

@pytest.fixture
def ns3mod():
    return pytest.importorskip(
        "cocogames.network.ns3",
        reason="needs NS-3's Python bindings: pip install 'cocogames[ns3]'")


@pytest.mark.ns3
def test_ns3_heard_links_are_the_direct_receptions(ns3mod):
    """Oracle: the hand-known topology. Three UAVs at 0, 45 and 90 m, fading off (range
    51.4 m): with the "fast" profile (a HELLO every 0.25 s) each stage hears exactly the
    links 0-1 and 1-2 (0-2 is relayed, never heard directly); the stage after UAV 2 moved
    500 m away hears 0-1 only. With the "paper" profile (6 s neighbour hold) the routing view
    still routes 1-2 then, which the physical graph does not have."""
    far = line(3, 45.0)
    far[2, 0] = 500.0
    with ns3mod.Ns3Backend(3, NO_FADING, seed=0, profile="fast", motion="hold") as net:
        assert net.step(line(3, 45.0), 0.0).heard.pairs().tolist() == [[0, 1], [1, 2]]
        assert net.step(line(3, 45.0), 1.0).heard.pairs().tolist() == [[0, 1], [1, 2]]
        net.step(far, 2.0)  # UAV 2 is far from t = 2 s on (motion "hold")
        assert net.step(far, 3.0).heard.pairs().tolist() == [[0, 1]]
    with ns3mod.Ns3Backend(3, NO_FADING, seed=0, profile="paper", motion="hold") as net:
        net.step(line(3, 45.0), 0.0)
        state = net.step(far, 1.0)
        assert np.isfinite(state.hop_counts[1, 2]) and not physical_links(far, NO_FADING)[1, 2]


# --- the paper's claim in `coco reproduce` ---------------------------------------------------

def _runs(flags, preset="stationary", n=5):
    import pandas as pd
    return pd.DataFrame([{
        "controller": "coco", "preset": preset, "n_uavs": n, "hop_limit": 3, "seed": s,
        "final_avg_ue_rss_dbm": -70.0, "initial_avg_ue_rss_dbm": -80.0,
        "final_mean_payoff": -70.0, "mean_payoff": -72.0, "mean_speed_last_5s": 0.0,
        "at_rest": True, "settled": True, "mean_stage_time_s": 0.001,
        "final_connected_fraction": 1.0, "min_connected_fraction": 1.0,
        "physical_connected_throughout": f} for s, f in enumerate(flags)])


def test_connectivity_claim_verdict_follows_the_physical_graph():
    """Oracle: the claim's rule by hand: 'reproduced' when every configuration's CoCo runs
    stay connected (physical graph) in 95 % or more; with 12 of 20 it is not, whatever the
    routing view says (100 % here), and the evidence names both; runs made before the field
    existed (NaN) give no claim."""
    import pandas as pd

    from cocogames.apps.reproduce.aggregate import evaluate_claims, summarize

    def claim(runs):
        hits = [c for c in evaluate_claims(summarize(runs), runs, pd.DataFrame())
                if c["claim"] == "Global connectivity is maintained throughout"]
        return hits[0] if hits else None

    good = pd.concat([_runs([True] * 20), _runs([True] * 19 + [False], "moving", 8)])
    assert claim(good)["verdict"] == "reproduced"
    bad = _runs([True] * 12 + [False] * 8)
    c = claim(bad)
    assert c["verdict"] == "not reproduced (60% of CoCo runs stay connected)"
    assert "stationary n=5: 60% (routing view 100%)" in c["evidence"]
    assert summarize(bad)["stays_connected_fraction"].iloc[0] == 0.6
    assert claim(_runs([np.nan] * 20)) is None
