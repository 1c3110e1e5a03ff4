"""`coco bench` runs and writes well-formed JSON (a smoke test: no timing is asserted)."""

import json

import pytest
from click.testing import CliRunner

from cocogames.apps import bench
from cocogames.apps.cli import main


def test_bench_quick_writes_json(tmp_path, monkeypatch):
    # a smaller quick subset keeps the test fast; the command path is the real one
    monkeypatch.setitem(bench.QUICK, "neighbours", (1, 2))
    monkeypatch.setitem(bench.QUICK, "swarm", (4, 8))
    monkeypatch.setitem(bench.QUICK, "run", False)
    monkeypatch.setitem(bench.QUICK, "export_size", (30, 3))
    out = tmp_path / "bench.json"
    png = tmp_path / "scaling.png"
    res = CliRunner().invoke(main, ["bench", "--quick", "--repeats", "2", "--json", str(out),
                                    "--plot", str(png)])
    assert res.exit_code == 0, res.output
    data = json.loads(out.read_text())
    assert data["quick"] is True
    groups = {c["group"] for c in data["cases"]}
    assert {"local", "swarm", "export"} <= groups
    exports = {c["params"]["format"]: c["params"] for c in data["cases"] if c["group"] == "export"}
    assert set(exports) == {"mcap", "rerun"}
    assert all(p["bytes"] > 0 and p["n_uavs"] == 30 for p in exports.values())
    for c in data["cases"]:
        assert c["repeats"] == len(c["times_s"]) >= 2
        assert c["min_s"] <= c["median_s"] <= c["max_s"]
        assert c["min_s"] > 0
    parts = {c["params"].get("part") for c in data["cases"] if c["group"] == "local"}
    assert parts == {"coverage", "mean_field", "total"}
    (fit,) = data["scaling"].values()
    assert set(fit) >= {"n_uavs", "median_s", "exponent"}
    assert png.stat().st_size > 0
    assert "median" in res.output


def test_local_instance_has_the_requested_size():
    pos, vel, roi, hops = bench.local_instance(8, 1000)
    assert pos.shape == (9, 3) and hops.shape == (9, 9)
    assert roi.n_cells == 1000
    assert abs(roi.weights.sum() - 1) < 1e-12


def test_run_with_the_scale_preset(tmp_path):
    out = tmp_path / "run"
    res = CliRunner().invoke(main, ["run", "--preset", "scale", "--uavs", "6", "--duration", "1",
                                    "--out", str(out), "-q"])
    assert res.exit_code == 0, res.output
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["scenario"], summary["n_uavs"], summary["n_ues"]) == ("scale", 6, 6)


def test_fit_scaling_recovers_a_power_law_over_its_range():
    """Oracle: t = 2e-3 n^1.1 from n = 1000 on, and a flat start below it that the fit over
    1000..10 000 must ignore; with fewer than two sizes in range every size is used."""
    ns = [8, 64, 256, 1000, 4000, 10000]
    t = [0.5, 0.5, 0.6] + [2e-3 * n ** 1.1 for n in ns[3:]]
    fit = bench.fit_scaling(ns, t)
    assert fit["fit_n_uavs"] == [1000, 4000, 10000]
    assert abs(fit["exponent"] - 1.1) < 1e-9 and abs(fit["prefactor_s"] - 2e-3) < 1e-12
    assert fit["exponent_all"] < 1.0
    small = bench.fit_scaling([8, 64], [1e-3 * 8 ** 2, 1e-3 * 64 ** 2])
    assert small["fit_n_uavs"] == [8, 64] and abs(small["exponent"] - 2.0) < 1e-9


def test_parts_absent_from_the_timings_are_not_zero():
    """Oracle: hand values. A simulator that records roi, network, controller and metrics
    (no messages, no recording): those four are medians over the repeats, the two others are
    absent ("–" in the table), and "other" is the total minus the four."""
    runs = [{"total": 1.0, "roi": 0.1, "network": 0.2, "controller": 0.4, "metrics": 0.2,
             "n_cells": 9, "coverage": "fixed", "threads": 1, "k": 3, "settle": "braking",
             "mean_neighbourhood": 2.0}] * 3
    p = bench._swarm_params(8, runs, None)
    assert p["parts"] == ["roi", "network", "controller", "metrics"]
    assert "messages_median_s" not in p and "recording_median_s" not in p
    assert abs(p["other_median_s"] - 0.1) < 1e-12
    res = {"cases": [{"group": "swarm", "name": "swarm/fixed/n8", "params": p,
                      "median_s": 1.0}]}
    (row,) = bench.format_parts(res)
    assert row[:3] == ("swarm/fixed/n8", "8", "1000.0")
    assert row[3:9] == ("100.0", "200.0", "–", "400.0", "200.0", "–")
    assert row[9:] == ("100.0", "–")


def test_an_isolated_swarm_case_reports_its_peak_memory():
    """Oracle: a fresh process that imported numpy and ran a stage holds more than 50 MB and
    (on this machine) far less than 4 GB; its timings are those of swarm_stage."""
    got = bench._swarm_case_isolated(4, "default", 1, 4)
    assert 50 < got["peak_rss_mb"] < 4096
    (run,) = got["runs"]
    assert run["total"] > 0 and {"network", "controller", "metrics"} <= set(run)


def test_quick_and_full_exclude_each_other():
    """Oracle: the CLI's rule; one line naming both options, exit status 2, nothing timed."""
    res = CliRunner().invoke(main, ["bench", "--quick", "--full"])
    assert res.exit_code == 2
    assert "--quick and --full exclude each other" in res.output
    assert len(res.output.strip().splitlines()) == 1


def test_full_suite_reaches_ten_thousand_uavs():
    """Oracle: issue 12's list of whole-stage sizes; --quick keeps the three smallest and
    the expected-coverage series stops at 1000."""
    assert bench.FULL["swarm"] == (8, 64, 256, 1000, 4000, 10000)
    assert bench.QUICK["swarm"] == (8, 64, 256)
    assert bench.FULL["swarm_max"] == {"expected": 1000}


def test_bench_times_the_air_to_ground_channel():
    """Oracle: the suite's own bookkeeping (no timing asserted): the ``channel`` group holds
    the A2G local stage and whole-swarm stage, each naming its log-distance twin, which the
    suite ran too, and the summary divides by it."""
    res = bench.run_bench(quick=True, repeats=2, neighbours=(1,), cells=(100,), swarm=(8,),
                          reference_neighbours=(), run=False, export=False,
                          a2g_local=((8, 100),),
                          a2g_swarm=(8,), city=())
    chan = [c for c in res["cases"] if c["group"] == "channel"]
    names = {c["name"] for c in res["cases"]}
    assert len(chan) == 3  # fixed and expected local stages, one swarm stage
    for c in chan:
        assert c["params"]["channel"] == "al_hourani-urban"
        assert c["params"]["twin"] in names
    assert "UE channel (issue 26)" in bench.markdown_summary(res)


def test_bench_times_altitude_decisions():
    """Oracle: the suite's own bookkeeping (no timing asserted): the ``altitude`` group holds
    the 147-action local stage naming its planar reference twin (which the suite ran), a
    whole-swarm stage with altitude decisions, the n-UAV estimate, which is the median of
    its timed local game times n, and the fast solver's local and whole-swarm stages under
    both UE channels, each naming a planar twin the suite ran."""
    res = bench.run_bench(quick=True, repeats=2, neighbours=(1,), cells=(100,), swarm=(4,),
                          reference_neighbours=(1,), run=False, export=False,
                          a2g_local=((8, 100),), a2g_swarm=(4,),
                          altitude_local=((1, 1000, "fixed"),), altitude_swarm=(4,),
                          altitude_estimate=(8,), altitude_fast_local=((8, 100, "fixed"),),
                          altitude_fast_swarm=(4,), altitude_fast_swarm_a2g=(4,), city=())
    alt = {c["name"]: c for c in res["cases"] if c["group"] == "altitude"}
    names = {c["name"] for c in res["cases"]}
    fast = {f"altitude/{k}/fast/{ch}/{x}" for ch in ("log_distance", "al_hourani-urban")
            for k, x in (("local", "fixed/N8/R100/total"), ("swarm", "n4"))}
    assert set(alt) == {"altitude/local/fixed/N1/R1000/total", "altitude/swarm/n4",
                        "altitude/swarm/n8/estimate"} | fast
    for name in ["altitude/local/fixed/N1/R1000/total", *fast]:
        assert alt[name]["params"]["twin"] in names  # the planar twin ran
    assert all(c["params"]["actions"] == 147 for c in alt.values())
    assert {alt[n]["params"]["solver"] for n in fast} == {"fast"}
    est = alt["altitude/swarm/n8/estimate"]
    assert est["params"]["estimate"] == est["median_s"] * 8
    assert "altitude decisions (issue 27)" in bench.markdown_summary(res)


def test_bench_times_the_process_executor_in_the_full_suite_only():
    """Oracle: the suite's own bookkeeping (no timing asserted): the full suite's
    ``executor`` group is n = 1000, the quick one has none; a small run of the case holds the
    processes' stage times and its thread twin's median."""
    assert bench.FULL["executor"] == (1000,) and bench.QUICK["executor"] == ()
    res = bench.run_bench(quick=True, repeats=1, neighbours=(1,), cells=(100,), swarm=(),
                          reference_neighbours=(), run=False, export=False, a2g_local=(),
                          altitude_local=(), negotiation=(), executor=(40,), city=())
    ex = [c for c in res["cases"] if c["group"] == "executor"]
    assert [c["name"] for c in ex] == ["executor/processes/n40"]
    assert ex[0]["params"]["threads_s"] > 0 and len(ex[0]["times_s"]) == 1
    assert bench.format_table(res) and bench.markdown_summary(res)  # the reports take it


def test_bench_times_connectivity_keeping_beside_its_twin():
    """Oracle: the suite's own bookkeeping (no timing asserted): the full suite's
    ``connectivity`` group is n = 8, 256, 1000 and the quick one n = 8; a small run of the
    case keeps the LMST links and holds its plain twin's median."""
    assert bench.FULL["connectivity"] == (8, 256, 1000) and bench.QUICK["connectivity"] == (8,)
    case = bench.connectivity_case(8, 1)
    assert case.name == "connectivity/n8" and case.params["keep_connected"] == "lmst"
    assert case.params["without_s"] > 0 and len(case.times_s) == 1


def test_bench_times_the_city_beside_its_paper_weights_twin():
    """Oracle: the suite's own bookkeeping (no timing asserted): the full suite's ``city``
    group is n = 1000 and the quick one n = 64; a small run of the case plays the preset's
    "reach" weights, holds its "roi" twin's median, and the summary shows it."""
    assert bench.FULL["city"] == (1000,) and bench.QUICK["city"] == (64,)
    case = bench.city_case(16, 1)
    assert case.name == "city/n16" and case.params["coverage_norm"] == "reach"
    assert case.params["roi_s"] > 0 and case.params["n_cells"] > 0 and len(case.times_s) == 1
    res = {"cases": [case.to_dict()]}
    assert "`city` stage" in bench.markdown_summary(res)


def test_bench_runs_only_the_groups_named_and_checkpoints_after_every_case():
    """Oracle: the suite's own bookkeeping (no timing asserted). With ``groups`` only those
    groups' cases run; the checkpoint sees the cases one by one, marked incomplete, and the
    final result is the last checkpoint's cases, marked complete. An unknown group is one
    line naming it, before anything is timed."""
    seen = []
    res = bench.run_bench(quick=True, repeats=1, neighbours=(1,), cells=(100,), swarm=(4,),
                          groups=["swarm", "city"], city=(8,),
                          checkpoint=lambda r: seen.append(r))
    assert {c["group"] for c in res["cases"]} == {"swarm", "city"}
    assert res["complete"] is True and res["groups"] == ["swarm", "city"]
    assert [len(r["cases"]) for r in seen] == list(range(1, len(res["cases"]) + 1))
    assert all(r["complete"] is False for r in seen)
    assert [c["name"] for c in seen[-1]["cases"]] == [c["name"] for c in res["cases"]]
    with pytest.raises(ValueError, match="unknown bench group 'swarms'"):
        bench.run_bench(quick=True, groups=["swarms"])
    res = CliRunner().invoke(main, ["bench", "--quick", "--groups", "local,nope"])
    assert res.exit_code == 2
    assert "unknown bench group 'nope'" in res.output and "Traceback" not in res.output


def test_bench_json_is_replaced_whole(tmp_path):
    """Oracle: the file's content. write_json leaves either the old file or the new one,
    never a temporary beside it."""
    path = tmp_path / "b.json"
    bench.write_json({"a": 1}, path)
    bench.write_json({"a": 2}, path)
    assert json.loads(path.read_text()) == {"a": 2}
    assert [p.name for p in tmp_path.iterdir()] == ["b.json"]
