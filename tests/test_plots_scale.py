"""trajectory.png at scale: the coverage heat map (against a brute-force best RSS) and what
the scale view draws (no per-UAV labels, rasterised collections, a short legend)."""

import numpy as np
import pytest

from cocogames.config import ChannelParams
from cocogames.io.plots import SCALE_VIEW_FROM, coverage_map, plot_trajectory
from cocogames.models.channel import rss_between_dbm
from cocogames.models.roi import Roi
from cocogames.testing import synthetic_run


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_coverage_map_is_the_best_rss_over_the_uavs(seed):
    """Oracle: brute force, the max over every UAV of the expected RSS at each cell (UAVs at
    different heights, UEs at 1.5 m, a non-default path-loss exponent)."""
    rng = np.random.default_rng(seed)
    pos = np.column_stack([rng.uniform(-200, 200, (30, 2)), rng.uniform(10, 40, 30)])
    roi = Roi.from_ue_positions(rng.normal(size=(20, 2)) * [80.0, 40.0])
    ch = ChannelParams(exponent=2.7)
    cells = np.column_stack([roi.cells, np.full(len(roi.cells), 1.5)])
    brute = rss_between_dbm(cells[:, None, :], pos[None, :, :], ch).max(axis=1)
    np.testing.assert_allclose(coverage_map(pos, roi, 1.5, ch), brute, rtol=0, atol=1e-9)


def test_the_scale_view_has_no_per_uav_artists():
    """Oracle: what the scale view promises. At SCALE_VIEW_FROM UAVs: no id labels, one line
    collection each for the paths and the links (every final link, rasterised), the heat map
    holds coverage_map's values on the ROI's cells, and the legend has six entries or fewer."""
    from matplotlib.collections import LineCollection
    run = synthetic_run(SCALE_VIEW_FROM, 4)
    fig = plot_trajectory(run)
    ax = fig.axes[0]
    assert len(ax.texts) == 0 and len(ax.lines) == 0
    cols = [c for c in ax.collections if isinstance(c, LineCollection)]
    assert len(cols) == 2 and all(c.get_rasterized() for c in cols)
    last = run.links[run.links["t"] == 3.0]
    assert len(cols[1].get_segments()) == len(last)
    assert len(cols[0].get_segments()) == SCALE_VIEW_FROM
    (im,) = ax.images
    traj = run.trajectory
    pos = traj[(traj["kind"] == "uav") & (traj["t"] == 3.0)].sort_values("id")[["x", "y", "z"]]
    want = coverage_map(pos.to_numpy(), run.rois[-1], run.scenario.ues.height,
                        run.scenario.channel)
    shown = np.asarray(im.get_array(), float)
    assert np.isfinite(shown).sum() == run.rois[-1].n_cells
    np.testing.assert_allclose(np.sort(shown[np.isfinite(shown)]), np.sort(want))
    assert len(ax.get_legend().get_texts()) <= 6


def test_small_runs_keep_the_detailed_view():
    """Oracle: the view below the threshold draws one labelled path per UAV (ids up to 60)."""
    run = synthetic_run(9, 3)
    ax = plot_trajectory(run).axes[0]
    assert sorted(t.get_text() for t in ax.texts) == [str(i) for i in range(9)]
    assert len(ax.images) == 0
