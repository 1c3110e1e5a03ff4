"""The command line's report and video steps: ``coco run --animate`` and ``coco report``,
with a progress bar while the video renders."""

from __future__ import annotations

from pathlib import Path

import click

from cocogames.io.animation import write_animation
from cocogames.io.report import ReportError, read_run_files, write_report

__all__ = ["animate_with_progress", "rebuild_report"]


def animate_with_progress(run, out, console, quiet: bool = False) -> Path:
    """Write ``out``'s video of ``run`` with a progress bar, then rewrite ``report.html`` so
    that it links the video; returns the video's path."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(TextColumn("[bold]video"), BarColumn(), MofNCompleteColumn(),
                  TextColumn("frames"), TimeElapsedColumn(), console=console,
                  disable=quiet) as bar:
        task = bar.add_task("video", total=None)

        def progress(done, total):
            bar.update(task, completed=done, total=total)

        path = write_animation(run, out, progress)
    write_report(out)  # from the folder's files, as coco report would
    if path.suffix != ".mp4":
        console.print("ffmpeg (from imageio-ffmpeg) did not run: wrote a GIF instead")
    return path


def rebuild_report(run_dir, animate: bool, console, quiet: bool = False) -> str:
    """``coco report``: rewrite ``run_dir/report.html`` (and the video) from the folder's
    files; returns what to print. A folder that is not a run is a one-line error."""
    run_dir = Path(run_dir)
    try:
        run = read_run_files(run_dir)
        if animate:
            animate_with_progress(run, run_dir, console, quiet)
        path = write_report(run_dir, run)  # again: cheap, and it works without --animate
    except ReportError as exc:
        raise click.ClickException(str(exc)) from None
    except (OSError, ValueError) as exc:  # a damaged file: parquet, JSON or TOML
        detail = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise click.ClickException(f"cannot read the run folder {run_dir}: {detail}") from None
    return str(path)
