"""`coco bench` runs and writes well-formed JSON (a smoke test: no timing is asserted)."""

import json

from click.testing import CliRunner

from cocogames.apps import bench
from cocogames.apps.cli import main


def test_bench_quick_writes_json(tmp_path, monkeypatch):
    # a smaller quick subset keeps the test fast; the command path is the real one
    monkeypatch.setitem(bench.QUICK, "neighbours", (1, 2))
    monkeypatch.setitem(bench.QUICK, "swarm", (4, 8))
    monkeypatch.setitem(bench.QUICK, "run", False)
    out = tmp_path / "bench.json"
    png = tmp_path / "scaling.png"
    res = CliRunner().invoke(main, ["bench", "--quick", "--repeats", "2", "--json", str(out),
                                    "--plot", str(png)])
    assert res.exit_code == 0, res.output
    data = json.loads(out.read_text())
    assert data["quick"] is True
    groups = {c["group"] for c in data["cases"]}
    assert {"local", "swarm"} <= groups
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
