"""A run as a video: ``trajectory.mp4`` (H.264), or ``trajectory.gif`` where no ffmpeg runs.

One frame per stage (a playback frame of the run report: UAVs with their ids, UEs, the
stage's ROI ellipse, the routing view's links, trails), at :data:`FPS` frames per second, so
one second of video is :data:`FPS` stages; :data:`SIZE` pixels. The MP4 goes through the
ffmpeg binary that ``imageio-ffmpeg`` ships (no system ffmpeg needed); when it is missing or
fails, a GIF is written with Pillow instead.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from cocogames.io.files import atomic_write
from cocogames.io.plots import ROI_COLOR, UAV_COLOR, UE_COLOR, controller_label, routing_links_at
from cocogames.models.roi import Roi

__all__ = ["FPS", "SIZE", "TRAIL_STAGES", "write_animation", "ffmpeg_exe"]

#: frames (stages) per second of video
FPS = 5
#: (width, height) of every frame, pixels (multiples of 16, as H.264 wants)
SIZE = (960, 720)
#: each UAV's trail: its last positions over this many stages
TRAIL_STAGES = 10
_DPI = 100


def ffmpeg_exe() -> str | None:
    """The ffmpeg binary of ``imageio-ffmpeg``, or None where it is not installed."""
    try:
        import imageio_ffmpeg
        return imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError):
        return None


class _Renderer:
    """Draws stage ``k`` of a run onto one reused matplotlib figure."""

    def __init__(self, run):
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.collections import LineCollection
        from matplotlib.patches import Ellipse

        self.run = run
        sc = run.scenario
        traj = run.trajectory
        self.times = np.sort(traj["t"].unique())
        uav = traj[traj["kind"] == "uav"].sort_values(["t", "id"])
        ue = traj[traj["kind"] == "ue"].sort_values(["t", "id"])
        n, m, s = sc.swarm.n_uavs, sc.ues.n_ues, len(self.times)
        self.uav_xy = uav[["x", "y"]].to_numpy().reshape(s, n, 2)
        self.ue_xy = ue[["x", "y"]].to_numpy().reshape(s, m, 2)
        r = sc.roi
        self.rois = [Roi.from_ue_positions(self.ue_xy[k], r.cell_size, r.level, r.sigma_min)
                     for k in range(s)]
        w, h = SIZE
        self.fig = plt.figure(figsize=(w / _DPI, h / _DPI), dpi=_DPI)
        ax = self.ax = self.fig.add_axes((0.08, 0.08, 0.9, 0.84))
        lo = np.minimum(self.uav_xy.min(axis=(0, 1)), self.ue_xy.min(axis=(0, 1)))
        hi = np.maximum(self.uav_xy.max(axis=(0, 1)), self.ue_xy.max(axis=(0, 1)))
        for roi in self.rois:
            a, _, _ = roi.ellipse()
            lo, hi = np.minimum(lo, roi.mean - a), np.maximum(hi, roi.mean + a)
        pad = 0.05 * max(float(np.max(hi - lo)), 20.0)
        ax.set_xlim(lo[0] - pad, hi[0] + pad)
        ax.set_ylim(lo[1] - pad, hi[1] + pad)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.grid(alpha=0.3)
        big = n > 60
        self.ellipse = Ellipse((0, 0), 1, 1, fill=False, color=ROI_COLOR, lw=1.8,
                               label="ROI (95% ellipse, this stage)")
        ax.add_patch(self.ellipse)
        self.links = LineCollection([], colors="#3c4150", linestyles=":", lw=1.0,
                                    label="routing links (hop count 1)")
        ax.add_collection(self.links)
        self.trails = LineCollection([], colors=UAV_COLOR, lw=1.2, alpha=0.6,
                                     label=f"UAV trails (last {TRAIL_STAGES} stages)")
        ax.add_collection(self.trails)
        ax.plot(*self.uav_xy[0].T, "^", color=UAV_COLOR, mfc="none", ms=4 if big else 7,
                alpha=0.6, label="UAV start")
        (self.ue_dots,) = ax.plot([], [], "o", color=UE_COLOR, ms=3 if big else 6, label="UEs")
        (self.uav_dots,) = ax.plot([], [], "^", color=UAV_COLOR, ms=4 if big else 9,
                                   label="UAVs" if big else "UAVs (label: id)")
        self.labels = [] if big else [ax.annotate(str(i), (0, 0), xytext=(4, 4),
                                                  textcoords="offset points", fontsize=8,
                                                  color="#7a1010") for i in range(n)]
        ax.legend(loc="upper right", fontsize=8, framealpha=0.85)
        self.title = ax.set_title("")
        self.label = (f"{controller_label(sc)} · {sc.preset} · {n} UAVs · seed {sc.seed}")

    def draw(self, k: int) -> np.ndarray:
        """Stage ``k`` as an ``[h, w, 3]`` uint8 image."""
        t = self.times[k]
        xy = self.uav_xy[k]
        roi = self.rois[k]
        a, b, angle = roi.ellipse()
        self.ellipse.set_center(tuple(roi.mean))
        self.ellipse.width, self.ellipse.height, self.ellipse.angle = 2 * a, 2 * b, angle
        pairs, _ = routing_links_at(self.run, t) if self.run.links is not None else (
            np.zeros((0, 2), dtype=int), False)
        self.links.set_segments(xy[pairs] if len(pairs) else [])
        start = max(0, k - TRAIL_STAGES + 1)
        self.trails.set_segments([self.uav_xy[start:k + 1, i] for i in range(xy.shape[0])]
                                 if k > start else [])
        self.ue_dots.set_data(*self.ue_xy[k].T)
        self.uav_dots.set_data(*xy.T)
        for label, p in zip(self.labels, xy):
            label.xy = tuple(p)
        self.title.set_text(f"{self.label} · t = {t:g} s")
        self.fig.canvas.draw()
        return np.asarray(self.fig.canvas.buffer_rgba())[:, :, :3].copy()

    def close(self):
        import matplotlib.pyplot as plt
        plt.close(self.fig)


def write_animation(run, out_dir, progress: Callable[[int, int], None] | None = None,
                    fmt: str = "mp4") -> Path:
    """Write ``out_dir/trajectory.mp4`` (or ``.gif`` when ``fmt`` is "gif" or no ffmpeg runs)
    and return its path.

    ``run`` has ``scenario``, ``trajectory`` and ``links`` (a ``SimulationResult`` or a
    ``RunTables``); ``progress(done, total)`` is called after each frame.
    """
    renderer = _Renderer(run)
    try:
        exe = ffmpeg_exe() if fmt == "mp4" else None
        if exe is not None:
            try:
                return _write_mp4(renderer, Path(out_dir) / "trajectory.mp4", progress)
            except (OSError, RuntimeError):  # a broken ffmpeg: fall back to a GIF
                pass
        return _write_gif(renderer, Path(out_dir) / "trajectory.gif", progress)
    finally:
        renderer.close()


def _write_mp4(renderer, path: Path, progress) -> Path:
    import imageio_ffmpeg
    total = len(renderer.times)
    with atomic_write(path) as tmp:
        writer = imageio_ffmpeg.write_frames(str(tmp), SIZE, fps=FPS, codec="libx264",
                                             pix_fmt_out="yuv420p", quality=7,
                                             output_params=["-f", "mp4"],
                                             ffmpeg_log_level="error", macro_block_size=16)
        writer.send(None)
        try:
            for k in range(total):
                writer.send(renderer.draw(k))
                if progress:
                    progress(k + 1, total)
        finally:
            writer.close()
    return path


def _write_gif(renderer, path: Path, progress) -> Path:
    from PIL import Image
    total = len(renderer.times)
    frames = []
    for k in range(total):
        frames.append(Image.fromarray(renderer.draw(k)).quantize(colors=128))
        if progress:
            progress(k + 1, total)
    with atomic_write(path) as tmp:
        frames[0].save(tmp, format="GIF", save_all=True, append_images=frames[1:],
                       duration=int(1000 / FPS), loop=0)
    return path
