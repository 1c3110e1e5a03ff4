"""The ``coco`` command line."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from cocogames.config import ConfigError

CONTEXT = dict(help_option_names=["-h", "--help"], max_content_width=100)


#: what to add to "output folder X already exists", per command
_EXISTS_HINT = {"run": "choose another --out or pass --force to replace it",
                "reproduce": "pass --resume to continue it, or choose another --out",
                "export": "choose another --out or pass --force to replace it",
                "sweep": "pass --resume to continue it, or choose another --out"}


class CocoGroup(click.Group):
    """Turns the library's user errors into one-line messages instead of tracebacks, and an
    interrupt into exit status 130."""

    def invoke(self, ctx):
        from cocogames.io.files import OutputError, OutputExists
        from cocogames.sim.checks import ControllerError
        from cocogames.sim.signals import EXIT_INTERRUPTED
        try:
            return super().invoke(ctx)
        except OutputExists as exc:
            hint = _EXISTS_HINT.get(ctx.invoked_subcommand or "")
            raise click.ClickException(f"{exc}; {hint}" if hint else str(exc)) from None
        except (ConfigError, OutputError, ControllerError) as exc:
            raise click.ClickException(str(exc)) from None
        except click.UsageError as exc:  # one line, like every other refusal
            sub = f" {ctx.invoked_subcommand}" if ctx.invoked_subcommand else ""
            click.echo(f"Error: {exc.format_message()} (see coco{sub} --help)", err=True)
            raise click.exceptions.Exit(exc.exit_code) from None
        except KeyboardInterrupt:
            click.echo("interrupted", err=True)
            raise click.exceptions.Exit(EXIT_INTERRUPTED) from None
        except OSError as exc:  # the disk, the file system, a permission: one line
            where = f": {exc.filename}" if exc.filename else ""
            raise click.ClickException(f"{exc.strerror or exc}{where}") from None


def _plugin_names(kind: str) -> str:
    """``a, b, c or package.module:Class.`` from the names of a plug-in registry."""
    if kind == "controller":
        from cocogames.controllers import REGISTRY
    else:
        from cocogames.network import REGISTRY
    return f"{', '.join(REGISTRY.names())} or package.module:Class."


class _LazyHelpOption(click.Option):
    """An option whose help text is computed when help is shown (from a plug-in registry)."""

    def __init__(self, *args, help_factory=None, **kwargs):
        super().__init__(*args, **kwargs)
        self._help_factory = help_factory

    def get_help_record(self, ctx):
        if self._help_factory is not None:
            self.help = self._help_factory()
        return super().get_help_record(ctx)


def _click_type(option):
    if option.choices is not None:
        return click.Choice(list(option.choices))
    if option.minimum is None:
        return option.type
    ranged = click.IntRange if option.type is int else click.FloatRange
    return ranged(min=option.minimum, min_open=option.minimum_open)


def scenario_option(name: str, help: str | None = None, default: bool = False):
    """The click option of the run option ``name`` (:data:`cocogames.config.options.RUN_OPTIONS`):
    its flags, type and help, with the section's default appended to the help (the only place
    a default is written; click's ``show_default`` stays off). ``default=True`` makes the
    section's default the option's value (otherwise not given = None: the file or preset
    decides); ``help`` replaces the table's sentence."""
    from cocogames.config.options import OPTIONS_BY_NAME, default_text, default_value
    o = OPTIONS_BY_NAME[name]
    text = help or o.help

    def full_help() -> str:
        body = f"{text} {_plugin_names(o.plugin)}" if o.plugin else text
        return f"{body}  [default: {default_text(o)}]"

    return click.option(*o.flags, o.name, type=_click_type(o), cls=_LazyHelpOption,
                        help_factory=full_help, help=text, show_default=False,
                        default=default_value(o) if default else None)


def run_options(command):
    """Every option of :data:`~cocogames.config.options.RUN_OPTIONS`, in the table's order."""
    from cocogames.config.options import RUN_OPTIONS
    for o in reversed(RUN_OPTIONS):
        command = scenario_option(o.name)(command)
    return command


@click.group(cls=CocoGroup, context_settings=CONTEXT)
@click.version_option(package_name="cocogames", prog_name="coco")
def main():
    """CoCo games: communication-aware coverage for UAV swarms.

    A team of UAVs gives wireless coverage to users (UEs) over a region of interest. Each UAV
    plays a graphical game with its multi-hop network neighbours, solved by mean-field
    variational inference (Fernando, Senanayake, Swany, IEEE RA-L 2022).

    Start with `coco run`, which flies the default scenario and writes its results.
    """
    import signal
    if hasattr(signal, "SIGXFSZ"):  # a file-size limit: an OSError to report, not a kill
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)


@main.command(context_settings=CONTEXT, short_help="Fly one scenario and write its results.")
@click.argument("config", required=False, type=click.Path(dir_okay=False, path_type=Path))
@run_options
@click.option("--out", "out", type=click.Path(file_okay=False, path_type=Path),
              help="Output folder.  [default: runs/<timestamp>]")
@click.option("--force", is_flag=True,
              help="Replace the output folder, as a whole, if it exists.")
@click.option("--yes", "-y", is_flag=True,
              help="Run even if the preflight estimate says it will take over half an hour "
                   "or half the memory.")
@click.option("--quiet", "-q", is_flag=True, help="No progress bar or table.")
@click.option("--animate", is_flag=True,
              help="Also write trajectory.mp4 (one frame per stage, 5 stages per second of "
                   "video; trajectory.gif where ffmpeg cannot run).")
@click.option("--ray", "ray_address", is_flag=False, flag_value="", default=None,
              metavar="[ADDRESS]",
              help="Solve each stage's local games on Ray: a running cluster's address, or a "
                   "local instance if none given (same answers as without).")
@click.option("--export", "exports", default="", metavar="FORMATS",
              help="Also export the run for robotics tools, comma-separated: mcap (a rosbag2 "
                   "folder, rosbag2/), rerun (run.rrd); see coco export.")
def run(config, out, force, yes, quiet, animate, ray_address, exports, **options):
    """Fly one scenario and write its results.

    With no arguments: the default scenario (every option's default, shown below). CONFIG is
    a scenario TOML file (a run's config.toml repeats that run);
    options override it, and both override the preset's defaults. --controller and --backend
    take a built-in name or a class of your own as package.module:Class (a module in the
    current folder works too); config.toml records it that way, so the file replays.

    Writes config.toml, metrics.parquet, trajectory.parquet, links.parquet, beliefs.parquet,
    summary.json, trajectory.png, rss.png, network.png, report.html (open it in a browser) and
    manifest.json into the output folder, which appears whole when the run is done. --ray
    spreads every stage's local games over Ray workers (pip install 'cocogames[ray]'). A
    stage that takes over 2 s shows its local games solved of n. Ctrl-C (or SIGTERM) stops
    within a game or so, also mid-stage: the stage in progress is dropped and the stages done
    are written, marked partial (exit status 130); a second Ctrl-C stops at once and writes
    nothing.
    """
    from rich.console import Console

    from cocogames.config.options import scenario_from_run_options
    from cocogames.io.files import OutputExists, check_output_dir, default_output_dir, output_lock
    from cocogames.sim.signals import EXIT_INTERRUPTED, stop_on_signals
    from cocogames.sim.simulator import Simulator
    scenario = scenario_from_run_options(config, **options)
    out = Path(out) if out is not None else default_output_dir()
    console = Console(stderr=True, quiet=quiet)
    exports = _export_formats(exports)
    check_output_dir(out)  # refuse before spending any time
    if _holds_files(out) and not force:
        raise OutputExists(f"output folder {out} already exists", out)
    if config is not None and _is_empty_scenario_file(config):
        console.print(f"scenario file {escape(config)} is empty: running the defaults (and the "
                      "options given)", highlight=False)
    _preflight([scenario], yes, console)
    if not quiet:
        _say_plugin_origins(scenario)
    with stop_on_signals("interrupted: dropping the stage in progress and writing the stages "
                         "done (Ctrl-C again stops at once and writes nothing)",
                         "stopping at once; nothing written") as stop:
        sim = Simulator(scenario)  # plug-in names are checked here, before anything is written
        executor = None
        if ray_address is not None:
            from cocogames.apps.ray_swarm import use_ray
            if not quiet:
                console.print("starting a local Ray instance" if not ray_address else
                              f"connecting to Ray at {escape(ray_address)}", highlight=False)
            executor = use_ray(sim.controller, ray_address)
        try:
            with output_lock(out):
                if _holds_files(out) and not force:  # another writer finished meanwhile
                    raise OutputExists(f"output folder {out} already exists", out)
                result = _run_with_progress(sim, console, quiet, stop)
                if result is None:
                    click.echo("interrupted before the first stage was done; nothing written",
                               err=True)
                    raise SystemExit(EXIT_INTERRUPTED)
                if executor is not None:
                    executor.close()  # the workers are not needed for the files
                    executor = None
                _write_with_status(result, out, force, console, quiet, exports)
                if animate and not stop.requested:  # issue 14: the video, then the report again
                    from cocogames.apps.media import animate_with_progress
                    animate_with_progress(result, out, console, quiet)
        finally:
            if executor is not None:
                executor.close()
    if result.partial:
        sc = result.scenario
        click.echo(f"interrupted at t = {result.metrics['t'].iloc[-1]:g} s after "
                   f"{len(result.metrics)} of {sc.n_stages} stages: the partial run is in "
                   f"{out} (marked partial in summary.json and manifest.json)", err=True)
        if quiet:
            click.echo(str(out))
        raise SystemExit(EXIT_INTERRUPTED)
    if not quiet:
        _print_summary(Console(), result, out)
    else:
        click.echo(str(out))


def _is_empty_scenario_file(path) -> bool:
    """Whether a scenario file (already read without error) sets no key at all."""
    from cocogames.config.scenario import read_scenario_file
    return not read_scenario_file(path)


def _say_plugin_origins(scenario) -> None:
    """Say (on stderr; not with --quiet) which file each plug-in that is not built in was
    loaded from: naming ``module:Class`` in a scenario runs that module's code, as running a
    script would. A name that is not a plug-in of its kind is refused here, in one line."""
    from cocogames.config.plugins import plugin_origin
    from cocogames.sim.simulator import resolve_plugins
    for key, (name, cls) in resolve_plugins(scenario).items():
        if cls.__module__.startswith("cocogames."):
            continue
        where = plugin_origin(cls) or "no file (defined in this process)"
        click.echo(f"{key} = {name}: {cls.__qualname__} loaded from {where}", err=True)


#: from this many UAVs, ``coco run`` says which output it is writing (they take seconds)
SHOW_WRITING_FROM_UAVS = 500


def _write_with_status(result, out, force, console, quiet, exports=()) -> None:
    """``result.write(out)``; for a large swarm, whose figures and page take a while, under a
    status line, then how long it took."""
    if quiet or result.scenario.swarm.n_uavs < SHOW_WRITING_FROM_UAVS:
        result.write(out, force=force, exports=exports)
        return
    import time
    start = time.perf_counter()
    with console.status("writing the data, figures and report.html"):
        result.write(out, force=force, exports=exports)
    console.print(f"outputs written in {time.perf_counter() - start:.1f} s", highlight=False)


def _holds_files(path: Path) -> bool:
    return path.is_dir() and any(path.iterdir())


#: a run estimated to take longer (s), or more of the machine's memory, needs --yes
PREFLIGHT_SECONDS = 1800.0
PREFLIGHT_MEMORY_FRACTION = 0.5
#: an estimate longer than this (s) is shown before the run starts
SHOW_ESTIMATE_S = 30.0


def _preflight(scenarios, yes: bool, console, workers: int = 1, done_stages=None,
               complete: int = 0) -> None:
    """Refuse a run (or a reproduction's runs) that cannot fit in memory, and without --yes
    one estimated to take over half an hour or half the memory; show an estimate over 30 s.
    A resumed batch passes only the runs left: ``done_stages`` (one per scenario) the stages
    their checkpoints have done, ``complete`` the runs it will reuse."""
    from cocogames.sim.preflight import (
        advice,
        check_fits,
        format_bytes,
        format_seconds,
        machine_memory_bytes,
    )
    if not scenarios:
        return
    estimates = [(sc, check_fits(sc)) for sc in scenarios]
    worst_sc, worst = max(estimates, key=lambda e: e[1].seconds)
    done_stages = done_stages or [0] * len(estimates)
    total = sum(e.seconds * max(0.0, 1.0 - k / max(1, sc.n_stages))
                for (sc, e), k in zip(estimates, done_stages)) / max(1, workers)
    memory = max(e.memory_bytes for _, e in estimates)
    machine = machine_memory_bytes()
    many = len(estimates) > 1
    if not yes and machine and memory > PREFLIGHT_MEMORY_FRACTION * machine:
        mem_sc, est = max(estimates, key=lambda e: e[1].memory_bytes)
        setting, change = advice(mem_sc, est.memory_key)
        raise click.ClickException(
            f"{setting}: the run would need {est.describe_memory()}, over half of this "
            f"machine's {format_bytes(machine)}; pass --yes to run it anyway, or {change}")
    if not yes and total > PREFLIGHT_SECONDS:
        setting, change = advice(worst_sc, worst.time_key)
        what = (f"the {len(estimates)} runs would take about {format_seconds(total)} "
                f"(the longest {worst.describe_time()})" if many else
                f"the run would take {worst.describe_time()}")
        raise click.ClickException(f"{setting}: {what}; pass --yes to run anyway, or {change}")
    if total > SHOW_ESTIMATE_S:
        resumed = sum(k > 0 for k in done_stages)
        what = (f"about {format_seconds(total)}" + (f" for {len(estimates)} runs" if many else "")
                if many or resumed else worst.describe_time())
        if complete or resumed:
            what += (f" left, {complete} complete"
                     + (f", {resumed} to continue from "
                        + ("its checkpoint" if resumed == 1 else "their checkpoints")
                        if resumed else ""))
        console.print(f"preflight estimate: {escape(what)} (rough, on one core)",
                      highlight=False)


def escape(text) -> str:
    """A user's string, safe to print through rich (no markup is interpreted)."""
    from rich.markup import escape as _escape
    return _escape(str(text))


def _progress_columns(*extra):
    """The progress bar's columns, fitting 80 columns: label, bar, stages done / planned,
    the caller's fields, elapsed and remaining time."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )
    return (TextColumn("{task.description}"), BarColumn(bar_width=16), MofNCompleteColumn(),
            *extra, TimeElapsedColumn(), TextColumn("eta"), TimeRemainingColumn())


#: a stage running longer than this (s) gets a second progress line: its games solved of n
SHOW_GAMES_AFTER_S = 2.0
#: a batch's run running longer than this (s) gets a progress line of its own: its stages
SHOW_STAGES_AFTER_S = 5.0


def _run_with_progress(sim, console, quiet, stop=None):
    """Run ``sim`` under a progress bar; returns its result, marked partial if ``stop`` was
    requested (the stage in progress is dropped), or None if no stage was done by then.

    A stage that runs longer than :data:`SHOW_GAMES_AFTER_S` gets a second line, ``stage s
    ... done/n games`` with its own elapsed and remaining time, from the controller's
    executor (``Simulator.run(games=...)``)."""
    import time

    from rich.progress import Progress, TextColumn
    sc = sim.scenario
    if not quiet:
        console.print(f"{escape(sc.controller)} · {escape(sc.preset)} · {sc.swarm.n_uavs} "
                      f"UAVs · {sc.ues.n_ues} UEs · {escape(sc.backend)} · {sc.n_stages} "
                      f"stages of {sc.stage_period:g} s", highlight=False)
    columns = _progress_columns(TextColumn("{task.fields[what]}"))
    with Progress(*columns, console=console, disable=quiet, transient=False) as bar:
        task = bar.add_task("run", total=sc.n_stages, what=f"stages · RSS {'-':>6} dBm")
        stage = bar.add_task("stage 1", total=None, what="games", visible=False)
        began = [time.monotonic()]  # when the stage in progress began

        def progress(done, total, row):
            bar.update(task, completed=done,
                       what=f"stages · RSS {row['avg_ue_rss_dbm']:6.1f} dBm")
            bar.reset(stage, total=None, visible=False, description=f"stage {done + 1}")
            began[0] = time.monotonic()

        def games(done, total):
            if time.monotonic() - began[0] > SHOW_GAMES_AFTER_S:
                bar.update(stage, total=total, completed=done, visible=True)

        result = sim.run(progress, stop=stop, games=None if quiet else games)
    if result.partial and len(result.metrics) == 0:
        return None
    return result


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
        ("final UE SINR, mean / 5th percentile", "-" if s["final_mean_sinr_db"] is None
         else f"{s['final_mean_sinr_db']:.2f} / {s['final_p5_sinr_db']:.2f} dB"),
        ("final UE rate (mean) / outage", "-" if s["final_mean_rate_mbps"] is None
         else f"{s['final_mean_rate_mbps']:.2f} Mbit/s / {s['final_outage_fraction']:.0%}"),
        ("mean payoff M_i", f"{s['mean_payoff']:.2f} dBm"),
        ("UAV pairs physically connected (final / min)",
         f"{s['final_physical_connected_fraction']:.0%} / "
         f"{s['min_physical_connected_fraction']:.0%}"),
        ("stages in one piece: physical / heard / routing view",
         f"{s['physical_one_component_share']:.0%} / {s['heard_one_component_share']:.0%}"
         f" / {s['routing_one_component_share']:.0%}"),
        ("connected pairs (final / min): heard / routing view",
         f"{s['final_heard_connected_fraction']:.0%} / {s['min_heard_connected_fraction']:.0%}"
         f" · {s['final_connected_fraction']:.0%} / {s['min_connected_fraction']:.0%}"),
        ("mean UAV speed, last 5 s", f"{s['mean_speed_last_5s']:.2f} m/s"),
        ("at rest / settled", f"{'yes' if s['at_rest'] else 'no'} / "
                              f"{'yes' if s['settled'] else 'no'}"),
        ("information", s["information"]),
        ("state messages delivered", "-" if s["mean_delivery_ratio"] is None
         else f"{s['mean_delivery_ratio']:.0%}"),
        ("information age, mean / max", "-" if s["mean_info_age_s"] is None
         else f"{s['mean_info_age_s']:.2f} / {s['max_info_age_s']:.2f} s"),
        ("propulsion energy per UAV / mean power", "-" if s["energy_j"] is None
         else f"{s['energy_j'] / 1000:.2f} kJ / {s['mean_power_w']:.1f} W"),
        ("endurance left (battery_wh)", "-" if s["endurance_left_s"] is None
         else f"{s['endurance_left_s'] / 60:.1f} min"),
        ("mean stage time", f"{1000 * s['mean_stage_time_s']:.1f} ms"),
        ("wall time", f"{s['wall_time_s']:.1f} s"),
    ]
    for k, v in rows:
        table.add_row(k, v)
    console.print(table)
    console.print(f"Results in [bold]{escape(out)}[/bold] (open report.html)")


# --- issue 14: coco report
@main.command(context_settings=CONTEXT, short_help="Rebuild a run folder's report.html.")
@click.argument("run_dir", type=click.Path(file_okay=False, path_type=Path))
@click.option("--animate", is_flag=True, help="Also write trajectory.mp4 (GIF without ffmpeg).")
@click.option("--quiet", "-q", is_flag=True, help="No progress bar.")
def report(run_dir, animate, quiet):
    """Rebuild RUN_DIR/report.html (and with --animate the video) from a run folder's files."""
    from rich.console import Console

    from cocogames.apps.media import rebuild_report
    click.echo(rebuild_report(run_dir, animate, Console(stderr=True, quiet=quiet), quiet))
# ---


# --- robotics exports (issue 29)

def _export_formats(text: str) -> tuple:
    """``--export``'s comma-separated formats, checked (and their extras found) before the
    run starts; one-line errors name the bad value or the package to install."""
    from cocogames.io.replay import ExportFormat, export_available
    names = [t.strip().lower() for t in (text or "").split(",") if t.strip()]
    valid = [f.value for f in ExportFormat]
    for name in names:
        if name not in valid:
            raise click.UsageError(f"--export: {name!r} is not one of {', '.join(valid)}")
        export_available(name)
    return tuple(dict.fromkeys(names))


@main.command(context_settings=CONTEXT, short_help="Export a run for Foxglove, ROS 2 or Rerun.")
@click.argument("run_dir", type=click.Path(file_okay=False, path_type=Path))
@click.option("--format", "fmt", type=click.Choice(["mcap", "rerun"]), required=True,
              help="mcap: a rosbag2 folder (metadata.yaml and an .mcap) for Foxglove, ros2 bag "
                   "play and RViz; rerun: a .rrd recording for the Rerun viewer.")
@click.option("--out", type=click.Path(path_type=Path), default=None,
              help="Where to write.  [default: RUN_DIR/rosbag2 or RUN_DIR/run.rrd]")
@click.option("--force", is_flag=True, help="Replace the output if it exists.")
def export(run_dir, fmt, out, force):
    """Export the run in RUN_DIR for robotics tools.

    mcap (pip install 'cocogames[mcap]') writes a rosbag2 folder: open its .mcap in Foxglove,
    or play it with ros2 bag play and watch it in RViz. rerun (pip install
    'cocogames[rerun]') writes a .rrd: open it with rerun FILE. The output appears whole; an
    existing one is refused unless --force. A partial (interrupted) run exports the stages
    it has, and says so.
    """
    from cocogames.io.replay import export_run
    res = export_run(run_dir, fmt, out=out, force=force)
    if res.partial:
        click.echo(f"partial run: exported the {res.stages} stages it has of "
                   f"{res.n_stages}", err=True)
    size = res.bytes / 1e6
    click.echo(f"wrote {res.path} ({size:.2f} MB, {res.stages} stages, "
               f"{res.seconds:.1f} s)")
# ---


@main.command(context_settings=CONTEXT, short_help="Time the stage game and a default run.")
@click.option("--quick", is_flag=True, help="A small subset that runs in under a minute.")
@click.option("--full", is_flag=True, help="Every case (the default): swarms up to 10 000 UAVs.")
@click.option("--json", "json_path", type=click.Path(dir_okay=False, path_type=Path),
              help="Write the results (median, min, max of every case) to this JSON file.")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False, path_type=Path),
              help="Draw stage time vs swarm size (log-log) into this PNG (or .pdf, .svg).")
@click.option("--repeats", type=click.IntRange(min=1),
              help="Timed repeats per case, after one warm-up.  [default: 7, quick 3]")
@click.option("--groups", metavar="G1,G2,...",
              help="Only these groups of cases (local, swarm, channel, altitude, run, "
                   "negotiation, connectivity, executor, city, export).  [default: all]")
def bench(quick, full, json_path, plot_path, repeats, groups):
    """Time the stage game: one UAV's local stage, whole-swarm stages, the default run, and
    coco export of a 1000-UAV, 21-stage run (its time and size).

    Prints a table of median, min and max wall times (ms) and the ratio to the paper's 50 ms
    per stage, where each whole-swarm stage's time goes (roi, network, messages, controller,
    metrics, recording as the simulator records them; with the full suite the peak memory of
    a fresh process per case), and the stage time's growth exponent (log-log fit over n =
    1000..10 000 in the full suite, over every size in --quick). The full suite's swarms go
    up to 10 000 UAVs. Timings depend on the machine and its load; nothing passes or fails on
    them. The --json and --plot paths are checked before anything is timed; the --json file
    is rewritten after every case ("complete": false until the suite ends), so a stopped
    suite keeps what it timed.
    """
    from rich.console import Console
    from rich.table import Table

    from cocogames.apps.bench import (
        PARTS,
        check_groups,
        describe_fit,
        format_parts,
        format_table,
        plot_scaling,
        run_bench,
        write_json,
    )
    from cocogames.io.files import check_output_file

    if quick and full:
        raise click.UsageError("--quick and --full exclude each other")
    if json_path is not None:
        check_output_file(json_path, (".json",), "--json file")
    if plot_path is not None:
        check_output_file(plot_path, (".png", ".pdf", ".svg"), "--plot file")
    try:
        chosen = check_groups(None if groups is None else groups.split(","))
    except ValueError as e:
        raise click.BadParameter(str(e), param_hint="--groups") from None
    err = Console(stderr=True)
    result = run_bench(quick=quick, repeats=repeats, groups=chosen,
                       progress=lambda c: err.print(f"  {escape(c.name)}: "
                                                    f"{1e3 * c.median_s:.2f} ms"),
                       checkpoint=(None if json_path is None
                                   else lambda r: write_json(r, json_path)))
    table = Table(title="coco bench (wall time, ms)", header_style="bold")
    table.add_column("case", no_wrap=True)
    for col in ("median", "min", "max", "50 ms / median"):
        table.add_column(col, justify="right", no_wrap=True)
    for row in format_table(result):
        table.add_row(*map(escape, row))
    console = Console(width=max(Console().width, 100))
    console.print(table)
    parts = format_parts(result)
    if parts:
        from rich import box
        short = {"network": "net", "messages": "msgs", "controller": "ctrl", "recording": "rec"}
        split = Table(title="where a whole-swarm stage goes (median, ms; – = not recorded)",
                      caption="net: network, msgs: messages, ctrl: controller, rec: recording; "
                      "peak MB: peak memory of a fresh process per case (full suite)",
                      header_style="bold", box=box.SIMPLE_HEAD, pad_edge=False)
        for col in ("coverage", "n", "total", *(short.get(p, p) for p in PARTS), "other",
                    "peak MB"):
            split.add_column(col, justify="left" if col == "coverage" else "right",
                             no_wrap=True)
        for row in parts:
            split.add_row(*map(escape, (row[0].split("/")[1],) + row[1:]))
        console.print(split)
    for cov, sc in result["scaling"].items():
        console.print(escape(describe_fit(cov, sc)))
    for c in result["cases"]:  # issue 29: what the exports weigh, against their target
        if c["group"] == "export":
            p = c["params"]
            met = "met" if c["median_s"] <= p["target_s"] else "NOT met"
            console.print(escape(f"coco export --format {p['format']} at {p['n_uavs']} UAVs x "
                                 f"{p['stages']} stages: {c['median_s']:.2f} s, "
                                 f"{p['bytes'] / 1e6:.1f} MB (target <= {p['target_s']:g} s: "
                                 f"{met})"))
    for c in result["cases"]:  # issue 27: altitude decisions' n = 1000 stage, estimated
        if c["group"] == "altitude" and "estimate" in c["params"]:
            p = c["params"]
            console.print(escape(f"altitude decisions, one {p['n_uavs']}-UAV stage (reference "
                                 f"solver, {p['actions']} actions): about "
                                 f"{p['estimate']:.0f} s (one local game of {p['members']} "
                                 f"UAVs, {1e3 * c['median_s']:.0f} ms, times n)"))
    if json_path is not None:
        write_json(result, json_path)
        console.print(f"Results in [bold]{escape(json_path)}[/bold]")
    if plot_path is not None:
        plot_scaling(result, plot_path)
        console.print(f"Plot in [bold]{escape(plot_path)}[/bold]")


def _batch_options(default_out: str):
    """The options of a command that runs a batch through the executor of many runs
    (``coco reproduce``, ``coco sweep``): --workers, --ray, --out and --resume."""
    def apply(f):
        for option in reversed((
                click.option("--workers", type=click.IntRange(min=1), default=None,
                             help="Local worker processes.  [default: all cores]"),
                click.option("--ray", "ray_address", is_flag=False, flag_value="",
                             default=None, metavar="[ADDRESS]",
                             help="Run on Ray: a running cluster's address, or a local "
                                  "instance if none given."),
                click.option("--out", type=click.Path(file_okay=False, path_type=Path),
                             default=None, help=f"Output folder.  [default: {default_out}]"),
                click.option("--resume", is_flag=True,
                             help="Continue in an existing folder: reuse the runs made with "
                                  "the same settings whose files are intact, redo every "
                                  "other."))):
            f = option(f)
        return f
    return apply


@main.command(context_settings=CONTEXT, short_help="Regenerate the paper's Figs. 2-6.")
@click.option("--figures", default="all", show_default=True,
              help="Comma-separated figures to make (2a,2b,3a,3b,4,5,6) or 'all'.")
@click.option("--trials", type=click.IntRange(min=1), default=20, show_default=True,
              help="Trials (seeds 0..N-1) per configuration; claims get verdicts from 10.")
@scenario_option("backend", help="Network model of every run:", default=True)
@_batch_options("runs/reproduce-<timestamp>")
@click.option("--duration-factor", type=click.FloatRange(min=0, min_open=True), default=1.0,
              show_default=True, help="Scale every run's duration (for quick checks).")
@scenario_option("information", help="What each UAV knows of the others in every run.",
                 default=True)
@click.option("--yes", "-y", is_flag=True,
              help="Run even if the preflight estimate says it will take over half an hour.")
@click.option("--quiet", "-q", is_flag=True, help="No progress bar.")
def reproduce(figures, trials, backend, workers, ray_address, out, resume, duration_factor,
              information, yes, quiet):
    """Regenerate the experiments of the paper's Section V (Figs. 2-6).

    Every run is written under OUT/runs/<experiment>/<config>/seed-<s>/ in the format of
    `coco run`; aggregates go to OUT/summary.csv, figures to OUT/fig*.png, and OUT/index.html
    shows them all with the paper's claims and their verdicts. Ctrl-C (or SIGTERM) starts no
    new run and stops the running ones as it stops `coco run` (within a game or so: their
    stages done are written, marked partial), keeping every finished run (exit status 130);
    a second Ctrl-C cancels the running ones at once, writing nothing. --resume then redoes
    the partial runs and runs the rest.
    """
    import os

    from rich.console import Console

    from cocogames.apps import reproduce as R
    from cocogames.io.files import OutputExists, check_output_dir, default_output_dir

    chosen = R.parse_figures(figures)  # refused here, before any progress bar starts
    R.check_backend(backend)
    if out is None:
        out = default_output_dir().with_name("reproduce-" + default_output_dir().name)
    check_output_dir(out)
    if _holds_files(out) and not resume:
        raise OutputExists(f"output folder {out} already exists", out)
    console = Console(stderr=True, quiet=quiet)
    specs = R.plan_runs(chosen, trials, backend, duration_factor)
    unique = list({sp.scenario.replace(seed=0): None for sp in specs})
    if specs:
        _preflight([sc for sc in unique for _ in range(trials)], yes, console,
                   workers=workers or os.cpu_count() or 1)
    result, counts = _run_batch(
        "reproduce", console, quiet, out,
        lambda progress, on_plan, stop, stages: R.reproduce(
            out, chosen, trials, backend, workers, ray_address, resume, duration_factor,
            progress, on_plan, information=information, stop=stop, stages=stages))
    resumed = f" ({counts['skipped']} already complete)" if counts["skipped"] else ""
    click.echo(f"{counts['done']} runs done{resumed}, {counts['failed']} failed, "
               f"in {result.wall_time_s:.0f} s")
    if not specs:
        click.echo(f"figures {', '.join(chosen)} need no simulation runs")
    for c in result.claims:
        click.echo(f"- {c['claim']}: {c['verdict']} ({c['evidence']})")
    click.echo(f"Results in {result.root} (open index.html)")
    if result.failures:
        raise SystemExit(1)


@main.command(name="sweep", context_settings=CONTEXT,
              short_help="Run a study: variants x seeds from a sweep file, then its tables.")
@click.argument("sweep_file", metavar="SWEEP.toml",
                type=click.Path(dir_okay=False, path_type=Path))
@click.option("--seeds", default=None, metavar="N|LIST",
              help="Seeds instead of the file's: N (0..N-1) or a comma-separated list.")
@click.option("--only", "only", multiple=True, metavar="KEY=VALUES",
              help="Run only the variants with these values of a variant key (repeatable), "
                   "e.g. --only swarm.n_uavs=4000 --only controller=coco,disk; the runs are "
                   "the whole sweep's, so --resume can mix both in one folder.")
@_batch_options("runs/<file name>-<timestamp>")
@click.option("--checkpoint-every", "checkpoint_every", type=click.FloatRange(min=0),
              default=600.0, show_default=True, metavar="SECONDS",  # CHECKPOINT_EVERY_S
              help="How often a running run saves its state (0: never), so that --resume "
                   "continues it after a kill instead of starting it over.")
@click.option("--yes", "-y", is_flag=True,
              help="Run even if the preflight estimate says it will take over half an hour.")
@click.option("--quiet", "-q", is_flag=True, help="No progress bar.")
def sweep_command(sweep_file, seeds, only, workers, ray_address, out, resume, checkpoint_every,
                  yes, quiet):
    """Run every variant of SWEEP.toml over its seeds and make the tables and figures it
    declares.

    A sweep file has a [base] scenario (scenario-file keys: bare [scenario] keys and
    section.key), named [variants.NAME] and/or a [product] of value lists laid over it,
    [sweep] seeds, and [[tables]] and [[figures]] of the runs' summary fields (mean ± s.e.,
    paired differences against a reference variant); see the documentation's page "Command line,
    scenario files and sweeps" (docs/usage.md) and the
    files in experiments/. The runs go through the executor of `coco reproduce`: every run is
    written under OUT/runs/<variant>/seed-<s>/ in the format of `coco run`; OUT/summary.csv
    has one row per run, OUT/tables.md and OUT/tables.json the tables, OUT/<figure>.png the
    figures. Ctrl-C (or SIGTERM) starts no new run and keeps every finished run (exit status
    130); --resume then continues. A run that has taken longer than --checkpoint-every has
    saved its state next to its folder (OUT/runs/<variant>/.seed-<s>.checkpoint): --resume
    continues it from there, even after a kill or a power cut, and it is removed once the run
    is written.
    """
    import os

    from rich.console import Console

    from cocogames.experiments import load_sweep
    from cocogames.experiments import sweep as run_sweep
    from cocogames.experiments.run import check_plugins
    from cocogames.io.files import OutputExists, check_output_dir, default_output_dir

    definition = load_sweep(sweep_file)  # a bad file is refused before anything starts
    planned = definition if seeds is None else definition.with_seeds(seeds, key="--seeds")
    if only:
        planned = planned.restricted(only)
    check_plugins(planned)
    if out is None:
        out = default_output_dir().with_name(f"{definition.name}-{default_output_dir().name}")
    check_output_dir(out)
    if _holds_files(out) and not resume:
        raise OutputExists(f"output folder {out} already exists", out)
    console = Console(stderr=True, quiet=quiet)
    specs = planned.runs()
    from cocogames.experiments.execute import work_left
    left = work_left(specs, out) if resume and out.is_dir() else [(sp, 0) for sp in specs]
    _preflight([sp.scenario for sp, _ in left], yes, console,
               workers=workers or os.cpu_count() or 1, done_stages=[k for _, k in left],
               complete=len(specs) - len(left))
    result, counts = _run_batch(
        "sweep", console, quiet, out,
        lambda progress, on_plan, stop, stages: run_sweep(
            definition, out, seeds=seeds, workers=workers, ray=ray_address, resume=resume,
            progress=progress, on_plan=on_plan, stop=stop,
            checkpoint_every_s=checkpoint_every, stages=stages, only=only))
    resumed = f" ({counts['skipped']} already complete)" if counts["skipped"] else ""
    click.echo(f"{counts['done']} runs done{resumed}, {counts['failed']} failed, "
               f"in {result.wall_time_s:.0f} s")
    click.echo(f"Results in {result.root} (tables.md, tables.json, summary.csv"
               + "".join(f", {f}" for f in result.figures) + ")")
    if result.failures:
        raise SystemExit(1)


def _run_batch(command: str, console, quiet: bool, out, start):
    """Run a batch of runs (``coco reproduce``, ``coco sweep``) under one progress bar:
    ``start(progress, on_plan, stop, stages)`` runs it. A run that has been running for
    :data:`SHOW_STAGES_AFTER_S` gets a line of its own, its stages done of its stages, until
    it ends (runs in this process or on the pool; not on Ray). Failed runs are printed as they come (also
    with --quiet); Ctrl-C (or SIGTERM) starts no new run and lets the running ones finish, a
    second cancels them; either way the finished runs are kept and the command exits 130
    saying how to resume. Returns ``(result, counts)``."""
    import time

    from rich.progress import Progress, TextColumn

    from cocogames.experiments.execute import Interrupted
    from cocogames.sim.signals import EXIT_INTERRUPTED, stop_on_signals

    counts = {"done": 0, "failed": 0, "skipped": 0, "redone": 0, "planned": 0}
    redone = []
    resumed = []
    columns = _progress_columns(TextColumn("{task.fields[what]}"))
    try:
        with stop_on_signals("interrupted: starting no new run; the running ones drop their "
                             "stage in progress and write the stages done, marked partial "
                             "(Ctrl-C again cancels them, writing nothing)",
                             "cancelling the running runs") as stop, \
                Progress(*columns, console=console, disable=quiet) as bar:
            task = bar.add_task(command, total=None, what="runs · 0 failed")

            def on_plan(total):
                counts["planned"] = total
                bar.update(task, total=total)

            seen: dict = {}  # a running run's label -> (when first heard, its line or None)

            def stages(label, done, total):
                first, line = seen.setdefault(label, (time.monotonic(), None))
                if line is None and time.monotonic() - first >= SHOW_STAGES_AFTER_S:
                    line = bar.add_task(f"  {escape(label)}", total=total, what="stages")
                    seen[label] = (first, line)
                if line is not None:
                    bar.update(line, completed=done, total=total)

            def progress(outcome):
                _, line = seen.pop(outcome.spec.label, (None, None))
                if line is not None:
                    bar.remove_task(line)
                counts["done" if outcome.ok else "failed"] += 1
                counts["skipped"] += outcome.skipped
                if outcome.redone:
                    redone.append(outcome)
                if outcome.resumed_from:
                    resumed.append(outcome)
                if not outcome.ok:  # shown even with --quiet
                    if quiet:
                        click.echo(f"failed {outcome.spec.label}: {outcome.error}", err=True)
                    else:
                        console.print(f"[red]failed[/red] {escape(outcome.spec.label)}: "
                                      f"{escape(outcome.error)}", highlight=False)
                bar.update(task, advance=1, what=f"runs · {counts['failed']} failed")

            result = start(progress, on_plan, stop, stages)
    except Interrupted as exc:
        _say_redone(redone, command, resumed)
        finished = sum(o.ok for o in exc.outcomes)
        left = exc.remaining + exc.cancelled + exc.partial
        kept = f"{_runs(finished, 'finished run')} kept in {out}"
        partial = (f", {_runs(exc.partial, 'running run')} stopped with the stages done "
                   "written, marked partial" if exc.partial else "")
        cancelled = (f", {_runs(exc.cancelled, 'running run')} cancelled" if exc.cancelled
                     else "")
        if left:
            click.echo(f"interrupted: {kept}{partial}{cancelled}; the same command with "
                       f"--resume reuses the finished ones and runs the {left} left of "
                       f"{counts['planned']}", err=True)
        else:
            click.echo(f"interrupted: every run finished ({kept}); the same command with "
                       "--resume only aggregates them", err=True)
        raise SystemExit(EXIT_INTERRUPTED) from None
    _say_redone(redone, command, resumed)
    return result, counts


def _runs(n: int, what: str = "run") -> str:
    return f"{n} {what}" if n == 1 else f"{n} {what}s"


def _say_redone(redone, command: str = "reproduce", resumed=()) -> None:
    if resumed:
        first = resumed[0]
        more = f" and {len(resumed) - 1} more" if len(resumed) > 1 else ""
        whose = "its checkpoint" if len(resumed) == 1 else "their checkpoints"
        click.echo(f"continued {_runs(len(resumed))} from {whose}: "
                   f"{first.spec.label} from stage {first.resumed_from}{more}", err=True)
    if redone:
        first = redone[0]
        more = f" and {len(redone) - 1} more" if len(redone) > 1 else ""
        where = "claims.json" if command == "reproduce" else "the run folders"
        click.echo(f"redid {_runs(len(redone))} whose earlier output failed its checks: "
                   f"{first.spec.label} ({first.redone}){more}; see {where}", err=True)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
