"""Checkpoints of long runs: a run resumed from its checkpoint against the same run made
without a break (two code paths in one process), checkpoints that must not be used, and a
sweep killed mid-run that `--resume` continues instead of starting over."""

import pickle

import pandas as pd
import pytest
from click.testing import CliRunner

import cocogames.sim.checkpoint as C
from cocogames.apps.cli import main
from cocogames.config import Scenario, SwarmParams
from cocogames.experiments import sweep
from cocogames.sim import Simulator, simulate

#: the metrics that are wall times (they differ between two runs of one scenario)
TIMED = ("stage_time_s", "coverage_time_s", "mean_field_time_s")


def _untimed(frame: pd.DataFrame) -> pd.DataFrame:
    return frame[[c for c in frame.columns if c not in TIMED]]


def _city(controller: str, **kw) -> Scenario:
    return Scenario(preset="city", swarm=SwarmParams(n_uavs=24)).replace(
        controller=controller, duration=8, **kw)


@pytest.mark.parametrize("controller,extra", [
    ("coco", {}), ("coco", {"game__threads": 2}), ("disk", {"game__threads": 2}),
    ("lloyd", {}),
    ("coco", {"information__mode": "perfect"})])
def test_resumed_run_equals_the_run_without_a_break(tmp_path, controller, extra):
    """Oracle: the same scenario run without a break in this process: after 3 stages, a
    checkpoint, loaded, runs the 6 stages left to the same metrics (but the wall times),
    trajectory, routing links and beliefs, exactly. The random streams, the message layer's
    beliefs and the UEs' walks all travel in the checkpoint."""
    sc = _city(controller, **extra)
    whole = simulate(sc)
    sim = Simulator(sc)
    for _ in range(3):
        sim.step()
    path = C.save_checkpoint(sim, tmp_path / "run.checkpoint", wall_time_s=12.5)
    del sim
    loaded = C.load_checkpoint(path, sc)
    assert loaded.why == "" and loaded.stage == 3
    executor = getattr(loaded.simulator.controller, "executor", None)
    if executor is not None:  # the run's own executor, not the one a controller travels with
        from cocogames.controllers import make_controller
        fresh = make_controller(sc).executor
        assert type(executor) is type(fresh) and executor.threads == fresh.threads
    resumed = loaded.simulator.run()
    assert not resumed.partial and len(resumed.metrics) == sc.n_stages
    pd.testing.assert_frame_equal(_untimed(resumed.metrics), _untimed(whole.metrics))
    pd.testing.assert_frame_equal(resumed.trajectory, whole.trajectory)
    pd.testing.assert_frame_equal(resumed.links, whole.links)
    pd.testing.assert_frame_equal(resumed.beliefs, whole.beliefs)
    assert resumed.wall_time_s > 12.5  # the stages before the checkpoint count


def test_checkpoint_of_another_scenario_or_version_or_truncated_is_not_used(tmp_path,
                                                                             monkeypatch):
    """Oracle: the checkpoint's own scenario, version and bytes. Another seed, another
    package version and a file cut in half each give their reason and no simulator;
    :meth:`Checkpointer.resume` then removes the file, and the run starts at stage 0."""
    sc = _city("disk")
    sim = Simulator(sc)
    sim.step()
    path = C.save_checkpoint(sim, tmp_path / "c")
    assert C.load_checkpoint(path, sc.replace(seed=1)).why == "checkpoint of another scenario"
    assert C.load_checkpoint(tmp_path / "none", sc).why == "no checkpoint"
    with monkeypatch.context() as m:
        m.setattr("cocogames.io.manifest.package_version", lambda: "9.9.9")
        assert C.load_checkpoint(path, sc).why.startswith("checkpoint of cocogames ")
    data = path.read_bytes()
    path.write_bytes(data[:len(data) // 2])
    assert C.load_checkpoint(path, sc).why.startswith("checkpoint unreadable")
    said = []
    ck = C.Checkpointer(path, on_skip=said.append)
    assert ck.resume(sc) is None and ck.why_not.startswith("checkpoint unreadable")
    assert not path.exists() and ck.resumed_from == 0
    assert said == [f"its checkpoint was not used ({ck.why_not}) and is removed; the run "
                    "starts at stage 0"]


def test_checkpointer_writes_on_its_period_and_not_after_the_last_stage(tmp_path):
    """Oracle: the period. With 0 s every stage but the last writes (the file then holds the
    last stage but one); with a period longer than the run none does; with every_s = 0 as
    the CLI's "never", nothing is written."""
    sc = _city("lloyd")
    ck = C.Checkpointer(tmp_path / "a", every_s=1e-9)
    ck.stretch = 0.0  # (the stretch after a slow write: the next test)
    Simulator(sc).run(checkpoint=ck)
    assert ck.written == sc.n_stages - 1
    assert C.load_checkpoint(tmp_path / "a", sc).stage == sc.n_stages - 1
    for every in (3600.0, 0.0):
        ck = C.Checkpointer(tmp_path / f"b{every}", every_s=every)
        Simulator(sc).run(checkpoint=ck)
        assert ck.written == 0 and not ck.path.exists()


def test_the_period_stretches_to_ten_times_the_last_write(tmp_path, monkeypatch):
    """Oracle: a hand-driven clock. With a 60 s period and writes that take 20 s, the next
    write waits 200 s (ten times the write), not 60 s: writing stays a tenth of the run."""
    clock = {"t": 0.0}
    monkeypatch.setattr(C.time, "perf_counter", lambda: clock["t"])
    writes = []

    def slow_save(sim, path, wall_time_s=0.0):
        writes.append(clock["t"])
        clock["t"] += 20.0

    monkeypatch.setattr(C, "save_checkpoint", slow_save)

    class Sim:  # what after_stage reads of a simulator
        done, wall_before_s = False, 0.0

    ck = C.Checkpointer(tmp_path / "c", every_s=60.0)
    for _ in range(60):  # stages of 10 s
        clock["t"] += 10.0
        ck.after_stage(Sim())
    assert writes[:3] == [60.0, 280.0, 500.0]  # then 200 s after each 20 s write ends


def test_a_backend_that_does_not_pickle_runs_on_without_checkpoints(tmp_path):
    """Oracle: the run without a checkpointer. A simulator holding something that cannot be
    pickled (as NS-3's C++ simulator) is not checkpointed: the checkpointer says why once,
    writes nothing, and the run's results are those of a run without it."""
    import threading
    sc = _city("disk")
    sim = Simulator(sc)
    sim.backend.unpicklable = threading.Lock()
    said = []
    ck = C.Checkpointer(tmp_path / "c", every_s=1e-9, on_skip=said.append)
    out = sim.run(checkpoint=ck)
    assert len(said) == 1 and "cannot be checkpointed" in said[0]
    assert ck.written == 0 and not ck.path.exists()
    pd.testing.assert_frame_equal(out.trajectory, simulate(sc).trajectory)


SWEEP = """
[sweep]
title = "checkpointed"
seeds = 1

[base]
preset = "city"
swarm.n_uavs = 16
duration = 9
game.threads = 1

[product]
controller = ["disk", "lloyd"]
"""


def test_a_sweep_killed_mid_run_resumes_from_the_checkpoint(tmp_path, monkeypatch):
    """Oracle: the same sweep run without a break. The first run is killed (an exception)
    just after its third checkpoint: it fails, its checkpoint stays; `coco sweep --resume`
    continues it from stage 3 (and says so), and every run's metrics and trajectory then
    equal the unbroken sweep's, with no checkpoint left behind."""
    path = tmp_path / "s.toml"
    path.write_text(SWEEP)
    clean = sweep(path, tmp_path / "clean", workers=1)
    assert not clean.failures
    real = C.save_checkpoint
    saved = []

    def dies_after_the_third(sim, p, wall_time_s=0.0):
        out = real(sim, p, wall_time_s)
        saved.append(sim.stage)
        if len(saved) == 3:
            raise RuntimeError("killed")
        return out

    with monkeypatch.context() as m:
        m.setattr(C, "save_checkpoint", dies_after_the_third)
        m.setattr(C.Checkpointer, "stretch", 0.0)  # a checkpoint after every stage
        first = sweep(path, tmp_path / "out", workers=1, checkpoint_every_s=1e-9)
    assert [o.error for o in first.failures] == ["RuntimeError: killed"]
    left = sorted(p.name for p in (tmp_path / "out" / "runs").rglob(".*.checkpoint"))
    assert left == [".seed-0.checkpoint"]
    from cocogames.experiments import load_sweep
    from cocogames.experiments.execute import work_left
    specs = load_sweep(path).runs()
    assert [(sp.label, k) for sp, k in work_left(specs, tmp_path / "out")] == [
        (first.failures[0].spec.label, 3)]  # what the preflight of the resume counts
    res = CliRunner().invoke(main, ["sweep", str(path), "--out", str(tmp_path / "out"),
                                    "--resume", "--workers", "1", "--yes", "--quiet"])
    assert res.exit_code == 0, res.output
    assert "continued 1 run from its checkpoint" in res.output
    assert "from stage 3" in res.output
    assert not list((tmp_path / "out" / "runs").rglob(".*.checkpoint*"))
    for spec in clean.runs["run"]:
        for name in ("metrics.parquet", "trajectory.parquet"):
            a = pd.read_parquet(tmp_path / "clean" / "runs" / spec / name)
            b = pd.read_parquet(tmp_path / "out" / "runs" / spec / name)
            pd.testing.assert_frame_equal(_untimed(a), _untimed(b))


def test_a_resumed_sweep_says_when_a_checkpoint_is_not_used(tmp_path):
    """Oracle: the checkpoint's bytes. A checkpoint cut short (a disk that filled up) under
    `coco sweep --resume`: the run says in one line, naming it, that its checkpoint was not
    used, and runs from stage 0 to the metrics of the unbroken sweep."""
    from cocogames.experiments import load_sweep
    path = tmp_path / "s.toml"
    path.write_text(SWEEP)
    clean = sweep(path, tmp_path / "clean", workers=1)
    spec = load_sweep(path).runs()[0]
    sim = Simulator(spec.scenario)
    sim.step()
    ck = C.save_checkpoint(sim, C.checkpoint_path(spec.path(tmp_path / "out")))
    ck.write_bytes(ck.read_bytes()[:-100])
    res = CliRunner().invoke(main, ["sweep", str(path), "--out", str(tmp_path / "out"),
                                    "--resume", "--workers", "1", "--yes", "--quiet"])
    assert res.exit_code == 0, res.output
    line = next(t for t in res.output.splitlines() if "checkpoint" in t)
    assert line.startswith(f"{spec.label}: its checkpoint was not used (checkpoint "
                           "unreadable (")  # the error's name: how the pickle was cut
    assert line.endswith(") and is removed; the run starts at stage 0")
    assert "continued" not in res.output and not ck.exists()
    for run in clean.runs["run"]:
        a = pd.read_parquet(tmp_path / "clean" / "runs" / run / "metrics.parquet")
        b = pd.read_parquet(tmp_path / "out" / "runs" / run / "metrics.parquet")
        pd.testing.assert_frame_equal(_untimed(a), _untimed(b))


def test_the_command_lines_default_period_is_the_librarys():
    """Oracle: :data:`CHECKPOINT_EVERY_S`. `coco sweep --checkpoint-every` writes the
    library's default as a literal (the command line does not import the simulator to start)."""
    option = next(p for p in main.commands["sweep"].params if p.name == "checkpoint_every")
    assert option.default == C.CHECKPOINT_EVERY_S


def test_runs_not_resumed_ignore_a_checkpoint_left_in_their_folder(tmp_path):
    """Oracle: the checkpoint's stage. The executor without ``resume`` (a batch starting over
    in a folder) starts every run at stage 0 and removes the checkpoint it finds."""
    from cocogames.experiments import load_sweep
    from cocogames.experiments.execute import execute
    path = tmp_path / "s.toml"
    path.write_text(SWEEP)
    spec = load_sweep(path).runs()[0]
    sim = Simulator(spec.scenario)
    sim.step()
    ck = C.checkpoint_path(spec.path(tmp_path / "out"))
    C.save_checkpoint(sim, ck)
    assert pickle.loads(ck.read_bytes())["stage"] == 1  # the header, first in the file
    assert C.checkpoint_stage(ck, spec.scenario) == 1
    assert C.checkpoint_stage(ck, spec.scenario.replace(seed=5)) == 0
    [outcome] = execute([spec], tmp_path / "out", workers=1, resume=False)
    assert outcome.ok and outcome.resumed_from == 0 and not ck.exists()
