"""The `coco` command: end to end into a temporary folder, repeatability, and bad input."""

import json

import pandas as pd
import pytest
from click.testing import CliRunner

from cocogames.apps.cli import main
from cocogames.sim.metrics import METRIC_COLUMNS
from cocogames.sim.result import RUN_FILES


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("cli") / "run"
    result = CliRunner().invoke(main, ["run", "--duration", "3", "--out", str(out)])
    assert result.exit_code == 0, result.output
    return out, result


def test_run_writes_every_output(first_run):
    """Oracle: the documented file list, the SPEC §9 columns, and the summary table text."""
    out, result = first_run
    assert sorted(p.name for p in out.iterdir()) == sorted(RUN_FILES)
    metrics = pd.read_parquet(out / "metrics.parquet")
    assert list(metrics.columns) == list(METRIC_COLUMNS)
    assert len(metrics) == 4
    summary = json.loads((out / "summary.json").read_text())
    assert summary["n_uavs"] == 5 and summary["duration_s"] == 3.0
    assert "final average UE RSS" in result.output and str(out) in result.output.replace("\n", "")


def test_config_toml_repeats_the_run_exactly(first_run, tmp_path):
    """Oracle: the first run's trajectory, compared with a rerun from its config.toml."""
    out, _ = first_run
    again = tmp_path / "again"
    result = CliRunner().invoke(main, ["run", str(out / "config.toml"), "--out", str(again), "-q"])
    assert result.exit_code == 0, result.output
    pd.testing.assert_frame_equal(pd.read_parquet(out / "trajectory.parquet"),
                                  pd.read_parquet(again / "trajectory.parquet"))


def test_existing_folder_is_refused_without_force(first_run):
    """Oracle: exit status 1, a one-line message, and the folder left untouched."""
    out, _ = first_run
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    result = CliRunner().invoke(main, ["run", "--duration", "1", "--out", str(out)])
    assert result.exit_code == 1
    assert "already exists" in result.output and "--force" in result.output
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir()} == before


def test_force_overwrites(tmp_path):
    """Oracle: with --force the second run replaces the first (its duration is in the summary)."""
    out = tmp_path / "r"
    runner = CliRunner()
    assert runner.invoke(main, ["run", "--duration", "1", "--out", str(out), "-q"]).exit_code == 0
    assert runner.invoke(main, ["run", "--duration", "2", "--out", str(out), "-q",
                                "--force"]).exit_code == 0
    assert json.loads((out / "summary.json").read_text())["duration_s"] == 2.0


@pytest.mark.parametrize("text,needle", [
    ("[swarm]\nn_uav = 3\n", "unknown key 'swarm.n_uav'"),
    ("[scenario]\nduration = -1.0\n", "scenario.duration"),
    ("[swarm]\nn_uavs = 0\n", "need at least one UAV"),
])
def test_bad_scenario_file_gives_one_line_and_no_traceback(tmp_path, text, needle):
    """Oracle: exit status 1, the key named, the file named, no Python traceback."""
    cfg = tmp_path / "bad.toml"
    cfg.write_text(text)
    result = CliRunner().invoke(main, ["run", str(cfg), "--out", str(tmp_path / "o")])
    assert result.exit_code == 1
    assert needle in result.output and "bad.toml" in result.output
    assert "Traceback" not in result.output
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("args", [["--uavs", "0"], ["--duration", "-3"], ["--preset", "x"]])
def test_bad_options_are_refused(args, tmp_path):
    """Oracle: click's usage error (exit status 2) naming the option."""
    result = CliRunner().invoke(main, ["run", *args, "--out", str(tmp_path / "o")])
    assert result.exit_code == 2
    assert args[0] in result.output


def test_help_texts_describe_the_commands():
    """Oracle: the help names the default job and every option the issue lists."""
    runner = CliRunner()
    top = runner.invoke(main, ["--help"]).output
    assert "coco run" in top
    run_help = runner.invoke(main, ["run", "--help"]).output
    for opt in ["--preset", "--uavs", "--ues", "--duration", "--seed", "--hop-limit", "--coverage",
                "--solve", "--out", "--force", "--controller", "--backend"]:
        assert opt in run_help


@pytest.mark.parametrize("controller", ["coco", "disk", "adaptive", "lloyd"])
def test_every_controller_from_the_cli_on_the_moving_preset(controller, tmp_path):
    """Oracle: exit status 0 and the same metric columns for each controller."""
    out = tmp_path / controller
    result = CliRunner().invoke(main, ["run", "--preset", "moving", "--duration", "3",
                                       "--controller", controller, "--out", str(out), "-q"])
    assert result.exit_code == 0, result.output
    assert list(pd.read_parquet(out / "metrics.parquet").columns) == list(METRIC_COLUMNS)


def test_unknown_controller_is_refused_with_the_choices(tmp_path):
    """Oracle: a one-line error naming the bad value and suggesting the closest name."""
    result = CliRunner().invoke(main, ["run", "--controller", "lloid", "--out",
                                       str(tmp_path / "o")])
    assert result.exit_code == 1
    assert "unknown controller 'lloid'" in result.output
    assert "did you mean 'lloyd'" in result.output and "Traceback" not in result.output
    assert not (tmp_path / "o").exists()  # refused before anything was written


def test_a_users_controller_runs_from_the_cli_and_its_config_replays(tmp_path, still_module):
    """Oracle: the written config.toml names the controller as module:Class, and replaying it
    gives the same trajectory file; the user's controller (hold still) leaves every UAV at
    speed 0."""
    import subprocess
    import sys

    import pandas as pd
    still_module("my_ctrl")
    cli = [sys.executable, "-m", "cocogames.apps.cli", "run", "-q", "--duration", "3"]
    first = subprocess.run(cli + ["--controller", "my_ctrl:Still", "--out", "a"], cwd=tmp_path,
                           capture_output=True, text=True)
    assert first.returncode == 0, first.stderr
    assert 'controller = "my_ctrl:Still"' in (tmp_path / "a" / "config.toml").read_text()
    again = subprocess.run([sys.executable, "-m", "cocogames.apps.cli", "run", "-q",
                            "a/config.toml", "--out", "b"], cwd=tmp_path, capture_output=True,
                           text=True)
    assert again.returncode == 0, again.stderr
    ta = pd.read_parquet(tmp_path / "a" / "trajectory.parquet")
    tb = pd.read_parquet(tmp_path / "b" / "trajectory.parquet")
    assert ta.equals(tb)
    assert (ta[ta["kind"] == "uav"][["vx", "vy"]] == 0).all().all()
