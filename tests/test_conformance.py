"""Conformance suites: every registered controller, network backend and stage solver passes the
contract of :mod:`cocogames.testing` (its oracles: shapes and invariants, repeatability for one
seed, stream independence, and the reference solver's marginals and actions), and so does a
plug-in defined by a user."""

import numpy as np
import pytest

from cocogames import Scenario
from cocogames.config.plugins import PluginUnavailable
from cocogames.controllers import REGISTRY as CONTROLLERS
from cocogames.controllers import Controller, Decision
from cocogames.game import REGISTRY as SOLVERS
from cocogames.network import REGISTRY as BACKENDS
from cocogames.testing import check_backend, check_controller, check_solver


def _resolve(registry, name):
    try:
        return registry.resolve(name)
    except PluginUnavailable as exc:
        pytest.skip(str(exc))


@pytest.mark.parametrize("name", CONTROLLERS.names())
def test_every_registered_controller_conforms(name):
    """Oracle: the controller contract of cocogames.testing.check_controller."""
    check_controller(_resolve(CONTROLLERS, name), Scenario(controller=name, duration=3.0))


@pytest.mark.parametrize("name", BACKENDS.names())
def test_every_registered_backend_conforms(name):
    """Oracle: the backend contract of cocogames.testing.check_backend (NS-3 included where
    the ns3 extra is installed)."""
    check_backend(_resolve(BACKENDS, name))


@pytest.mark.parametrize("name", SOLVERS.names())
def test_every_registered_solver_conforms(name):
    """Oracle: the reference solver's marginals (1e-9) and actions on random small games."""
    check_solver(_resolve(SOLVERS, name))


class Hover(Controller):
    """Every UAV holds still (a user's controller for the checks)."""

    name = "hover"

    def act(self, obs):
        return Decision.velocities(np.zeros((obs.n_uavs, 2)), obs)


class Broken(Controller):
    """Returns a command of the wrong shape: the check must catch it."""

    name = "broken"

    def act(self, obs):
        return Decision("velocity", np.zeros((obs.n_uavs, 3)), obs.uav_pos.copy())


def test_a_users_controller_runs_the_same_checks():
    """Oracle: the contract accepts a correct user controller and rejects a broken one."""
    check_controller(Hover, Scenario(duration=2.0))
    with pytest.raises(AssertionError, match="command shape"):
        check_controller(Broken, Scenario(duration=2.0))


def test_plugin_names_are_checked_when_built_with_suggestions():
    """Oracle: the registry's one-line error names the key, the bad value and the closest name."""
    from cocogames.config import ConfigError
    with pytest.raises(ConfigError, match=r"scenario.controller: unknown controller 'cocoa'.*"
                                          r"did you mean 'coco'"):
        CONTROLLERS.build("cocoa", Scenario())
    with pytest.raises(ConfigError, match="game.solver: unknown stage solver 'fastest'"):
        SOLVERS.resolve("fastest")


def test_module_class_spec_resolves_from_the_current_folder(tmp_path, monkeypatch, still_module):
    """Oracle: a module written to the current folder is importable as module:Class and builds
    the user's class, as `coco run --controller mymod:Still` would."""
    still_module("mymod_conformance")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr("sys.path", [p for p in __import__("sys").path if p not in ("", ".")])
    ctrl = CONTROLLERS.build("mymod_conformance:Still", Scenario())
    assert type(ctrl).__name__ == "Still"


# --- one source of defaults ------------------------------------------------------------------

def test_constructors_without_arguments_give_the_scenario_defaults():
    """Oracle: the default scenario: every no-argument constructor equals the plug-in built
    from Scenario(), and flying CoCoController() reproduces the default run exactly."""
    import dataclasses

    from cocogames import simulate
    from cocogames.config import AdaptiveParams, DiskParams, GameParams, NetworkParams
    from cocogames.controllers.adaptive import AdaptiveController, LloydController
    from cocogames.controllers.coco import CocoController, DiskController
    from cocogames.game.fast import FastSolver
    from cocogames.network import AnalyticBackend
    from cocogames.sim import Simulator

    sc = Scenario()
    a, b = CocoController(), CocoController.from_scenario(sc)
    assert a.game == b.game == GameParams() and type(a.solver) is type(b.solver) is FastSolver
    assert np.array_equal(a.accelerations, b.accelerations) and a.ue_height == b.ue_height
    d = DiskController()
    assert d.radius == DiskParams().radius and d.game == dataclasses.replace(GameParams(),
                                                                            hop_limit=1)
    assert AdaptiveController().params == AdaptiveParams() and AdaptiveController().dt == sc.dt
    assert LloydController().gain == AdaptiveParams().gain
    assert AnalyticBackend(5).link_hold == NetworkParams().link_hold
    run = Simulator(sc, controller=CocoController()).run()
    assert run.trajectory.equals(simulate(sc).trajectory)
