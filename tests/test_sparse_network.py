"""The sparse network (issue 12): every sparse piece against the dense implementation it
replaced (kept here as the reference), and golden runs of the paper's configurations."""


import numpy as np
import pandas as pd
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components, shortest_path

from cocogames import Scenario, simulate
from cocogames.config import ChannelParams, SwarmParams
from cocogames.config.streams import DELIVERY_STREAM, stream
from cocogames.models import graph as G
from cocogames.models.channel import link_cutoff_m, rss_between_dbm, sample_fading_db
from cocogames.models.graph import HopCounts, LinkGraph, disk_hop_counts, hop_counts_from_links
from cocogames.network.analytic import (
    AnalyticBackend,
    best_faded_rss_dbm,
    link_graph,
    sample_links,
)
from cocogames.sim import metrics as M
from cocogames.world.beliefs import Beacons
from goldens import check_run_golden

# --- the dense reference (the code before the sparse network) -------------------------------


def dense_link_fading(rng, n, channel):
    upper = np.triu(sample_fading_db(rng, (n, n), channel), k=1)
    return upper + upper.T


def dense_network_metrics(hops):
    n = hops.shape[0]
    off = ~np.eye(n, dtype=bool)
    reach = np.isfinite(hops) & off
    n_comp, _ = connected_components(csr_matrix(reach | reach.T), directed=False)
    return {"n_components": int(n_comp),
            "connected_fraction": float(reach.sum() / max(n * (n - 1), 1)) if n > 1 else 1.0,
            "mean_hop_count": float(hops[reach].mean()) if reach.any() else float("nan")}


def dense_route(routed, pos, s, hop_limit, rng, channel, latency):
    """The message layer's routing before the sparse network: n x n reach and predecessors."""
    n = routed.shape[0]
    hop_counts, pred = shortest_path(csr_matrix(routed.astype(np.int8)), method="D",
                                     directed=False, unweighted=True, return_predecessors=True)
    reach = (hop_counts[s] <= hop_limit) & (np.arange(n)[None, :] != s[:, None])
    msg, dest = np.nonzero(reach)
    src = s[msg]
    ok = np.ones(len(msg), dtype=bool)
    cur = dest.copy()
    hops = np.zeros(len(msg), dtype=np.int64)
    active = cur != src
    while active.any():
        a = np.flatnonzero(active)
        prev = pred[src[a], cur[a]]
        rss = rss_between_dbm(pos[prev], pos[cur[a]], channel)
        rss = rss + rng.normal(0.0, channel.fading_std_db, len(a))
        ok[a] &= rss >= channel.sensitivity_dbm
        hops[a] += 1
        cur[a] = prev
        active = cur != src
    got = np.flatnonzero(ok)
    return msg[got], dest[got], hops[got] * latency, len(msg)


def random_links(rng, n, p):
    upper = np.triu(rng.random((n, n)) < p, 1)
    return upper | upper.T


def grid_swarm(side, spacing=50.0, jitter=10.0, seed=0):
    rng = np.random.default_rng(seed)
    xy = np.stack(np.meshgrid(np.arange(side) * spacing, np.arange(side) * spacing), -1)
    xy = xy.reshape(-1, 2) + rng.normal(0, jitter, (side * side, 2))
    xy = xy[rng.permutation(len(xy))]
    return np.column_stack([xy, np.full(len(xy), 20.0)])


# --- hop counts ------------------------------------------------------------------------------


@pytest.mark.golden
@pytest.mark.parametrize("seed", range(8))
def test_bounded_hop_counts_and_predecessors_equal_the_full_search(seed):
    """Oracle: scipy's unbounded all-pairs shortest_path (the routing before), cut at k: the
    same hop counts and the same predecessors (the routes messages take)."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(4, 50))
    links = random_links(rng, n, rng.uniform(0.03, 0.3))
    d, p = shortest_path(csr_matrix(links.astype(np.int8)), method="D", directed=False,
                         unweighted=True, return_predecessors=True)
    for k in (1, 2, 3, np.inf):
        h = HopCounts.from_links(links, k, predecessors=True)
        want = np.where(d <= k, d, np.inf)
        np.testing.assert_array_equal(h.toarray(), want)
        np.testing.assert_array_equal(h.pred, p[h.entry_rows(), h.indices])
        nb = h.neighbourhoods(min(k, 3))
        ref = G.neighbourhoods(want, min(k, 3))
        assert all(np.array_equal(a, b) for a, b in zip(nb, ref))


def test_local_subgraph_search_equals_the_whole_graph_search(monkeypatch):
    """Oracle: the search over the whole graph (blocks of sources, no subgraphs) on a
    jittered, shuffled grid of 900 UAVs (the local-subgraph path, sources grouped by reverse
    Cuthill-McKee order or by position tiles): same entries and predecessors."""
    pos = grid_swarm(30)
    links = LinkGraph.from_dense(link_graph(pos, None, ChannelParams(fading=False)) |
                                 (np.random.default_rng(3).random((900, 900)) < 0.0005))
    local = HopCounts.from_links(links, 3, predecessors=True)
    tiled = HopCounts.from_links(links, 3, predecessors=True, positions=pos)
    monkeypatch.setattr(G, "_LOCAL_MIN", 10 ** 9)
    whole = HopCounts.from_links(links, 3, predecessors=True)
    assert local == whole and tiled == whole and local.nnz > 0
    np.testing.assert_array_equal(local.pred, whole.pred)
    np.testing.assert_array_equal(tiled.pred, whole.pred)


def test_hop_counts_reading_by_hand():
    """Oracle: a hand-made chain 0 - 1 - 2, 3 alone."""
    h = HopCounts.from_links(np.array([[0, 1, 0, 0], [1, 0, 1, 0], [0, 1, 0, 0], [0, 0, 0, 0]],
                                      bool), 3)
    assert h[0, 2] == 2 and h[0, 0] == 0 and np.isinf(h[0, 3])
    np.testing.assert_array_equal(h[0, np.array([2, 1, 3])], [2, 1, np.inf])
    np.testing.assert_array_equal(h[1], [1, 0, 1, np.inf])
    assert [list(x) for x in h.neighbourhoods(1)] == [[1], [0, 2], [1], []]
    assert h.one_hop().pairs().tolist() == [[0, 1], [1, 2]]
    assert HopCounts.from_dense(h.toarray(), 3) == h


# --- links and their draws --------------------------------------------------------------------


@pytest.mark.golden
@pytest.mark.parametrize("seed", range(4))
def test_sparse_links_use_the_dense_draw_when_every_pair_is_a_candidate(seed):
    """Oracle: link_graph over sample_link_fading_db (the draw before): identical links, and
    the stream is left in the same state."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 12))
    pos = np.column_stack([rng.uniform(0, 200, (n, 2)), np.full(n, 20.0)])
    ch = ChannelParams()
    a, b = np.random.default_rng([seed, 1]), np.random.default_rng([seed, 1])
    want = link_graph(pos, dense_link_fading(a, n, ch), ch)
    got = sample_links(pos, b, ch)
    np.testing.assert_array_equal(got.toarray(), want)
    assert a.random() == b.random()


def test_link_cutoff_is_the_five_sigma_range():
    """Oracle: hand values: 10^((T0 - L0 - S + 5 sqrt(32)) / 30) = 451 m; 51.5 m without."""
    ch = ChannelParams()
    margin = ch.tx_power_dbm - ch.ref_loss_db - ch.sensitivity_dbm
    assert link_cutoff_m(ch) == pytest.approx(10 ** ((margin + 5 * np.sqrt(32)) / 30))
    assert link_cutoff_m(ChannelParams(fading=False)) == pytest.approx(10 ** (margin / 30))
    assert 450 < link_cutoff_m(ch) < 452


def test_faded_ue_metric_uses_the_dense_draw_when_every_pair_is_a_candidate():
    """Oracle: (rss + one [m, n] draw).max(1), the metric before, draw for draw."""
    rng = np.random.default_rng(5)
    uav = np.column_stack([rng.uniform(-100, 100, (7, 2)), np.full(7, 20.0)])
    ue = np.column_stack([rng.uniform(-100, 100, (9, 2)), np.full(9, 1.5)])
    ch = ChannelParams()
    a, b = np.random.default_rng(11), np.random.default_rng(11)
    want = (rss_between_dbm(ue[:, None], uav[None], ch) + sample_fading_db(a, (9, 7), ch))
    np.testing.assert_array_equal(best_faded_rss_dbm(uav, ue, b, ch), want.max(axis=1))


@pytest.mark.golden
def test_faded_ue_metric_far_from_every_uav_falls_back_to_the_nearest():
    """Oracle: the dense maximum without fading, with UEs far beyond the cutoff of every UAV;
    with fading the far UE still gets a finite best near the nearest UAV's RSS."""
    uav = np.array([[0.0, 0, 20], [30, 0, 20], [5000, 0, 20]])
    ue = np.array([[10.0, 0, 1.5], [20000, 0, 1.5], [-3000, 100, 1.5]])
    off = ChannelParams(fading=False)
    want = rss_between_dbm(ue[:, None], uav[None], off).max(axis=1)
    np.testing.assert_array_equal(best_faded_rss_dbm(uav, ue, None, off), want)
    got = best_faded_rss_dbm(uav, ue, np.random.default_rng(0), ChannelParams())
    assert np.all(np.isfinite(got)) and np.all(np.abs(got - want) < 6 * np.sqrt(32))


@pytest.mark.golden
def test_avg_ue_rss_equals_the_dense_maximum_bit_for_bit():
    """Oracle: the dense [m, n] table's row maxima (the metric before)."""
    rng = np.random.default_rng(2)
    for n, m in ((1, 4), (5, 5), (300, 400)):
        uav = np.column_stack([rng.uniform(-500, 500, (n, 2)), rng.uniform(10, 30, n)])
        ue = np.column_stack([rng.uniform(-600, 600, (m, 2)), np.full(m, 1.5)])
        dense = M.best_rss_mean(rss_between_dbm(ue[:, None], uav[None]))
        assert M.avg_ue_rss_dbm(uav, ue) == dense


# --- metrics, pairs, disk -----------------------------------------------------------------


@pytest.mark.golden
@pytest.mark.parametrize("seed", range(6))
def test_network_metrics_equal_the_dense_definition(seed, monkeypatch):
    """Oracle: the dense network_metrics (kept above) on random graphs, from complete tables,
    from tables cut at 3 hops, and (cut) through the sampled-source path with every UAV a
    source."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 40))
    links = random_links(rng, n, rng.uniform(0.02, 0.2))
    dense = hop_counts_from_links(links)
    want = dense_network_metrics(dense)
    assert M.network_metrics(HopCounts.from_dense(dense)) == want
    assert M.network_metrics(HopCounts.from_links(links, 3)) == want
    monkeypatch.setattr(M, "HOP_MEAN_EXACT_MAX", 1)
    monkeypatch.setattr(M, "HOP_MEAN_SOURCES", n)
    assert M.network_metrics(HopCounts.from_links(links, 3)) == want
    one = dense == 1
    np.testing.assert_array_equal(M.one_hop_pairs(HopCounts.from_links(links, 3)),
                                  np.argwhere(np.triu(one | one.T, k=1)))


@pytest.mark.parametrize("seed", range(6))
def test_hop_counts_bounded_by_breadth_first_search_equal_scipys_cut_at_the_limit(seed):
    """Oracle: scipy's unbounded shortest-hop search, with every count beyond the limit set
    to inf (what a local game reads), on random graphs, limits 0 to 4."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 30))
    links = random_links(rng, n, rng.uniform(0.05, 0.4))
    full = hop_counts_from_links(links)
    for k in range(5):
        np.testing.assert_array_equal(hop_counts_from_links(links, max_hops=k),
                                      np.where(full <= k, full, np.inf))


@pytest.mark.golden
def test_disk_hop_counts_equal_the_dense_disk_graph():
    """Oracle: the disk graph from the dense distance matrix (the code before)."""
    pos = grid_swarm(8, spacing=40.0, seed=4)
    d = np.linalg.norm(pos[:, None, :] - pos[None, :, :], axis=-1)
    links = d <= 55.0
    np.fill_diagonal(links, False)
    np.testing.assert_array_equal(disk_hop_counts(pos, 55.0).toarray(),
                                  hop_counts_from_links(links))
    np.testing.assert_array_equal(disk_hop_counts(pos, 55.0, 1).toarray(),
                                  np.where(links, 1.0, np.where(np.eye(64, dtype=bool), 0,
                                                                np.inf)))


# --- message routing ----------------------------------------------------------------------


@pytest.mark.golden
def test_message_routing_equals_the_dense_routing():
    """Oracle: the dense routing before (all-pairs predecessors, n x n reach), with the same
    delivery stream, over a 600-UAV routing view after two stages of link hold."""
    pos = grid_swarm(25, spacing=45.0, seed=1)
    n = len(pos)
    net = AnalyticBackend(n, ChannelParams(), seed=4, link_hold=6.0, retry_limit=0)
    net.reset(max_hops=3)
    net.step(pos, 0.0)
    net.step(pos + np.random.default_rng(0).normal(0, 5, pos.shape) * [1, 1, 0], 1.0)
    routed = LinkGraph(n, net._heard).toarray()
    sender = np.random.default_rng(1).permutation(n)[:400]
    beacons = Beacons(sender, np.linspace(1.0, 1.5, 400), net._pos[sender],
                      np.zeros((400, 3)), np.zeros(401, np.int64), np.zeros(0, np.int64))
    net.send(beacons, 3)
    (_, got), = net.receive()
    msg, dest, delay, sent = dense_route(routed, net._pos, sender, 3,
                                         stream(4, DELIVERY_STREAM), net.channel, 0.002)
    assert got.sent == sent and sent > 0
    np.testing.assert_array_equal(got.message, msg)
    np.testing.assert_array_equal(got.receiver, dest)
    np.testing.assert_array_equal(got.arrival, beacons.send_time[msg] + delay)


# --- whole runs -----------------------------------------------------------------------------

#: three paper configurations (network information) whose runs the sparse network must repeat
GOLDEN_CASES = [("stationary", 8, 1, "coco"), ("moving", 5, 2, "coco"), ("stationary", 5, 0, "disk")]
_METRICS = ["avg_ue_rss_dbm", "avg_ue_rss_faded_dbm", "connected_fraction", "mean_hop_count",
            "delivery_ratio", "mean_info_age_s"]


@pytest.mark.golden
@pytest.mark.parametrize("case", GOLDEN_CASES, ids=lambda c: "-".join(map(str, c)))
def test_paper_configurations_repeat_the_dense_runs(case):
    """Oracle: seeded golden runs with a tolerance, as the dense network before the change flew
    them (network information over the single-attempt network of then, ``retry_limit = 0``,
    with the paper's plain state messages, ``intentions = false``, the default before issue 22;
    they repeated its stored hashes bit for bit on the machine that recorded the goldens):
    states to 1e-6 m and m/s, the network-dependent metrics to a relative 1e-9. The disk
    case's metrics differed by 1.4e-14 dBm on a CPU without AVX-512 (numpy's log10/power
    kernels), which broke the stored hash; its trajectory did not move."""
    preset, n, seed, ctrl = case
    res = simulate(Scenario(preset=preset, seed=seed, controller=ctrl,
                            swarm=SwarmParams(n_uavs=n)).replace(
        network__retry_limit=0, information__intentions=False))  # the paper's messages
    check_run_golden(f"paper_{preset}_n{n}_seed{seed}_{ctrl}", res, _METRICS)


def test_trajectory_table_keeps_its_columns_and_types():
    """Oracle: the table the list of tuples gave: columns, dtypes, row order by hand."""
    res = simulate(Scenario(duration=2.0, swarm=SwarmParams(n_uavs=3)))
    traj = res.trajectory
    assert list(traj.columns) == ["t", "kind", "id", "x", "y", "z", "vx", "vy", "vz"]
    assert [str(d) for d in traj.dtypes] == ["float64", str(traj.dtypes["kind"]), "int64"] + \
        ["float64"] * 6
    n_ues = res.scenario.ues.n_ues
    assert traj["kind"].tolist() == (["uav"] * 3 + ["ue"] * n_ues) * 3
    assert traj["id"].tolist() == (list(range(3)) + list(range(n_ues))) * 3
    rows = [(float(r.t), str(r.kind), int(r.id), *map(float, r[3:]))
            for r in traj.itertuples(index=False)]
    old = pd.DataFrame(rows, columns=traj.columns)  # as the list of tuples was built
    assert old.equals(traj) and list(old.dtypes) == list(traj.dtypes)


def test_belief_view_links_equal_the_loop_over_neighbour_lists():
    """Oracle: the view's links built by the per-record loops they replaced, on random rounds
    of beacons with random neighbour lists and deliveries."""
    from cocogames.world.beliefs import Beliefs, Deliveries
    rng = np.random.default_rng(8)
    n = 30
    b = Beliefs(n, max_age=3.0)
    for r in range(4):
        lists = [np.sort(rng.choice(n, rng.integers(0, 6), replace=False)) for _ in range(n)]
        ptr = np.concatenate([[0], np.cumsum([len(x) for x in lists])]).astype(np.int64)
        beacons = Beacons(np.arange(n), np.full(n, float(r)), rng.normal(size=(n, 3)),
                          np.zeros((n, 3)), ptr, np.concatenate(lists).astype(np.int64))
        msg, recv = np.nonzero(rng.random((n, n)) < 0.2)
        keep = msg != recv
        b.update(beacons, Deliveries(msg[keep], recv[keep], np.full(keep.sum(), r + 0.01)))
    for i in range(n):
        own = rng.random(n) < 0.1
        own[i] = False
        view = b.view(i, 4.0, np.zeros(3), np.zeros(3), own)
        local = {int(g): a for a, g in enumerate(view.ids)}
        want = np.zeros((len(view.ids),) * 2, dtype=bool)
        for g in np.flatnonzero(own):
            if int(g) in local:
                want[0, local[int(g)]] = want[local[int(g)], 0] = True
        sl = b.records_of(i)
        rec = np.arange(sl.start, sl.stop)[4.0 - b.stamp[sl] <= 3.0 + 1e-9]
        for a, r in enumerate(rec, start=1):
            for g in b.lists[b.list_id[r]]:
                c = local.get(int(g))
                if c is not None and c != a:
                    want[a, c] = want[c, a] = True
        np.testing.assert_array_equal(view.links, want)
        np.testing.assert_array_equal(b.view(i, 4.0, np.zeros(3), np.zeros(3),
                                             np.flatnonzero(own)).links, want)


@pytest.mark.parametrize("max_hops", [np.inf, 1, 2])
def test_a_few_uavs_disk_hop_counts_equal_the_k_d_tree_search(max_hops):
    """Oracle: the k-d tree and scipy's search (the path for more than _DISK_DENSE_MAX UAVs),
    forced on the same positions. A local disk game's few members take the dense search: the
    same entries, hop counts and k_max, over random clusters, lines (long routes), a pair at
    exactly the radius (a link in both) and one just beyond it (a link in neither)."""
    from cocogames.models import graph

    rng = np.random.default_rng(8)
    cases = [rng.normal(0.0, 60.0, (int(m), 3)) for m in rng.integers(1, 49, 60)]
    cases += [np.column_stack([np.arange(m) * 55.0, np.zeros(m), np.full(m, 20.0)])
              for m in (2, 9, 30)]
    cases += [np.array([[0.0, 0.0, 20.0], [60.0, 0.0, 20.0], [120.0 + 1e-9, 0.0, 20.0]])]
    forced = 0
    for pos in cases:
        few = disk_hop_counts(pos, 60.0, max_hops)
        old = graph._DISK_DENSE_MAX
        graph._DISK_DENSE_MAX = -1
        try:
            want = disk_hop_counts(pos, 60.0, max_hops)
        finally:
            graph._DISK_DENSE_MAX = old
        for name in ("n", "k_max"):
            assert getattr(few, name) == getattr(want, name)
        for name in ("indptr", "indices", "hops"):
            np.testing.assert_array_equal(getattr(few, name), getattr(want, name))
        assert few.hops.dtype == want.hops.dtype and few.pred is None and want.pred is None
        forced += 1
    edge = disk_hop_counts(cases[-1], 60.0, max_hops).toarray()
    assert edge[0, 1] == 1 and edge[1, 2] == np.inf and forced == len(cases)
