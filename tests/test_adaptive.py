"""Closed-loop tests of the ``lloyd`` and ``adaptive`` baselines (issue 4).

The loop here calls each controller's ``act`` with :class:`Observation` objects and integrates the
positions with :func:`cocogames.models.dynamics.integrate_velocity` (the single integrator), so the
tests do not depend on the simulator. Every test names its oracle.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy.stats import multivariate_normal

from cocogames import Scenario, simulate
from cocogames.config import AdaptiveParams, ChannelParams, ConfigError, InformationParams
from cocogames.controllers import REGISTRY, make_controller
from cocogames.controllers.adaptive import AdaptiveController, LloydController, _edges_of_first
from cocogames.controllers.base import Knowledge, Observation
from cocogames.models.coverage_control import EllipseRegion, GaussianBasis, shared_edge_lengths
from cocogames.models.dynamics import integrate_velocity
from cocogames.models.roi import Roi
from cocogames.sim import Simulator
from cocogames.world.beliefs import Beacons, Beliefs, Deliveries
from goldens import check_run_golden

V_MAX = 5.0


def start_grid(n: int, spacing: float = 2.0, altitude: float = 20.0) -> np.ndarray:
    """The SPEC start: a tight grid at the origin, ``[n, 3]``."""
    k = int(np.ceil(np.sqrt(n)))
    ij = np.array([(i % k, i // k) for i in range(n)], dtype=float)
    xy = (ij - ij.mean(axis=0)) * spacing
    return np.column_stack([xy, np.full(n, altitude)])


def observe(t: float, pos: np.ndarray, roi: Roi) -> Observation:
    n = pos.shape[0]
    return Observation(t=t, uav_pos=pos, uav_vel=np.zeros_like(pos), roi=roi,
                       hop_counts=np.zeros((n, n)), tau=1.0, v_max=V_MAX)


def ue_positions(seed: int = 0, m: int = 5) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.normal(size=(m, 2)) * [60.0, 30.0]


def true_density(q: np.ndarray, roi: Roi) -> np.ndarray:
    """Independent of the package: scipy's Gaussian pdf scaled to peak 1."""
    mvn = multivariate_normal(roi.mean, roi.cov)
    return mvn.pdf(q) / mvn.pdf(roi.mean)


def grid_cost(roi: Roi, pos: np.ndarray) -> float:
    """Brute-force locational cost on the ROI cells, sum 1/2 min_i |q - p_i|^2 phi(q) A."""
    d2 = ((roi.cells[:, None, :] - pos[None, :, :2]) ** 2).sum(-1).min(axis=1)
    return float(0.5 * (d2 * true_density(roi.cells, roi)).sum() * roi.cell_size ** 2)


def fine_centroids(roi: Roi, pos: np.ndarray, h: float = 0.25) -> np.ndarray:
    """Centroids of the robots' Voronoi cells within the ROI ellipse under N(mu, Sigma), by brute
    force on an ``h``-metre grid: nearest-robot assignment of every fine point inside the ellipse."""
    half = np.sqrt(roi.threshold * np.diag(roi.cov))
    axes = [np.arange(roi.mean[k] - half[k], roi.mean[k] + half[k], h) + h / 2 for k in range(2)]
    q = np.stack(np.meshgrid(*axes, indexing="xy"), axis=-1).reshape(-1, 2)
    d = q - roi.mean
    q = q[np.einsum("ri,ij,rj->r", d, np.linalg.inv(roi.cov), d) <= roi.threshold]
    w = true_density(q, roi)
    owner = np.argmin(((q[:, None, :] - pos[None, :, :2]) ** 2).sum(-1), axis=1)
    return np.array([(q[owner == i] * w[owner == i, None]).sum(0) / w[owner == i].sum()
                     for i in range(pos.shape[0])])


# --- lloyd -----------------------------------------------------------------------------------

def test_lloyd_converges_to_the_centroids_and_never_raises_the_cost():
    """Oracles: (1) the centroid of each robot's Voronoi cell, computed here independently by
    brute-force nearest-robot assignment on a 0.25 m grid over the ROI ellipse with scipy's
    Gaussian: every robot ends within 1 m of it; (2) Lloyd's descent property: the locational
    cost (brute force on the ROI cells) never rises from one stage to the next."""
    roi = Roi.from_ue_positions(ue_positions(0), cell_size=2.0)
    n = 5
    pos = start_grid(n)
    ctrl = LloydController(gain=1.0)
    ctrl.reset(n, 0)
    costs = [grid_cost(roi, pos)]
    for s in range(60):
        d = ctrl.act(observe(float(s), pos, roi))
        assert d.kind == "velocity" and np.all(np.abs(d.command) <= V_MAX)
        pos, _ = integrate_velocity(pos, d.command, 1.0, V_MAX)
        costs.append(grid_cost(roi, pos))
    costs = np.array(costs)
    assert np.all(np.diff(costs) <= 1e-9 * costs[:-1]), np.diff(costs).max()
    assert costs[-1] < 0.2 * costs[0]
    dist = np.linalg.norm(fine_centroids(roi, pos) - pos[:, :2], axis=1)
    assert dist.max() < 1.0, dist


def test_lloyd_speed_limit_and_planned_positions():
    """Oracle: the single-integrator contract: |u| <= v_max per axis, planned = p + u tau."""
    roi = Roi.from_ue_positions(ue_positions(1))
    pos = start_grid(4)
    d = LloydController().act(observe(0.0, pos, roi))
    assert np.abs(d.command).max() == pytest.approx(V_MAX)  # far from the centroids: saturated
    np.testing.assert_allclose(d.planned_pos[:, :2], pos[:, :2] + d.command)
    np.testing.assert_allclose(d.planned_pos[:, 2], pos[:, 2])


# --- adaptive --------------------------------------------------------------------------------

def estimated_centroids(roi: Roi, pos: np.ndarray, a_hat: np.ndarray, basis) -> np.ndarray:
    """Brute force: each robot's centroid of its nearest ROI cells under its own
    phi_hat_i = K^T a_hat_i."""
    owner = np.argmin(((roi.cells[:, None, :] - pos[None, :, :2]) ** 2).sum(-1), axis=1)
    k = basis(roi.cells)
    out = np.full((pos.shape[0], 2), np.nan)
    for i in range(pos.shape[0]):
        mine = owner == i
        if mine.any():
            phi = k[mine] @ a_hat[i]
            out[i] = (roi.cells[mine] * phi[:, None]).sum(0) / phi.sum()
    return out


def run_adaptive(params: AdaptiveParams, stages: int = 40, n: int = 5, seed: int = 0,
                 drift=(0.0, 0.0)):
    """Fly the adaptive controller and record, per stage, what the tests check.

    ``drift`` (m/s) translates every UE each stage (a moving ROI)."""
    ue = ue_positions(seed)
    pos = start_grid(n)
    ctrl = AdaptiveController(params, dt=0.1)
    ctrl.reset(n, seed)
    rec = {"disagree": [], "sense": [], "to_centroid": [], "a_min": [], "centroid_err": []}
    for s in range(stages):
        roi = Roi.from_ue_positions(ue + np.asarray(drift) * s)
        basis = GaussianBasis.for_roi(roi, params.basis_per_axis, params.basis_width)
        C = estimated_centroids(roi, pos, ctrl.a_hat, basis)   # what this stage steers to
        d = ctrl.act(observe(float(s), pos, roi))
        rec["centroid_err"].append(np.nanmax(np.abs(ctrl.centroids - C)))
        rec["to_centroid"].append(np.nanmax(np.linalg.norm(C - pos[:, :2], axis=1)))
        pos, _ = integrate_velocity(pos, d.command, 1.0, V_MAX)
        # after the stage: the estimates at the new positions against the truth
        phi_hat = np.einsum("ij,ij->i", basis(pos[:, :2]), ctrl.a_hat)
        rec["sense"].append(np.abs(phi_hat - true_density(pos[:, :2], roi)).mean())
        a = ctrl.a_hat
        rec["disagree"].append(max(np.linalg.norm(a[i] - a[j])
                                   for i in range(n) for j in range(i + 1, n)))
        rec["a_min"].append(a.min())
    return ctrl, pos, roi, {k: np.array(v) for k, v in rec.items()}


@pytest.fixture(scope="module")
def consensus_run():
    return run_adaptive(AdaptiveParams())


def test_adaptive_estimates_of_neighbours_reach_consensus(consensus_run):
    """Oracles: the consensus term's purpose, and an A/B run. All robots start at a_init and
    first drift apart as they sense different data; with consensus the largest pairwise
    distance of their estimates then falls to under a tenth of its peak, and ends well below
    the same run with consensus off."""
    _, _, _, rec = consensus_run
    dis = rec["disagree"]
    peak = dis.max()
    assert peak > 0
    assert dis[-1] < 0.1 * peak
    _, _, _, off = run_adaptive(AdaptiveParams(consensus=False))
    assert dis[-1] < 0.2 * off["disagree"][-1]


def test_adaptive_sensing_error_falls(consensus_run):
    """Oracle: scipy's Gaussian at each robot: the mean |phi_hat_i(p_i) - phi(p_i)| falls to
    under a tenth of its value after the first stage and ends below 0.02 (density peak 1)."""
    _, _, _, rec = consensus_run
    assert rec["sense"][-1] < 0.1 * rec["sense"][0]
    assert rec["sense"][-1] < 0.02
    assert rec["sense"][-5:].max() < rec["sense"][:5].min()


def test_adaptive_robots_approach_their_estimated_centroids(consensus_run):
    """Oracle: each robot's estimated centroid recomputed here by brute force from its own
    a_hat (nearest-robot assignment of the ROI cells, phi_hat_i = K^T a_hat_i): it is what the
    controller steered to, and the largest distance to it falls from tens of metres to < 1 m."""
    _, _, _, rec = consensus_run
    assert rec["centroid_err"].max() < 1e-9
    assert rec["to_centroid"][0] > 20.0
    assert rec["to_centroid"][-1] < 1.0
    assert rec["to_centroid"][-5:].max() < 0.1 * rec["to_centroid"][:5].min()


def test_adaptive_projection_keeps_estimates_above_a_min(consensus_run):
    """Oracle: the projection's invariant a_hat >= a_min, at every stage of the run."""
    ctrl, _, _, rec = consensus_run
    assert rec["a_min"].min() >= ctrl.params.a_min


def test_adaptive_covers_nearly_as_well_as_lloyd():
    """Oracle: lloyd (the same controller with the density known) run from the same start: once
    adapted, the adaptive swarm's true locational cost is within 5 % of lloyd's."""
    ctrl, pos_a, roi, _ = run_adaptive(AdaptiveParams(), stages=40)
    pos = start_grid(5)
    lloyd = LloydController()
    for s in range(40):
        pos, _ = integrate_velocity(pos, lloyd.act(observe(float(s), pos, roi)).command, 1.0,
                                    V_MAX)
    assert grid_cost(roi, pos_a) < 1.05 * grid_cost(roi, pos)


def test_adaptive_follows_a_moving_roi():
    """Oracle: the ROI frame of the basis. UEs drift at 1 m/s; the sensing error stays small
    and the swarm's mean ends within 15 m of the moving ROI's mean."""
    ctrl, pos, roi, rec = run_adaptive(AdaptiveParams(), stages=40, drift=(1.0, 0.5))
    assert rec["sense"][-10:].max() < 0.05
    assert np.linalg.norm(pos[:, :2].mean(axis=0) - roi.mean) < 15.0


def test_data_window_stops_collecting():
    """Oracle: w(t) = 0 after data_window, so the data integrals freeze."""
    ctrl = AdaptiveController(AdaptiveParams(data_window=3.0), dt=0.1)
    roi = Roi.from_ue_positions(ue_positions(0))
    pos = start_grid(3)
    ctrl.reset(3, 0)
    for s in range(3):
        pos, _ = integrate_velocity(pos, ctrl.act(observe(float(s), pos, roi)).command, 1.0,
                                    V_MAX)
    frozen = ctrl.Lam.copy()
    assert np.abs(frozen).max() > 0
    for s in range(3, 6):
        pos, _ = integrate_velocity(pos, ctrl.act(observe(float(s), pos, roi)).command, 1.0,
                                    V_MAX)
    np.testing.assert_array_equal(ctrl.Lam, frozen)
    assert ctrl.data_weight(2.9) == 1.0 and ctrl.data_weight(3.0) == 0.0


# --- information: perfect and from beliefs ----------------------------------------------------

#: a channel on which every message arrives: no fading, a transmit power far above any loss here
CLEAR = ChannelParams(fading=False, tx_power_dbm=60.0)
#: a channel on which nothing arrives
DEAF = ChannelParams(sensitivity_dbm=100.0)


def record(sc: Scenario):
    """Run ``sc`` and record, per stage, the observation, every UAV's view as it stood at the
    decision (the beliefs go on changing after it), the decision, the controller's centroids
    and estimate before ``act``, and every payload it handed to the beacons."""
    sim = Simulator(sc)
    ctrl = sim.controller
    act, payload = ctrl.act, ctrl.beacon_payload
    rec = {"obs": [], "views": [], "dec": [], "centroids": [], "a_before": [], "sent": []}

    def recorded_act(obs):
        rec["obs"].append(obs)
        rec["views"].append([obs.view(i) for i in range(obs.n_uavs)])
        rec["a_before"].append(None if getattr(ctrl, "a_hat", None) is None else ctrl.a_hat.copy())
        d = act(obs)
        rec["dec"].append(d)
        rec["centroids"].append(ctrl.centroids.copy())
        return d

    def recorded_payload():
        out = payload()
        rec["sent"].append(out)
        return out

    ctrl.act, ctrl.beacon_payload = recorded_act, recorded_payload
    res = sim.run()
    return ctrl, res, rec


@pytest.mark.golden
@pytest.mark.parametrize("name", ["adaptive", "lloyd"])
def test_perfect_information_repeats_the_run_before_beliefs(name):
    """Oracle: a seeded golden with a tolerance: the UAV and UE states of the 20 s run with
    perfect information, as the code before the baselines learnt to decide from beliefs flew
    it (it repeated that code's stored hash bit for bit on the machine that recorded the
    golden), to 1e-6 m and m/s. These controllers are continuous (no argmax), so a
    last-place difference in numpy's log10/exp kernels stays ~1e-13 m over the run."""
    res = simulate(Scenario(controller=name, duration=20).replace(information__mode="perfect"))
    check_run_golden(f"perfect_{name}_20s", res)


def test_lloyd_that_knows_nobody_flies_to_the_roi_centroid():
    """Oracle: hand value: with the sensitivity at +100 dBm no message arrives, so every UAV's
    Voronoi cell is the whole ROI and its target is the ROI's weighted centroid
    sum_r p(r) q_r / sum_r p(r) (the ROI's own weights); the command is K (C - p) clipped to
    v_max, and no UAV used anybody (neighbourhood size 0)."""
    sc = Scenario(controller="lloyd", duration=4.0, channel=DEAF)
    ctrl, res, rec = record(sc)
    for obs, views, d, C in zip(rec["obs"], rec["views"], rec["dec"], rec["centroids"]):
        assert all(len(v.ids) == 1 for v in views)
        roi = obs.roi
        centre = (roi.weights[:, None] * roi.cells).sum(axis=0) / roi.weights.sum()
        np.testing.assert_allclose(C, np.tile(centre, (obs.n_uavs, 1)), rtol=0, atol=1e-9)
        want = np.clip(ctrl.gain * (centre - obs.uav_pos[:, :2]), -obs.v_max, obs.v_max)
        np.testing.assert_allclose(d.command, want, rtol=0, atol=1e-9)
        assert all(len(nb) == 0 for nb in d.neighbourhoods)
    assert (res.metrics["mean_neighbourhood_size"] == 0).all()


def test_lloyd_from_beliefs_steers_to_the_centroid_of_its_own_view():
    """Oracles: (1) brute force per UAV from its own view only: nearest-point assignment of the
    ROI cells among ``obs.view(i).pos`` and scipy's Gaussian give its centroid, which the
    controller steered to; (2) the all-pairs geometry: its reported neighbourhood is the ids in
    its view whose shared edge with it (shared_edge_lengths of the view's positions, row 0) is
    positive. The default lossy channel, so views are partial and differ."""
    sc = Scenario(controller="lloyd", duration=15.0)
    _, _, rec = record(sc)
    partial = False
    for obs, views, d, C in zip(rec["obs"], rec["views"], rec["dec"], rec["centroids"]):
        roi = obs.roi
        phi = true_density(roi.cells, roi)
        region = EllipseRegion.of_roi(roi)
        for i, view in enumerate(views):
            partial |= 1 < len(view.ids) < obs.n_uavs
            p = view.pos[:, :2]
            mine = np.argmin(((roi.cells[:, None, :] - p[None]) ** 2).sum(-1), axis=1) == 0
            if mine.any():
                want = (roi.cells[mine] * phi[mine, None]).sum(0) / phi[mine].sum()
                np.testing.assert_allclose(C[i], want, rtol=0, atol=1e-6)
            nb = view.ids[shared_edge_lengths(p, region)[0] > 0]
            assert np.array_equal(np.sort(d.neighbourhoods[i]), np.sort(nb))
    assert partial  # the test saw a UAV that knew some but not all of the others


@pytest.mark.golden
def test_lloyd_with_a_clear_channel_repeats_perfect_information():
    """Oracle: the single integrator's exact belief: with every message delivered, a belief (the
    state at send time, predicted at the velocity held over the stage) is the true position, so
    the decisions from beliefs repeat the perfect-information run (to rounding)."""
    sc = Scenario(controller="lloyd", duration=20.0, channel=CLEAR)
    a = simulate(sc).trajectory
    b = simulate(sc.replace(information__mode="perfect")).trajectory
    cols = ["x", "y", "vx", "vy"]
    np.testing.assert_allclose(a[cols].to_numpy(), b[cols].to_numpy(), rtol=0, atol=1e-9)


def test_adaptive_estimates_travel_in_the_beacons():
    """Oracle: the message timeline: with a clear channel and no jitter every UAV sends at the
    start of each stage, so at the next decision UAV i's view holds, for every other UAV j,
    exactly the payload j handed to that stage's beacons, which is j's a_hat at the end of its
    stage, i.e. the estimate j steers by now. The initial round carries none, and i's own row is
    NaN."""
    sc = Scenario(controller="adaptive", duration=6.0, channel=CLEAR,
                  information=InformationParams(jitter=False))
    _, _, rec = record(sc)
    n = sc.swarm.n_uavs
    assert all(v.payload is None for v in rec["views"][0])
    for s in range(1, len(rec["obs"])):
        sent = rec["sent"][s - 1]
        np.testing.assert_array_equal(sent, rec["a_before"][s])
        for view in rec["views"][s]:
            assert len(view.ids) == n
            assert np.isnan(view.payload[0]).all()
            np.testing.assert_array_equal(view.payload[1:], sent[view.ids[1:]])


def _hand_observation(pos, payload_of_1, roi):
    """UAV 0's knowledge, made by hand: it heard UAV 1 (state and estimate) and UAV 2 (state,
    no estimate) half a stage ago, and never UAV 3."""
    n = len(pos)
    vel = np.zeros_like(pos)
    beliefs = Beliefs(n, max_age=3.0)
    none = np.zeros(0, dtype=np.int64)
    for j, payload in ((1, payload_of_1[None, :]), (2, None)):
        beliefs.update(Beacons(np.array([j]), np.array([-0.5]), pos[j:j + 1], vel[j:j + 1],
                               np.zeros(2, dtype=np.int64), none, payload),
                       Deliveries(np.array([0]), np.array([0]), np.array([-0.4])))
    hops = np.ones((n, n)) - np.eye(n)
    knowledge = Knowledge(0.0, beliefs, pos.copy(), vel.copy(), hops == 1)
    return Observation(t=0.0, uav_pos=pos, uav_vel=vel, roi=roi, hop_counts=hops, tau=1.0,
                       v_max=V_MAX, knowledge=knowledge)


def test_adaptive_uav_decides_from_what_reached_it():
    """Oracle: the decentralized law's information pattern, by perturbation. UAV 0 knows UAV 1's
    state and estimate, UAV 2's state only, and nothing of UAV 3. Its command and new estimate
    do not change when UAV 2's and 3's true estimates or UAV 3's true position change; they do
    change when the estimate it received from UAV 1 changes (the consensus uses it), and under
    perfect information UAV 2's estimate matters too (so leaving it out is not vacuous)."""
    roi = Roi.from_ue_positions(ue_positions(0), cell_size=5.0)
    mu = roi.mean
    pos = np.column_stack([mu + np.array([[0.0, 0], [25, 0], [-25, 0], [0, 20]]),
                           np.full(4, 20.0)])
    m = AdaptiveParams().basis_per_axis ** 2
    rng = np.random.default_rng(5)
    a0 = rng.uniform(0.05, 0.8, (4, m))

    def uav0(a_hat, pos, payload_of_1, perfect=False):
        ctrl = AdaptiveController(dt=0.1)
        ctrl.reset(4, 0)
        ctrl.a_hat = a_hat.copy()
        obs = _hand_observation(pos, payload_of_1, roi)
        if perfect:
            obs = Observation(obs.t, obs.uav_pos, obs.uav_vel, roi, obs.hop_counts, obs.tau,
                              obs.v_max)
        d = ctrl.act(obs)
        return d, ctrl.a_hat[0].copy()

    d, a = uav0(a0, pos, a0[1])
    assert set(d.neighbourhoods[0]) <= {1, 2} and 1 in d.neighbourhoods[0]
    other = a0.copy()
    other[2:] = rng.uniform(0.05, 0.8, (2, m))
    moved = pos.copy()
    moved[3, :2] += [-30.0, 10.0]
    d2, a2 = uav0(other, moved, a0[1])
    np.testing.assert_array_equal(d2.command[0], d.command[0])
    np.testing.assert_array_equal(a2, a)
    _, a3 = uav0(a0, pos, a0[1] + 0.3)
    assert np.abs(a3 - a).max() > 1e-3
    _, p1 = uav0(a0, pos, a0[1], perfect=True)
    _, p2 = uav0(other, pos, a0[1], perfect=True)
    assert np.abs(p2 - p1).max() > 1e-3


@pytest.mark.golden
def test_adaptive_that_hears_nobody_runs_without_consensus():
    """Oracles: (1) the law: with nothing received the consensus sum is empty, so a deaf run
    with consensus on is identical to one with consensus off; (2) brute force: each UAV owns the
    whole ROI and steers to the centroid of its own estimate over all the ROI cells."""
    sc = Scenario(controller="adaptive", duration=4.0, channel=DEAF)
    ctrl, res, rec = record(sc)
    off = simulate(sc.replace(adaptive__consensus=False))
    assert res.trajectory.equals(off.trajectory)
    for obs, C, a in zip(rec["obs"], rec["centroids"], rec["a_before"]):
        roi = obs.roi
        phi = GaussianBasis.for_roi(roi, ctrl.params.basis_per_axis,
                                    ctrl.params.basis_width)(roi.cells) @ a.T    # [R, n]
        want = (phi.T @ roi.cells) / phi.sum(axis=0)[:, None]
        np.testing.assert_allclose(C, want, rtol=0, atol=1e-9)
    assert (res.metrics["mean_neighbourhood_size"] == 0).all()


def test_edges_of_one_point_are_row_zero_of_all_pairs():
    """Oracle: shared_edge_lengths (the all-pairs geometry), row 0, on random point sets (two
    points, collinear points, points outside the ellipse included)."""
    roi = Roi.from_ue_positions(ue_positions(2))
    region = EllipseRegion.of_roi(roi)
    rng = np.random.default_rng(11)
    sets = [rng.normal(size=(k, 2)) * [70.0, 40.0] + roi.mean for k in (1, 2, 3, 5, 8, 8)]
    sets.append(np.column_stack([np.linspace(-50, 50, 5), np.zeros(5)]) + roi.mean)
    for p in sets:
        np.testing.assert_allclose(_edges_of_first(p, region),
                                   shared_edge_lengths(p, region)[0], rtol=1e-12, atol=1e-9)


def test_belief_runs_report_the_information_metrics():
    """Oracle: the metrics contract: from beliefs the baselines name the pairs they used, so
    the information metrics exist (ages within [0, max_age], errors >= 0) and the neighbourhood
    size is at most n - 1."""
    for name in ("adaptive", "lloyd"):
        sc = Scenario(controller=name, duration=8.0)
        m = simulate(sc).metrics
        ages = m["max_info_age_s"].dropna()
        assert len(ages) > 0 and (ages <= sc.information.max_age + 1e-9).all()
        assert (m["mean_info_age_s"].dropna() >= 0).all()
        assert (m["mean_belief_error_m"].dropna() >= 0).all()
        assert m["mean_neighbourhood_size"].between(0, sc.swarm.n_uavs - 1).all()


# --- configuration and registry --------------------------------------------------------------

def test_scenario_builds_both_baselines_from_its_adaptive_section():
    """Oracle: the registry contract: the scenario's name selects the class, its [adaptive]
    section configures it."""
    sc = Scenario(controller="adaptive", dt=0.05,
                  adaptive=AdaptiveParams(gain=0.5, consensus=False))
    c = make_controller(sc)
    assert isinstance(c, AdaptiveController) and c.dt == 0.05
    assert c.params.gain == 0.5 and not c.params.consensus
    lc = make_controller(sc.replace(controller="lloyd"))
    assert isinstance(lc, LloydController) and lc.gain == 0.5
    assert {"adaptive", "lloyd"} <= set(REGISTRY.names())


def test_adaptive_section_round_trips_through_the_file_layout():
    """Oracle: Scenario.from_dict(to_dict(s)) == s, with the optional data_window omitted."""
    sc = Scenario(controller="adaptive", adaptive=AdaptiveParams(zeta=2.0e5, basis_per_axis=3))
    d = sc.to_dict()
    assert "data_window" not in d["adaptive"]
    assert Scenario.from_dict(d) == sc
    d["adaptive"]["data_window"] = 12
    assert Scenario.from_dict(d).adaptive.data_window == 12.0


@pytest.mark.parametrize("bad", [dict(gain=0.0), dict(a_min=0.0), dict(a_min=0.1, a_init=0.05),
                                 dict(basis_per_axis=0), dict(zeta=-1.0), dict(data_window=-1.0),
                                 dict(adapt_gain=-1e-7), dict(basis_width=0.0)])
def test_bad_adaptive_parameters_are_refused(bad):
    """Oracle: each range check in AdaptiveParams names its key."""
    with pytest.raises(ConfigError, match="adaptive."):
        AdaptiveParams(**bad)


def test_unknown_adaptive_key_is_refused_with_a_suggestion():
    """Oracle: the config layer's unknown-key message."""
    with pytest.raises(ConfigError, match="did you mean 'zeta'"):
        Scenario.from_dict({"scenario": {"controller": "adaptive"}, "adaptive": {"zeeta": 1.0}})


# --- the README example (examples/custom_controller.py) --------------------------------------

@pytest.fixture
def example_module():
    """Load the example by path; restore the controller registry afterwards."""
    import importlib.util
    from pathlib import Path

    import cocogames.controllers as controllers
    saved = controllers.REGISTRY.registered()
    path = Path(__file__).resolve().parents[1] / "examples" / "custom_controller.py"
    spec = importlib.util.spec_from_file_location("custom_controller_example", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    yield module
    for name in controllers.REGISTRY.registered():
        if name not in saved:
            controllers.REGISTRY.unregister(name)


def test_registered_controller_name_passes_scenario_validation(example_module):
    """Oracle: the registry contract: a name is refused (when the controller is built) until
    register() adds it, then make_controller builds the user's class."""
    from cocogames.controllers import register
    with pytest.raises(ConfigError, match="to_centre"):
        make_controller(Scenario(controller="to_centre"))
    register("to_centre", example_module.ToCentre)
    sc = Scenario(controller="to_centre", duration=5.0)
    assert isinstance(make_controller(sc), example_module.ToCentre)


def test_example_controller_flies_to_the_roi_mean(example_module):
    """Oracle: geometry: at 3 m/s from ~40 m away it reaches the mean and stops there."""
    roi = Roi.from_ue_positions(ue_positions(0) + [40.0, 0.0])
    pos = start_grid(4)
    ctrl = example_module.ToCentre(speed=3.0)
    for s in range(30):
        d = ctrl.act(observe(float(s), pos, roi))
        assert np.all(np.linalg.norm(d.command, axis=1) <= 3.0 + 1e-9)
        pos, _ = integrate_velocity(pos, d.command, 1.0, V_MAX)
    np.testing.assert_allclose(pos[:, :2], np.tile(roi.mean, (4, 1)), atol=1e-9)


def test_example_run_simulates(example_module):
    """Oracle: the README promise: run() returns metrics with avg_ue_rss_dbm (needs the
    simulator; skipped where cocogames.sim.simulator is not there yet)."""
    pytest.importorskip("cocogames.sim.simulator")
    metrics = example_module.run(duration=2.0)
    assert "avg_ue_rss_dbm" in metrics.columns and len(metrics) >= 2


@pytest.mark.golden
def test_lloyd_from_beliefs_gives_the_copying_centroids_floats(monkeypatch):
    """Oracle: the code path it replaced, in the same process. Lloyd from beliefs takes each
    UAV's mass and centroid from one pass over its mask (masked_moments); with the cells copied
    out and summed by numpy instead, 20 s of the city at n = 64 give the same trajectory and
    metrics to the last bit."""
    import cocogames.controllers.adaptive as adaptive

    sc = Scenario(preset="city", controller="lloyd", duration=20.0).replace(swarm__n_uavs=64)
    fast = simulate(sc)
    monkeypatch.setattr(adaptive, "_masked_centroid", lambda cells, phi, mine, area:
                        adaptive._centroid(cells[mine], phi[mine], area))
    copied = simulate(sc)
    pd.testing.assert_frame_equal(fast.trajectory, copied.trajectory, check_exact=True)
    cols = [c for c in fast.metrics.columns if not c.endswith("_time_s")]
    pd.testing.assert_frame_equal(fast.metrics[cols], copied.metrics[cols], check_exact=True)
