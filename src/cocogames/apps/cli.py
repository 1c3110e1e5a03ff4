"""The ``coco`` command line."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from cocogames.config import PRESETS, ConfigError
from cocogames.config.sections import COVERAGE_MODES, INFORMATION_MODES, SOLVE_MODES

CONTEXT = dict(help_option_names=["-h", "--help"], max_content_width=100)


class CocoGroup(click.Group):
    """Turns the library's user errors into one-line messages instead of tracebacks."""

    def invoke(self, ctx):
        from cocogames.io.files import OutputExists
        try:
            return super().invoke(ctx)
        except (ConfigError, OutputExists) as exc:
            raise click.ClickException(str(exc)) from None


def _plugin_help(registry, default: str) -> str:
    """``a, b, c or package.module:Class  [default: a]`` from a registry's names."""
    return (f"{', '.join(registry.names())} or package.module:Class.  [default: {default}]")


def _controller_help() -> str:
    from cocogames.controllers import REGISTRY
    return "Controller: " + _plugin_help(REGISTRY, "coco")


def _backend_help() -> str:
    from cocogames.network import REGISTRY
    return "Network model: " + _plugin_help(REGISTRY, "analytic")


class _LazyHelpOption(click.Option):
    """An option whose help text is computed when help is shown (from a plug-in registry)."""

    def __init__(self, *args, help_factory=None, **kwargs):
        super().__init__(*args, **kwargs)
        self._help_factory = help_factory

    def get_help_record(self, ctx):
        if self._help_factory is not None:
            self.help = self._help_factory()
        return super().get_help_record(ctx)


@click.group(cls=CocoGroup, context_settings=CONTEXT)
@click.version_option(package_name="cocogames", prog_name="coco")
def main():
    """CoCo games: communication-aware coverage for UAV swarms.

    A team of UAVs gives wireless coverage to users (UEs) over a region of interest. Each UAV
    plays a graphical game with its multi-hop network neighbours, solved by mean-field
    variational inference (Fernando, Senanayake, Swany, IEEE RA-L 2022).

    Start with `coco run`, which flies the default scenario and writes its results.
    """


def _scenario_from_options(config, preset, uavs, ues, duration, seed, hop_limit, coverage,
                           solve, controller, backend, information=None):
    from cocogames.config import Scenario, load_scenario
    scenario = load_scenario(config) if config else Scenario()
    if preset is not None:  # the new preset's own duration, UEs and start grid, unless given
        scenario = scenario.with_preset(preset)
        if uavs is not None and scenario.preset == "scale":
            scenario = scenario.replace(swarm__n_uavs=uavs).with_preset("scale")
    changes = {}
    for key, value in (("duration", duration), ("seed", seed), ("controller", controller),
                       ("backend", backend), ("swarm__n_uavs", uavs), ("ues__n_ues", ues),
                       ("game__hop_limit", hop_limit), ("game__coverage", coverage),
                       ("game__solve", solve), ("information__mode", information)):
        if value is not None:
            changes[key] = value
    return scenario.replace(**changes) if changes else scenario


@main.command(context_settings=CONTEXT)
@click.argument("config", required=False, type=click.Path(dir_okay=False, path_type=Path))
@click.option("--preset", type=click.Choice(list(PRESETS)),
              help="Scenario preset: UEs standing still (40 s) or walking to goals (80 s); "
                   "scale: UEs, ROI and start grid grow with --uavs (20 s). Sets the "
                   "preset's duration, UEs and start grid unless given.")
@click.option("--uavs", type=click.IntRange(min=1), help="Number of UAVs.  [default: 5]")
@click.option("--ues", type=click.IntRange(min=1), help="Number of UEs.  [default: 5]")
@click.option("--duration", type=click.FloatRange(min=0, min_open=True),
              help="Simulated time in seconds.  [default: 40 stationary, 80 moving]")
@click.option("--seed", type=click.IntRange(min=0), help="Seed of every random stream.  [default: 0]")
@click.option("--hop-limit", "-k", "hop_limit", type=click.IntRange(min=1),
              help="k, the neighbourhood hop limit: N_i = the UAVs within k hops.  [default: 3]")
@click.option("--coverage", type=click.Choice(list(COVERAGE_MODES)),
              help="How neighbours enter the coverage term.  [default: fixed]")
@click.option("--solve", type=click.Choice(list(SOLVE_MODES)),
              help="One local game per UAV, or one game over the swarm.  [default: distributed]")
@click.option("--controller", type=str, cls=_LazyHelpOption, help_factory=_controller_help,
              help="Controller.")
@click.option("--backend", type=str, cls=_LazyHelpOption, help_factory=_backend_help,
              help="Network model.")
@click.option("--information", type=click.Choice(list(INFORMATION_MODES)),
              help="What each UAV knows of the others: the state messages that reached it over "
                   "the network, or the truth (the ablation).  [default: network]")
@click.option("--out", "out", type=click.Path(file_okay=False, path_type=Path),
              help="Output folder.  [default: runs/<timestamp>]")
@click.option("--force", is_flag=True, help="Overwrite the output folder if it exists.")
@click.option("--quiet", "-q", is_flag=True, help="No progress bar or table.")
@click.option("--animate", is_flag=True,
              help="Also write trajectory.mp4 (one frame per stage, 5 stages per second of "
                   "video; trajectory.gif where ffmpeg cannot run).")
def run(config, preset, uavs, ues, duration, seed, hop_limit, coverage, solve, controller,
        backend, information, out, force, quiet, animate):
    """Fly one scenario and write its results.

    With no arguments: the stationary scenario, 5 UAVs, 5 UEs, analytic network, distributed
    CoCo, 40 s, seed 0. CONFIG is a scenario TOML file (a run's config.toml repeats that run);
    options override it. --controller and --backend take a built-in name or a class of your own
    as package.module:Class (a module in the current folder works too); config.toml records it
    that way, so the file replays.

    Writes config.toml, metrics.parquet, trajectory.parquet, links.parquet, summary.json,
    trajectory.png, rss.png, network.png and report.html (open it in a browser) into the
    output folder.
    """
    from rich.console import Console

    from cocogames.io.files import default_output_dir, prepare_output_dir
    from cocogames.sim.simulator import Simulator

    scenario = _scenario_from_options(config, preset, uavs, ues, duration, seed, hop_limit,
                                      coverage, solve, controller, backend, information)
    sim = Simulator(scenario)  # plug-in names are checked here, before anything is written
    out = Path(out) if out is not None else default_output_dir()
    prepare_output_dir(out, force=force)  # refuse before spending any time
    console = Console(stderr=True, quiet=quiet)
    result = _run_with_progress(sim, console, quiet)
    result.write(out, force=True)
    if animate:  # --- issue 14: the video, then the report again so that it links the video
        from cocogames.apps.media import animate_with_progress
        animate_with_progress(result, out, console, quiet)
    if not quiet:
        _print_summary(Console(), result, out)
    else:
        click.echo(str(out))


def _run_with_progress(sim, console, quiet):
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )
    sc = sim.scenario
    label = (f"{sc.controller} · {sc.preset} · {sc.swarm.n_uavs} UAVs · {sc.backend}")
    with Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                  TextColumn("stages · t={task.fields[t]:>5.1f} s · RSS {task.fields[rss]:6.1f} dBm"),
                  TimeElapsedColumn(), TimeRemainingColumn(), console=console,
                  disable=quiet, transient=False) as bar:
        task = bar.add_task(label, total=sc.n_stages, t=0.0, rss=float("nan"))

        def progress(done, total, row):
            bar.update(task, completed=done, t=row["t"], rss=row["avg_ue_rss_dbm"])

        return sim.run(progress)


def _print_summary(console, result, out):
    from rich.table import Table
    s = result.summary()
    table = Table(title="Run summary", show_header=True, header_style="bold")
    table.add_column("quantity")
    table.add_column("value", justify="right")
    rows = [
        ("initial average UE RSS", f"{s['initial_avg_ue_rss_dbm']:.2f} dBm"),
        ("final average UE RSS", f"{s['final_avg_ue_rss_dbm']:.2f} dBm"),
        ("RSS gain", f"{s['rss_gain_db']:+.2f} dB"),
        ("mean payoff", f"{s['mean_payoff']:.2f}"),
        ("connected pairs (final / min)",
         f"{s['final_connected_fraction']:.0%} / {s['min_connected_fraction']:.0%}"),
        ("mean UAV speed, last 5 s", f"{s['mean_speed_last_5s']:.2f} m/s"),
        ("information", s["information"]),
        ("state messages delivered", "-" if s["mean_delivery_ratio"] is None
         else f"{s['mean_delivery_ratio']:.0%}"),
        ("information age, mean / max", "-" if s["mean_info_age_s"] is None
         else f"{s['mean_info_age_s']:.2f} / {s['max_info_age_s']:.2f} s"),
        ("mean stage time", f"{1000 * s['mean_stage_time_s']:.1f} ms"),
        ("wall time", f"{s['wall_time_s']:.1f} s"),
    ]
    for k, v in rows:
        table.add_row(k, v)
    console.print(table)
    console.print(f"Results in [bold]{out}[/bold] (open report.html)")


# --- issue 14: coco report
@main.command(context_settings=CONTEXT)
@click.argument("run_dir", type=click.Path(file_okay=False, path_type=Path))
@click.option("--animate", is_flag=True, help="Also write trajectory.mp4 (GIF without ffmpeg).")
@click.option("--quiet", "-q", is_flag=True, help="No progress bar.")
def report(run_dir, animate, quiet):
    """Rebuild RUN_DIR/report.html (and with --animate the video) from a run folder's files."""
    from rich.console import Console

    from cocogames.apps.media import rebuild_report
    click.echo(rebuild_report(run_dir, animate, Console(stderr=True, quiet=quiet), quiet))
# ---


@main.command(context_settings=CONTEXT)
@click.option("--quick", is_flag=True, help="A small subset that runs in under a minute.")
@click.option("--json", "json_path", type=click.Path(dir_okay=False, path_type=Path),
              help="Write the results (median, min, max of every case) to this JSON file.")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False, path_type=Path),
              help="Draw stage time vs swarm size (log-log) into this PNG.")
@click.option("--repeats", type=click.IntRange(min=1),
              help="Timed repeats per case, after one warm-up.  [default: 7, quick 3]")
def bench(quick, json_path, plot_path, repeats):
    """Time the stage game: one UAV's local stage, whole-swarm stages, the default run.

    Prints a table of median, min and max wall times (ms) and the ratio to the paper's 50 ms
    per stage. Timings depend on the machine and its load; nothing passes or fails on them.
    """
    from rich.console import Console
    from rich.table import Table

    from cocogames.apps.bench import format_table, plot_scaling, run_bench, write_json

    err = Console(stderr=True)
    result = run_bench(quick=quick, repeats=repeats,
                       progress=lambda c: err.print(f"  {c.name}: {1e3 * c.median_s:.2f} ms"))
    table = Table(title="coco bench (wall time, ms)", header_style="bold")
    table.add_column("case", no_wrap=True)
    for col in ("median", "min", "max", "50 ms / median"):
        table.add_column(col, justify="right", no_wrap=True)
    for row in format_table(result):
        table.add_row(*row)
    console = Console(width=max(Console().width, 100))
    console.print(table)
    for cov, sc in result["scaling"].items():
        console.print(f"whole-swarm stage time ({cov} coverage) ∝ n^{sc['exponent']:.2f} "
                      f"over n = {', '.join(map(str, sc['n_uavs']))}")
    if json_path is not None:
        write_json(result, json_path)
        console.print(f"Results in [bold]{json_path}[/bold]")
    if plot_path is not None:
        plot_scaling(result, plot_path)
        console.print(f"Plot in [bold]{plot_path}[/bold]")


@main.command(context_settings=CONTEXT)
@click.option("--figures", default="all", show_default=True,
              help="Comma-separated figures to make (2a,2b,3a,3b,4,5,6) or 'all'.")
@click.option("--trials", type=click.IntRange(min=1), default=20, show_default=True,
              help="Trials (seeds 0..N-1) per configuration.")
@click.option("--backend", type=str, default="analytic", show_default=True,
              cls=_LazyHelpOption, help_factory=lambda: "Network model of every run: "
              + _backend_help().split(": ", 1)[1], help="Network model of every run.")
@click.option("--workers", type=click.IntRange(min=1), default=None,
              help="Local worker processes.  [default: all cores]")
@click.option("--ray", "ray_address", is_flag=False, flag_value="", default=None,
              metavar="[ADDRESS]",
              help="Run on Ray: a running cluster's address, or a local instance if none given.")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Output folder.  [default: runs/reproduce-<timestamp>]")
@click.option("--resume", is_flag=True,
              help="Continue in an existing folder: skip finished runs, redo broken ones.")
@click.option("--duration-factor", type=click.FloatRange(min=0, min_open=True), default=1.0,
              show_default=True, help="Scale the 40 s / 80 s durations (for quick checks).")
@click.option("--information", type=click.Choice(list(INFORMATION_MODES)), default="network",
              show_default=True, help="What each UAV knows of the others in every run.")
@click.option("--quiet", "-q", is_flag=True, help="No progress bar.")
def reproduce(figures, trials, backend, workers, ray_address, out, resume, duration_factor,
              information, quiet):
    """Regenerate the experiments of the paper's Section V (Figs. 2-6).

    Every run is written under OUT/runs/<experiment>/<config>/seed-<s>/ in the format of
    `coco run`; aggregates go to OUT/summary.csv, figures to OUT/fig*.png, and OUT/index.html
    shows them all with the paper's claims and their verdicts.
    """
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    from cocogames.apps import reproduce as R
    from cocogames.io.files import default_output_dir

    chosen = R.parse_figures(figures)  # refused here, before any progress bar starts
    if out is None:
        out = default_output_dir().with_name("reproduce-" + default_output_dir().name)
    console = Console(stderr=True, quiet=quiet)
    counts = {"done": 0, "failed": 0, "skipped": 0}
    with Progress(TextColumn("[bold]reproduce"), BarColumn(), MofNCompleteColumn(),
                  TextColumn("runs · {task.fields[failed]} failed"), TimeElapsedColumn(),
                  TextColumn("left"), TimeRemainingColumn(), console=console,
                  disable=quiet) as bar:
        task = bar.add_task("runs", total=None, failed=0)

        def on_plan(total):
            bar.update(task, total=total)

        def progress(outcome):
            counts["done" if outcome.ok else "failed"] += 1
            counts["skipped"] += outcome.skipped
            if not outcome.ok:
                console.print(f"[red]failed[/red] {outcome.spec.experiment}/"
                              f"{outcome.spec.config}/seed-{outcome.spec.seed}: {outcome.error}")
            bar.update(task, advance=1, failed=counts["failed"])

        result = R.reproduce(out, chosen, trials, backend, workers, ray_address, resume,
                             duration_factor, progress, on_plan, information=information)
    resumed = f" ({counts['skipped']} already complete)" if counts["skipped"] else ""
    click.echo(f"{counts['done']} runs done{resumed}, {counts['failed']} failed, "
               f"in {result.wall_time_s:.0f} s")
    for c in result.claims:
        click.echo(f"- {c['claim']}: {c['verdict']} ({c['evidence']})")
    click.echo(f"Results in {result.root} (open index.html)")
    if result.failures:
        raise SystemExit(1)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
