"""The ``city`` preset (issue 24): its ROI (a union of teams' ellipses), its layout's counts
against the documented formulas, its walkers, its keys and its preflight estimate."""

import math

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from cocogames.config import CityParams, ConfigError, Scenario, SwarmParams, load_scenario
from cocogames.config.scenario import city_geometry, scenario_to_toml
from cocogames.models.roi import Roi
from cocogames.sim.preflight import _roi_cells, estimate
from cocogames.world.city import city_layout, city_roi, city_uav_state, team_of
from cocogames.world.swarm import initial_uav_state
from cocogames.world.ues import initial_ue_positions, make_ue_motion

_CHI2_95 = 5.991464547107979


def _city(n, **changes):
    sc = Scenario(preset="city", swarm=SwarmParams(n_uavs=n))
    return sc.replace(**changes) if changes else sc


def test_union_roi_weights_sum_to_one_and_are_the_mixture_density():
    """Oracles: the weights sum to 1 over the union (an invariant); the cells are exactly the
    union of the teams' own one-ellipse ROIs (Roi.from_ue_positions per team, brute force);
    and each weight is sum_h pi_h N(r; mu_h, Sigma_h) normalised, with scipy's
    multivariate_normal as the density (to 1e-12 relative)."""
    rng = np.random.default_rng(3)
    xy = np.concatenate([rng.normal([0, 0], [40, 20], (12, 2)),
                         rng.normal([300, 50], [20, 20], (5, 2)),
                         rng.normal([100, -250], [30, 60], (8, 2))])
    teams = np.repeat([0, 1, 2], [12, 5, 8])
    roi = Roi.from_teams(xy, teams)
    assert roi.weights.sum() == pytest.approx(1.0, abs=1e-12)
    own = [Roi.from_ue_positions(xy[teams == h]) for h in range(3)]
    union = {tuple(np.round(c, 6)) for r in own for c in r.cells}
    assert {tuple(np.round(c, 6)) for c in roi.cells} == union
    assert roi.n_cells == len(union)  # no cell twice
    dens = sum((teams == h).mean() * multivariate_normal(r.mean, r.cov).pdf(roi.cells)
               for h, r in enumerate(own))
    np.testing.assert_allclose(roi.weights, dens / dens.sum(), rtol=1e-12)
    assert len(roi.teams) == 3


def test_city_roi_of_a_drawn_city_sums_to_one_over_its_union():
    """Invariant: the simulator's ROI of the drawn 256-UAV city (8 hotspots) sums to 1 over
    its cells and holds every UE's cell but for the outliers of a 95 % ellipse."""
    sc = _city(256)
    xy = initial_ue_positions(sc)[:, :2]
    roi = city_roi(sc, xy)
    assert roi.weights.sum() == pytest.approx(1.0, abs=1e-12)
    assert len(roi.teams) == city_geometry(sc).hotspots
    cells = {tuple(c) for c in np.floor(roi.cells / 10.0).astype(int)}
    held = np.mean([tuple(c) in cells for c in np.floor(xy / 10.0).astype(int)])
    assert held > 0.85


@pytest.mark.parametrize("n", [8, 64, 256, 1000, 4000])
def test_counts_follow_n_as_documented(n):
    """Oracle: city_geometry's documented formulas by hand: H = max(3, round(n / 32)) (at
    most n // 2) hotspots, sizes by Zipf shares with 2 each, summing to the n UEs (one per
    UAV), largest first; D = max(2, ceil(n / 250)) depots of n // D or n // D + 1 UAVs;
    L = sqrt(n * 2500 / 0.35); and the layout draws exactly those counts."""
    sc = _city(n)
    g = city_geometry(sc)
    assert sc.ues.n_ues == n
    assert g.hotspots == max(1, min(max(3, round(n / 32)), n // 2))
    assert sum(g.team_sizes) == n and min(g.team_sizes) >= 2
    assert list(g.team_sizes) == sorted(g.team_sizes, reverse=True)
    zipf = np.array([1.0 / (h + 1) for h in range(g.hotspots)])
    ideal = 2 + (n - 2 * g.hotspots) * zipf / zipf.sum()
    assert np.all(np.abs(np.array(g.team_sizes) - ideal) < 1.0)
    assert g.depots == max(2, math.ceil(n / 250))
    assert sorted(set(g.depot_sizes)) in ([n // g.depots], [n // g.depots, n // g.depots + 1])
    assert sum(g.depot_sizes) == n
    assert g.side == pytest.approx(math.sqrt(n * 2500 / 0.35))
    if n <= 1000:
        layout = city_layout(sc)
        np.testing.assert_array_equal(np.bincount(layout.home), g.team_sizes)
        walkers = sum(round(0.2 * m) for m in g.team_sizes)
        assert layout.walking.sum() == walkers


@pytest.mark.parametrize("n", [64, 1000])
def test_depots_are_outside_the_city_and_its_hotspots(n):
    """Invariants: every UAV starts at rest outside the city's square (so outside every
    hotspot's 95 % ellipse, whose centres and circles lie inside it), the depots' centres
    are at the documented radius and angles 2 pi (k + 1/2) / D, on the swarm.spacing grid."""
    sc = _city(n)
    g = city_geometry(sc)
    pos, vel = initial_uav_state(sc)
    assert pos.shape == (n, 3) and not vel.any()
    assert np.all(np.max(np.abs(pos[:, :2]), axis=1) > g.side / 2)
    layout = city_layout(sc)
    for c, cov in zip(layout.centres, layout.covs):
        d = pos[:, :2] - c
        maha = np.einsum("ri,ij,rj->r", d, np.linalg.inv(cov), d)
        assert (maha > _CHI2_95).all()
    start = 0
    for k, count in enumerate(g.depot_sizes):
        block = pos[start:start + count, :2]
        start += count
        angle = 2 * math.pi * (k + 0.5) / g.depots
        centre = g.depot_radius * np.array([math.cos(angle), math.sin(angle)])
        side = math.ceil(math.sqrt(count))
        np.testing.assert_allclose(block.min(axis=0), centre - (side - 1) * sc.swarm.spacing / 2)
        gaps = np.diff(np.unique(np.round(block[:, 0], 6)))
        np.testing.assert_allclose(gaps, sc.swarm.spacing)
    np.testing.assert_array_equal(pos, city_uav_state(sc)[0])


def test_duration_is_the_farthest_travel_plus_the_settle_time():
    """Oracle: the duration formula by hand for n = 64: two depots of 32 UAVs (a 6 x 6 grid
    of 50 m: b = 5 * 50 / sqrt 2), radius L / sqrt 2 + b + 50, duration = ceil((radius +
    L / sqrt 2 + b) / 5 + 30) s; and every hotspot's 95 % ellipse lies within that reach of
    every UAV (an invariant the formula exists for)."""
    sc = _city(64)
    side = math.sqrt(64 * 2500 / 0.35)
    b = 5 * 50 / math.sqrt(2)
    radius = side / math.sqrt(2) + b + 50
    assert sc.duration == math.ceil((radius + side / math.sqrt(2) + b) / 5 + 30)
    pos, _ = initial_uav_state(sc)
    layout = city_layout(sc)
    reach = 5.0 * (sc.duration - 30)
    for c, cov in zip(layout.centres, layout.covs):
        far = np.sqrt(_CHI2_95 * np.linalg.eigvalsh(cov).max())
        assert np.hypot(*(pos[:, :2] - c).T).max() + far <= reach + 1e-9


def test_walkers_walk_to_another_hotspot_and_change_team_on_the_way():
    """Oracles: before ues.hold nobody moves; after it a walker covers ues.speed m per s in a
    straight line to its target and stops there (hand values); the others never move; a
    walker's target is drawn around a hotspot other than its home, and by its target it
    belongs to that team (the Mahalanobis-nearest rule), as do the UEs that stay at home but
    for a few outliers."""
    sc = _city(64)
    motion = make_ue_motion(sc)
    layout = city_layout(sc)
    w = layout.walking
    start = motion.pos.copy()
    motion.advance(0.0, 10.0)  # the hold
    np.testing.assert_array_equal(motion.pos, start)
    motion.advance(10.0, 2.0)
    step = np.linalg.norm(motion.pos[:, :2] - start[:, :2], axis=1)
    dist = np.linalg.norm(layout.target - start[:, :2], axis=1)
    np.testing.assert_allclose(step[w], np.minimum(3.0, dist[w]))
    assert not step[~w].any()
    for _ in range(200):
        motion.advance(12.0, 100.0)
    np.testing.assert_allclose(motion.pos[w, :2], layout.target[w], atol=1e-9)
    assert (layout.goal[w] != layout.home[w]).all()
    team = team_of(layout, motion.pos[:, :2], sc.roi.sigma_min)
    assert np.mean(team[w] == layout.goal[w]) > 0.8
    assert np.mean(team[~w] == layout.home[~w]) > 0.9


def test_city_keys_are_validated_and_round_trip(tmp_path):
    """Oracle: a bad [city] value is a one-line ConfigError naming the key; hotspot_walk
    outside the city is refused naming ues.motion; a city scenario written to TOML reads
    back equal (the library's own reader)."""
    with pytest.raises(ConfigError, match="city.fill"):
        CityParams(fill=0.9)
    with pytest.raises(ConfigError, match="city.uavs_per_depot"):
        CityParams(uavs_per_depot=0)
    with pytest.raises(ConfigError, match="city.walk_share"):
        CityParams(walk_share=1.5)
    with pytest.raises(ConfigError, match="ues.motion"):
        Scenario(preset="stationary").replace(ues__motion="hotspot_walk")
    path = tmp_path / "city.toml"
    path.write_text("[scenario]\npreset = \"city\"\n[swarm]\nn_uavs = 40\n[city]\nfill = 0.3\n")
    sc = load_scenario(path)
    assert sc.city.fill == 0.3 and sc.game.coverage_norm == "reach"
    path.write_text(scenario_to_toml(sc))
    assert load_scenario(path) == sc
    path.write_text("[scenario]\npreset = \"city\"\n[city]\nfil = 0.3\n")
    with pytest.raises(ConfigError, match="fil"):
        load_scenario(path)


def test_preflight_estimates_the_city():
    """Oracle: the drawn city's ROI cells (the simulator's) against the preflight's arithmetic
    estimate, within its stated factor of 3, at n = 64 and 1000; and its time grows with n."""
    times = []
    for n in (64, 1000):
        sc = _city(n)
        roi = city_roi(sc, initial_ue_positions(sc)[:, :2])
        cells, _ = _roi_cells(sc)
        assert roi.n_cells / 3 <= cells <= 3 * roi.n_cells
        times.append(estimate(sc).seconds)
    assert times[1] > 10 * times[0]


# stage times (s) measured in the city on the 2-core reference machine beside other jobs
# (docs/city.md): n = 1000's medians over the whole run (the table) and n = 4000's first stages
_MEASURED_STAGE_S = {(1000, "lloyd"): (0.93, 1.36), (1000, "disk"): (2.14, 2.24),
                     (1000, "coco"): (6.82, 7.00), (4000, "lloyd"): (7.0, 9.0),
                     (4000, "coco"): (15.0, 25.0)}


@pytest.mark.parametrize("n,controller", sorted(_MEASURED_STAGE_S))
def test_preflight_stage_time_is_within_its_factor_of_the_measured_one(n, controller):
    """Oracle: the measured stage times above. The preflight's stage estimate for each
    controller is within its stated factor of 3 of them (before Lloyd had its own terms it
    said 41 s a stage at n = 4000, and 35 ms for disk's 208 ms at n = 64)."""
    low, high = _MEASURED_STAGE_S[(n, controller)]
    stage = estimate(_city(n, controller=controller)).stage_seconds
    assert low / 3 <= stage <= 3 * high


def test_preflight_holds_the_runs_rows_and_lloyds_assignment():
    """Oracle: measured memory. CoCo at n = 4000 (1765 stages, about 110 000 pairs in N_i a
    stage: the running run's checkpoint) holds 4000 + 4000 trajectory rows and 110 000 belief
    rows a stage; building beliefs.parquet's frame at 1/8 of those rows (220 stages) peaked
    1.08 GB above the run, so about 8.6 GB for them all, and the trajectory's 14 M rows take
    56 B each in the run and 72 B in its frame: the estimate is within 3x of their sum. Lloyd
    with perfect information holds its [R, n, 2] differences (hand value: 24 B a cell and a
    UAV, 9.9 GB at n = 4000)."""
    coco = estimate(_city(4000, controller="coco"))
    measured = 8.6e9 + 1765 * 8000 * (56 + 72)
    assert measured / 3 <= coco.memory_bytes <= 3 * measured
    sc = _city(4000, controller="lloyd")
    cells, _ = _roi_cells(sc)
    perfect = estimate(sc.replace(information__mode="perfect"))
    assert perfect.memory_bytes - estimate(sc).memory_bytes >= 0.9 * 24.0 * cells * 4000


def test_a_small_city_run_moves_toward_the_hotspots():
    """Oracle: a statistical expectation on a short run (16 UAVs from 2 depots, 15 s): the
    swarm leaves the depots (mean speed > 1 m/s from t = 5 s) and the average UE RSS at the
    end is above the start; the ROI of every stage, rebuilt from its recorded UE positions,
    sums to 1 (invariant), and the result keeps the first and the last of them, equal to the
    ones rebuilt (a deterministic function of the positions)."""
    from cocogames.sim.simulator import simulate
    from cocogames.world.ues import roi_of
    sc = _city(16, duration=15.0, game__threads=1)
    res = simulate(sc)
    m = res.metrics
    assert (m.loc[m["t"] >= 5, "mean_speed"] > 1.0).all()
    assert m["avg_ue_rss_dbm"].iloc[-1] > m["avg_ue_rss_dbm"].iloc[0]
    ue = res.trajectory[res.trajectory["kind"] == "ue"]
    rebuilt = [roi_of(sc, ue[ue["t"] == t][["x", "y"]].to_numpy()) for t in m["t"]]
    for roi in rebuilt:
        assert roi.weights.sum() == pytest.approx(1.0, abs=1e-12)
    assert len(res.rois) == 2
    for kept, want in zip(res.rois, (rebuilt[0], rebuilt[-1])):
        np.testing.assert_array_equal(kept.cells, want.cells)
        np.testing.assert_array_equal(kept.weights, want.weights)


def test_progress_fields_by_hand():
    """Oracle: hand values on a made-up run: RSS -90, -85, -81, -80, -80 dBm gains 10 dB and
    first reaches 9 dB at t = 2; the stage times split there (medians of [1, 3] and [5, 7,
    9]); of three UAVs over the last 5 s one moves at 3-4-5 m/s, two below 0.5 m/s: 2/3 at
    rest; no positive gain, no time."""
    import pandas as pd

    from cocogames.sim.metrics import stage_time_split, time_to_gain_share, uavs_at_rest_fraction
    m = pd.DataFrame({"t": [0.0, 1, 2, 3, 4], "avg_ue_rss_dbm": [-90.0, -85, -81, -80, -80],
                      "stage_time_s": [1.0, 3, 5, 7, 9]})
    assert time_to_gain_share(m, 0.9) == 2.0
    assert stage_time_split(m, 2.0) == (2.0, 7.0)
    flat = m.assign(avg_ue_rss_dbm=[-80.0, -81, -80, -80, -80.5])
    assert time_to_gain_share(flat, 0.9) is None and stage_time_split(flat, None) == (None, None)
    rows = [{"t": float(t), "kind": "uav", "id": i, "vx": v, "vy": 0.0}
            for t in range(10) for i, v in enumerate([3.0 + 2.0 * (t % 2), 0.1, 0.4])]
    rows += [{"t": float(t), "kind": "ue", "id": 0, "vx": 9.0, "vy": 9.0} for t in range(10)]
    assert uavs_at_rest_fraction(pd.DataFrame(rows)) == pytest.approx(2 / 3)


def test_city_figure_tables_from_kept_records_equal_those_from_the_run_folders(tmp_path, capsys):
    """Oracle: two code paths over the same runs: experiments/city_figure.py's tables drawn from
    a sweep folder (16 UAVs, 12 s, disk and Lloyd) and from the records it kept of it
    (--keep) are the same text; each record's series is the run's metrics (t, average UE RSS)
    and its summary the run's summary.json; both draw the figure."""
    import importlib.util
    import json
    from pathlib import Path

    import pandas as pd

    from cocogames.experiments import sweep
    path = Path(__file__).parent.parent / "experiments" / "city_figure.py"
    spec = importlib.util.spec_from_file_location("city_figure", path)
    city_figure = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(city_figure)
    (tmp_path / "s.toml").write_text('[sweep]\nseeds = 1\n[base]\npreset = "city"\n'
                                     'duration = 12\nswarm.n_uavs = 16\ngame.threads = 1\n'
                                     '[product]\ncontroller = ["disk", "lloyd"]\n')
    root = sweep(tmp_path / "s.toml", tmp_path / "out", workers=1).root
    city_figure.main([str(root), "--out", str(tmp_path / "a"), "--keep", str(tmp_path / "kept")])
    from_folders = capsys.readouterr().out
    city_figure.main([str(tmp_path / "kept"), "--out", str(tmp_path / "b")])
    from_kept = capsys.readouterr().out
    assert from_kept == from_folders and "| 16 | lloyd | 1 |" in from_kept
    assert (tmp_path / "a" / "city.png").stat().st_size > 0
    assert (tmp_path / "b" / "city.png").stat().st_size > 0
    run = root / "runs" / "controller=lloyd" / "seed-0"
    record = json.loads((tmp_path / "kept" / "n_uavs-16_controller-lloyd_seed-0.json").read_text())
    metrics = pd.read_parquet(run / "metrics.parquet")
    assert record["series"]["t"] == metrics["t"].tolist()
    assert record["series"]["avg_ue_rss_dbm"] == metrics["avg_ue_rss_dbm"].tolist()
    summary = json.loads((run / "summary.json").read_text())
    assert {k: record[k] for k in summary} == summary
