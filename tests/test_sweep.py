"""`coco sweep`: a tiny sweep against the same runs made one by one, its tables against numbers
computed by hand from those runs, resume after an interruption, and bad sweep files."""

import json
import math

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from cocogames import simulate
from cocogames.config import ConfigError
from cocogames.experiments import load_sweep, parse_sweep, sweep
from cocogames.sim.result import SUMMARY_FIELDS

#: the summary fields that are timings (they differ between two runs of one scenario)
TIMINGS = ["wall_time_s", "mean_stage_time_s", "stage_time_dispersal_s", "stage_time_after_s"]

TINY = """
[sweep]
title = "tiny"
seeds = 2

[base]
duration = 4
swarm.n_uavs = 3
game.threads = 1

[variants.default]
label = "default"

[variants.perfect]
label = "perfect information"
information.mode = "perfect"

[[tables]]
name = "main"
fields = ["final_avg_ue_rss_dbm", {field = "settled", stats = ["sum"]}]
against = "default"
paired = ["final_avg_ue_rss_dbm"]
per_seed = ["rss_gain_db"]

[[figures]]
name = "rss"
x = "variant"
y = ["final_avg_ue_rss_dbm"]
"""


def _write(tmp_path, text, name="S.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("sweep")
    path = _write(tmp, TINY)
    return path, sweep(path, tmp / "out", workers=1)


@pytest.mark.golden
def test_tiny_sweep_equals_the_runs_made_one_by_one(tiny):
    """Oracle: the same scenarios (base + variant, each seed) simulated one by one with
    simulate() in this process: every summary field but the timings and every metric but the
    stage times are exactly equal."""
    path, res = tiny
    sw = load_sweep(path)
    assert not res.failures and len(res.runs) == 4
    assert [r.label for r in sw.runs()] == list(res.runs["run"])
    for spec, (_, row) in zip(sw.runs(), res.runs.iterrows()):
        assert spec.scenario.swarm.n_uavs == 3 and spec.scenario.duration == 4
        assert spec.scenario.information.mode == ("perfect" if spec.variant == "perfect"
                                                  else "network")
        direct = simulate(spec.scenario)
        want = direct.summary()
        for field in SUMMARY_FIELDS:
            if field not in TIMINGS:
                got = row[field]
                same = (got == want[field]) or (got is None and want[field] is None) or (
                    isinstance(got, float) and math.isnan(got) and want[field] is None)
                assert same, (spec.label, field, got, want[field])
        written = pd.read_parquet(spec.path(res.root) / "metrics.parquet")
        keep = [c for c in written.columns if not c.endswith("_time_s")]
        pd.testing.assert_frame_equal(written[keep], direct.metrics[keep])


def test_tiny_sweep_tables_are_the_numbers_of_its_runs(tiny):
    """Oracle: numpy on summary.csv's rows by hand: a group's mean and standard error
    (ddof 1 / sqrt n), the count of settled runs, and the paired difference seed by seed
    against the reference variant."""
    path, res = tiny
    runs = pd.read_csv(res.root / "summary.csv")
    table = json.loads((res.root / "tables.json").read_text())["tables"][0]
    rows = {r["keys"]["variant"]: r for r in table["rows"]}
    for name in ("default", "perfect"):
        v = runs[runs["variant"] == name]["final_avg_ue_rss_dbm"].to_numpy()
        st = rows[name]["fields"]["final_avg_ue_rss_dbm"]
        assert st["mean"] == pytest.approx(v.mean(), abs=1e-12)
        assert st["se"] == pytest.approx(v.std(ddof=1) / np.sqrt(2), abs=1e-12)
        assert rows[name]["fields"]["settled"]["sum"] == runs[runs["variant"] == name][
            "settled"].sum()
    d = (runs[runs["variant"] == "perfect"]["final_avg_ue_rss_dbm"].to_numpy()
         - runs[runs["variant"] == "default"]["final_avg_ue_rss_dbm"].to_numpy())
    assert rows["default"]["reference"] and rows["default"]["paired"][
        "final_avg_ue_rss_dbm"] is None
    paired = rows["perfect"]["paired"]["final_avg_ue_rss_dbm"]
    assert paired["mean"] == pytest.approx(d.mean(), abs=1e-12)
    assert paired["se"] == pytest.approx(d.std(ddof=1) / np.sqrt(2), abs=1e-12)
    md = (res.root / "tables.md").read_text()
    assert f"{d.mean():.2f} ± {d.std(ddof=1) / np.sqrt(2):.2f}" in md
    assert "| seed | default | perfect information |" in md
    assert (res.root / "rss.png").stat().st_size > 10_000
    assert (res.root / "sweep.toml").read_text() == TINY


class Interrupt(Exception):
    pass


def test_resume_after_an_interrupted_sweep(tiny, tmp_path):
    """Oracle: the uninterrupted sweep's summary.csv (timings dropped). A sweep stopped after
    its second run and resumed reuses both finished runs and ends with the same table."""
    path, whole = tiny
    done = []

    def stop_after_two(outcome):
        done.append(outcome)
        if len(done) == 2:
            raise Interrupt

    with pytest.raises(Interrupt):
        sweep(path, tmp_path / "part", workers=1, progress=stop_after_two)
    assert not (tmp_path / "part" / "summary.csv").exists()
    kept = {o.spec.path(tmp_path / "part"): (o.spec.path(tmp_path / "part")
                                              / "summary.json").stat().st_mtime_ns
            for o in done}
    resumed = sweep(path, tmp_path / "part", workers=1, resume=True)
    assert sum(o.skipped for o in resumed.outcomes) == 2
    assert {p: (p / "summary.json").stat().st_mtime_ns for p in kept} == kept
    a = pd.read_csv(whole.root / "summary.csv").drop(columns=TIMINGS)
    b = pd.read_csv(tmp_path / "part" / "summary.csv").drop(columns=TIMINGS)
    pd.testing.assert_frame_equal(a, b)


def test_an_existing_folder_needs_resume(tiny):
    """Oracle: the reproduction's rule: a second sweep into a folder is refused."""
    from cocogames.io.files import OutputExists
    path, res = tiny
    with pytest.raises(OutputExists):
        sweep(path, res.root)


PRODUCT = """
[sweep]
seeds = [3, 5]
[base]
duration = 2
[product]
controller = ["coco", "disk"]
game.hop_limit = [1, 3]
"""


def test_a_product_makes_every_combination_and_pairs_on_a_key(tmp_path):
    """Oracle: a hand count: 2 controllers x 2 hop limits = 4 variants, named by their values,
    each scenario carrying its values; a reference given as a product key pairs every other
    value with it (the reference rows say so). No run is made (parsing only)."""
    text = PRODUCT + """
[[tables]]
name = "t"
by = ["game.hop_limit"]
fields = ["final_avg_ue_rss_dbm"]
against = {game.hop_limit = 3}
"""
    sw = load_sweep(_write(tmp_path, text))
    assert [v.name for v in sw.variants] == ["controller=coco,hop_limit=1",
                                             "controller=coco,hop_limit=3",
                                             "controller=disk,hop_limit=1",
                                             "controller=disk,hop_limit=3"]
    assert sw.variant_keys == ("controller", "game.hop_limit")
    assert [(v.scenario.controller, v.scenario.game.hop_limit) for v in sw.variants] == [
        ("coco", 1), ("coco", 3), ("disk", 1), ("disk", 3)]
    assert sw.seeds == (3, 5) and len(sw.runs()) == 8
    assert sw.tables[0].against == (("game.hop_limit", 3),)


def test_only_keeps_the_variants_with_the_values_given(tmp_path):
    """Oracle: hand-picked subsets of the 2 x 2 product: by full or short key, a list of
    values, two keys together; the variants kept are the whole sweep's (same folder names
    and scenarios), and the command line names them. No run is made."""
    sw = load_sweep(_write(tmp_path, PRODUCT))
    one = sw.restricted(["controller=disk", "hop_limit=3"])
    assert [v.name for v in one.variants] == ["controller=disk,hop_limit=3"]
    assert one.variants[0] == sw.variant("controller=disk,hop_limit=3")
    assert len(one.runs()) == 2
    both = sw.restricted({"game.hop_limit": [1, 3]})
    assert both.variants == sw.variants
    coco = sw.restricted(["controller=coco"])
    assert [v.name for v in coco.variants] == ["controller=coco,hop_limit=1",
                                               "controller=coco,hop_limit=3"]
    from cocogames.experiments import command_line
    assert command_line(one).endswith("--only controller=disk --only game.hop_limit=3")


@pytest.mark.parametrize("only, needle", [
    (["hops=3"], "'hops' is not a variant key of S; its variant keys are controller, "
                 "game.hop_limit"),
    (["game.hop_limit=2"], "no variant of S has game.hop_limit = 2; its values are 1, 3"),
    (["controller"], "'controller' is not KEY=VALUE"),
    (["controller="], "'controller=' is not KEY=VALUE"),
])
def test_only_with_a_bad_key_or_value_names_it(tmp_path, only, needle):
    """Oracle: the message, one line, naming the key or value and what there is instead."""
    sw = load_sweep(_write(tmp_path, PRODUCT))
    with pytest.raises(ConfigError, match="^--only: ") as err:
        sw.restricted(only)
    assert needle in str(err.value) and "\n" not in str(err.value)


def test_cli_only_runs_part_of_a_sweep_and_resume_adds_the_rest(tmp_path):
    """Oracle: run counts and file times: --only variant=perfect makes the one perfect run
    (tables.md names the command with --only); the whole sweep resumed in the same folder
    reuses it untouched and makes the other. A bad --only is one line, exit status 1 (as a bad
    sweep file)."""
    from cocogames.apps.cli import main
    path = _write(tmp_path, TINY)
    out = tmp_path / "o"
    args = ["sweep", str(path), "--seeds", "1", "--workers", "1", "--out", str(out), "-q"]
    result = CliRunner().invoke(main, [*args, "--only", "variant=perfect"])
    assert result.exit_code == 0, result.output
    assert "1 runs done" in result.output
    assert list(pd.read_csv(out / "summary.csv")["variant"]) == ["perfect"]
    assert "--only variant=perfect" in (out / "tables.md").read_text()
    kept = out / "runs" / "perfect" / "seed-0" / "summary.json"
    mtime = kept.stat().st_mtime_ns
    result = CliRunner().invoke(main, [*args, "--resume"])
    assert result.exit_code == 0, result.output
    assert "2 runs done (1 already complete)" in result.output
    assert kept.stat().st_mtime_ns == mtime
    assert sorted(pd.read_csv(out / "summary.csv")["variant"]) == ["default", "perfect"]
    bad = CliRunner().invoke(main, [*args, "--resume", "--only", "variant=fast"])
    assert bad.exit_code == 1 and "Traceback" not in bad.output
    assert "no variant of S has variant = fast; its values are default, perfect" in bad.output


def test_paired_differences_of_a_product_by_hand():
    """Oracle: a hand-made summary table: two seeds, hop limits 1 and 3 under two
    controllers; the difference k=1 minus k=3 is -1 and -3 (coco) and 0 and 0 (disk), so the
    k=1 row (over both controllers) has mean -1, s.e. std([-1,-3,0,0])/2, 2 of 4 pairs equal."""
    from cocogames.experiments import make_table
    sw = parse_sweep({"sweep": {"seeds": 2}, "base": {"duration": 2},
                      "product": {"controller": ["coco", "disk"], "game": {"hop_limit": [1, 3]}},
                      "tables": [{"name": "t", "by": ["game.hop_limit"],
                                  "fields": ["final_avg_ue_rss_dbm"],
                                  "against": {"game": {"hop_limit": 3}},
                                  "paired_stats": ["mean", "se", "equal"]}]})
    rss = {("coco", 1): [-71.0, -73.0], ("coco", 3): [-70.0, -70.0],
           ("disk", 1): [-75.0, -75.0], ("disk", 3): [-75.0, -75.0]}
    runs = pd.DataFrame([{"controller": c, "game.hop_limit": k, "seed": s,
                          "final_avg_ue_rss_dbm": v[s]} for (c, k), v in rss.items()
                         for s in (0, 1)])
    t = make_table(sw.tables[0], runs, sw)
    k1, k3 = t["rows"]
    assert k3["reference"] and not k1["reference"]
    p = k1["paired"]["final_avg_ue_rss_dbm"]
    assert p["mean"] == -1.0 and p["equal"] == 2 and p["n"] == 4
    assert p["se"] == pytest.approx(np.std([-1, -3, 0, 0], ddof=1) / 2, abs=1e-12)
    assert k1["fields"]["final_avg_ue_rss_dbm"]["mean"] == -73.5


@pytest.mark.parametrize("change,needle", [
    (("[[tables]]\nname", "[[tables]]\nnmae"), "'tables[0].nmae'"),                   # unknown key
    (("swarm.n_uavs = 3", "swarm.n_uav = 3"), "'swarm.n_uav'"),                      # unknown scenario key
    (('information.mode = "perfect"', 'information.mode = "perfekt"'), "information.mode"),  # bad value
    (("swarm.n_uavs = 3", "swarm.n_uavs = 0"), "swarm.n_uavs"),                      # bad value
    (("[base]\n", "[bsae]\n"), "'bsae'"),                                            # missing base
    (('against = "default"', 'against = "defualt"'), "tables[0].against"),           # unknown variant
    (("seeds = 2", "seeds = -1"), "sweep.seeds"),
    (('fields = ["final_avg_ue_rss_dbm"', 'fields = ["final_rss"'), "tables[0].fields[0]"),
    (('x = "variant"', 'x = "controller"'), "figures[0].x"),
])
def test_bad_sweep_files_give_one_line_naming_the_key(tmp_path, change, needle):
    """Oracle: the scenario file's rule: a ConfigError of one line naming the key (and the
    file), before any run; the command line prints it as one line with exit status 1."""
    old, new = change
    assert old in TINY
    path = _write(tmp_path, TINY.replace(old, new, 1), "bad.toml")
    with pytest.raises(ConfigError) as err:
        load_sweep(path)
    msg = str(err.value)
    assert needle in msg and "bad.toml" in msg and "\n" not in msg, msg
    from cocogames.apps.cli import main
    result = CliRunner().invoke(main, ["sweep", str(path), "--out", str(tmp_path / "o")])
    assert result.exit_code == 1 and needle in result.output
    assert len(result.output.strip().splitlines()) == 1, result.output
    assert not (tmp_path / "o").exists()


def test_missing_base_names_it(tmp_path):
    """Oracle: the rule that every sweep names its base: the message says [base] is missing."""
    path = _write(tmp_path, TINY.replace("[base]\n", "[bsae]\n"))
    with pytest.raises(ConfigError, match="unknown section or key 'bsae'"):
        load_sweep(path)
    with pytest.raises(ConfigError, match=r"^\[base\] missing"):
        parse_sweep({"sweep": {"seeds": 1}})


def test_cli_sweep_runs_and_says_where(tmp_path):
    """Oracle: exit status 0, the run count and the output files named; --seeds overrides
    the file's seeds (one seed: 2 runs) and tables.md names the command with it."""
    from cocogames.apps.cli import main
    path = _write(tmp_path, TINY)
    out = tmp_path / "o"
    result = CliRunner().invoke(main, ["sweep", str(path), "--seeds", "1", "--workers", "1",
                                       "--out", str(out), "-q"])
    assert result.exit_code == 0, result.output
    assert "2 runs done" in result.output and "tables.md" in result.output
    assert len(pd.read_csv(out / "summary.csv")) == 2
    assert "--seeds 1`" in (out / "tables.md").read_text()


def test_every_sweep_file_in_experiments_loads():
    """Oracle: the sweep file's own checks (every scenario, field and key), over every file
    in experiments/; each declares at least one table."""
    from pathlib import Path
    files = sorted((Path(__file__).resolve().parents[1] / "experiments").glob("*.toml"))
    assert len(files) >= 9
    for path in files:
        sw = load_sweep(path)
        assert sw.variants and sw.tables, path


@pytest.mark.parametrize("name,backends", [("reproduction_information", ("analytic",)),
                                           ("ns3_reproduce", ("ns3", "analytic"))])
def test_the_reproduction_sweeps_plan_the_reproductions_scenarios(name, backends):
    """Oracle: coco reproduce's planner (plan_runs) for the same experiments at k = 3: every
    variant's scenario equals the reproduction's (so the runs, seed by seed, are the same)."""
    from pathlib import Path

    from cocogames import Scenario
    from cocogames.apps import reproduce as R
    sw = load_sweep(Path(__file__).resolve().parents[1] / "experiments" / f"{name}.toml")
    modes = ("network", "perfect") if "information.mode" in sw.variant_keys else ("network",)
    plan = {}
    for backend in backends:
        for mode in modes:
            base = Scenario().replace(game__threads=1, information__mode=mode)
            experiments = {R.Experiment(*v.value("variant").split("-")): [(n, 3) for n in
                                                                            (3, 5, 8)]
                           for v in sw.variants}
            for spec in R.plan_runs(trials=1, backend=backend, base=base,
                                    experiments=experiments):
                plan[(spec.experiment.name, spec.n_uavs, backend, mode)] = spec.scenario
    for v in sw.variants:
        keys = dict(v.keys)
        key = (keys["variant"], keys["swarm.n_uavs"], keys.get("backend", "analytic"),
               keys.get("information.mode", "network"))
        assert v.scenario == plan[key], v.name
    assert len(sw.variants) == len(plan)


def test_ray_gives_the_same_runs_as_the_pool(tiny, tmp_path):
    """Oracle: the process pool's summary.csv for the same sweep (timings dropped): the sweep
    runs on the reproduction's executor, Ray included."""
    pytest.importorskip("ray")
    path, pool = tiny
    ray = sweep(path, tmp_path / "ray", ray=True, workers=2)
    assert not ray.failures
    a = pd.read_csv(pool.root / "summary.csv").drop(columns=TIMINGS)
    b = pd.read_csv(tmp_path / "ray" / "summary.csv").drop(columns=TIMINGS)
    pd.testing.assert_frame_equal(a, b)


@pytest.mark.parametrize("workers", [1, 2])
def test_a_sweep_reports_each_running_runs_stages(tmp_path, workers):
    """Oracle: each run's own stage count. In this process and on the pool, every run's
    stages reach the ``stages`` callback in this process, in order, ending at (its stages,
    its stages)."""
    path = _write(tmp_path, TINY)
    heard: dict = {}
    res = sweep(path, tmp_path / "out", workers=workers,
                stages=lambda label, done, total: heard.setdefault(label, []).append(
                    (done, total)))
    assert not res.failures
    assert sorted(heard) == sorted(res.runs["run"])
    for label, seen in heard.items():
        total = load_sweep(path).runs()[0].scenario.n_stages
        assert seen[-1] == (total, total), label
        assert [d for d, _ in seen] == sorted(d for d, _ in seen)
