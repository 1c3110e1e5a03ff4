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


#: a user's controller module (every UAV holds still), for the plug-in tests
STILL_MODULE = (
    "import numpy as np\n"
    "from cocogames.controllers import Controller, Decision\n"
    "class Still(Controller):\n"
    "    name = 'still'\n"
    "    def act(self, obs):\n"
    "        return Decision.velocities(np.zeros((obs.n_uavs, 2)), obs)\n")


@pytest.fixture
def still_module(tmp_path):
    """Writes ``<name>.py`` holding the ``Still`` controller into ``tmp_path``; returns a
    function ``write(name) -> tmp_path``."""
    def write(name):
        (tmp_path / f"{name}.py").write_text(STILL_MODULE)
        return tmp_path
    return write
