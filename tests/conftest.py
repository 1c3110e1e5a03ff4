import numpy as np
import pytest

from cocogames.models.roi import Roi


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture
def small_roi():
    """A ROI around five UEs spread like the default scenario."""
    ue = np.random.default_rng(7).normal(0.0, 1.0, size=(5, 2)) * [60.0, 30.0]
    return Roi.from_ue_positions(ue)
