"""The sections of a scenario: one frozen, validated dataclass per TOML table, and every mode
list and default of the package (SPEC §1, §7).

This module is the one source of defaults: controllers, games and solvers built with no
arguments read theirs from here, so code and files cannot drift apart.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from .schema import ConfigError, check, check_fields, suggest

__all__ = [
    "COVERAGE_MODES", "SOLVE_MODES", "SETTLE_MODES", "REST_RULES", "AVOIDANCE", "NS3_MOTIONS", "NS3_PROFILES",
    "UE_MOTIONS", "HORIZON_MODES", "CityParams", "UE_MODELS", "A2G_ENVIRONMENTS", "OFDM_RATES_MBPS",
    "SENSING_MODES",
    "INFORMATION_MODES", "InformationParams",
    "ChannelParams", "RoiParams", "SwarmParams", "UeParams", "GameParams", "NetworkParams",
    "DiskParams", "AdaptiveParams", "Ns3Params", "SummaryParams", "DEFAULT_CHANNEL", "choice",
    "SPEED_LIMITS", "AirframeParams", "KEEP_MODES", "COVERAGE_NORMS",
]

COVERAGE_MODES = ("fixed", "expected")
#: the named coverage horizons of ``[game] horizon`` (a distance in metres is the third form)
HORIZON_MODES = ("auto", "none", "bounded")
SOLVE_MODES = ("distributed", "centralized")
SETTLE_MODES = ("braking", "effort", "braking+effort", "none")
#: how the rest tie-break's tolerance is set (GameParams.rest_rule)
REST_RULES = ("absolute", "relative")
#: over which cells a player's coverage weights are normalised (GameParams.coverage_norm)
COVERAGE_NORMS = ("roi", "reach")
#: how a player's pairwise term is taken over its neighbours (GameParams.pairwise_norm)
PAIRWISE_NORMS = ("sum", "mean")
#: ``[game] keep_connected`` / ``[disk] keep_connected``: connectivity keeping (docs/connectivity.md)
KEEP_MODES = ("none", "lmst")
AVOIDANCE = ("orca", "none")
NS3_MOTIONS = ("glide", "hold")
#: the ns3 backend's named OLSR timer sets (s): NS-3's defaults, as the paper's authors ran
#: them ("paper"), and a set whose neighbour hold (0.75 s) is shorter than one stage ("fast")
NS3_PROFILES = {
    "paper": {"hello_interval": 2.0, "tc_interval": 5.0, "warmup": 20.0},
    "fast": {"hello_interval": 0.25, "tc_interval": 0.5, "warmup": 3.0},
}
#: how the UEs move: standing still, or holding then walking to goals (world.ues)
UE_MOTIONS = ("static", "goal_walk", "hotspot_walk")
#: the channel of the UAV-UE links (``[channel] ue_model``)
UE_MODELS = ("log_distance", "al_hourani")
#: the Al-Hourani environments (``[channel] environment``; :mod:`cocogames.models.a2g`)
A2G_ENVIRONMENTS = ("suburban", "urban", "dense_urban", "high_rise_urban")
#: how the analytic backend's links enter the routing view (``[network] sensing``)
SENSING_MODES = ("hold", "hello")
#: the 802.11a OFDM PHY rates (Mbit/s, 20 MHz channel) of ``[network]``'s MAC
OFDM_RATES_MBPS = (6.0, 9.0, 12.0, 18.0, 24.0, 36.0, 48.0, 54.0)
#: what a UAV knows of the others: what reached it over the network, or the truth
#: what a negotiation message carries (``[information] negotiation_message``)
NEGOTIATION_MESSAGES = ("marginal", "action")
INFORMATION_MODES = ("network", "perfect")
#: how ``[swarm] v_max`` limits a UAV's horizontal velocity: each axis clipped (the paper's
#: setting, so a diagonal reaches sqrt(2) v_max), or the speed (the norm) scaled down to it
SPEED_LIMITS = ("axis", "norm")


def choice(value: str, options, key: str) -> None:
    """Raise a :class:`ConfigError` about ``key`` unless ``value`` is one of ``options``."""
    if value not in options:
        raise ConfigError(f"{key}: {value!r} is not one of {', '.join(options)}"
                          f"{suggest(str(value), options)}")


def _finite(value) -> bool:
    return isinstance(value, (int, float)) and math.isfinite(value)


def _integer(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


@dataclass(frozen=True)
class ChannelParams:
    """Parameters of the log-distance channel.

    Attributes
    ----------
    tx_power_dbm : float [dBm]
        Transmit power ``T0`` in dBm (NS-3 WifiPhy default 16.0206 dBm).
    ref_loss_db : float [dB]
        Loss ``L0`` at the reference distance, dB (NS-3 LogDistance default, Friis at 5.15 GHz).
    exponent : float
        Path-loss exponent ``n_ple`` (dimensionless).
    ref_distance_m : float [m]
        Reference distance ``d0`` in metres; also the distance floor.
    fading_var_db2 : float [dB²]
        Variance of the zero-mean Gaussian fading ``F`` in dB².
    sensitivity_dbm : float [dBm]
        Receiver sensitivity ``S`` in dBm: a UAV-UAV link exists when its RSS >= S.
    fading : bool
        Whether sampled links and the faded metric include fading at all.
    ue_model : {"log_distance", "al_hourani"}
        The channel of the UAV-UE links (the UAV-UAV links always use the log-distance model
        above): "log_distance", the paper's (the default); "al_hourani", the air-to-ground
        model of Al-Hourani, Kandeepan, Lardner (IEEE WCL 2014,
        :mod:`cocogames.models.a2g`): free-space loss at ``carrier_hz`` plus the mean excess
        loss of LoS and NLoS weighted by the LoS probability of the elevation angle, with the
        same transmit power ``T0``. Fading on the UE links is the Gaussian dB fading above in
        both models (``fading``, ``fading_var_db2``): one draw per UE-UAV pair and stage for
        the faded metric, none in the expected RSS, the game and the SINR metrics.
    environment : {"suburban", "urban", "dense_urban", "high_rise_urban"}
        The Al-Hourani environment (Table I of the letter), read with ``ue_model =
        "al_hourani"`` only.
    carrier_hz : float [Hz]
        Carrier frequency of the air-to-ground model, Hz: 2 GHz, the frequency of the
        letter's excess losses (the log-distance model's carrier is in ``ref_loss_db``).
    bandwidth_hz : float [Hz]
        Bandwidth of the UE downlink, Hz (SINR noise and Shannon rate): 20 MHz, the 802.11a
        channel width of the paper's radio.
    noise_figure_db : float [dB]
        Receiver noise figure, dB: 7 dB, NS-3's ``WifiPhy::RxNoiseFigure`` default.
    reuse : int
        Frequency-reuse factor r of the UE downlink: the band is split into r channels of
        ``bandwidth_hz / r``, UAV i transmits on channel ``i mod r``, and a UE hears
        interference from the other UAVs on its serving UAV's channel (1: every UAV on one
        channel, the default).
    outage_sinr_db : float [dB]
        A UE is in outage when its SINR is below this, dB: 12 dB, the SNR that the
        sensitivity S (-82 dBm, 802.11a's minimum sensitivity at 6 Mbit/s) has over the
        thermal noise of 20 MHz with a 7 dB noise figure (-93.97 dBm), rounded: without
        interference a UE is in outage exactly when a UAV link at its RSS would not exist.
    """

    tx_power_dbm: float = 16.0206
    ref_loss_db: float = 46.6777
    exponent: float = 3.0
    ref_distance_m: float = 1.0
    fading_var_db2: float = 32.0
    sensitivity_dbm: float = -82.0
    fading: bool = True
    ue_model: str = "log_distance"
    environment: str = "urban"
    carrier_hz: float = 2.0e9
    bandwidth_hz: float = 20.0e6
    noise_figure_db: float = 7.0
    reuse: int = 1
    outage_sinr_db: float = 12.0

    def __post_init__(self) -> None:
        check_fields(self, "channel")
        for name in ("tx_power_dbm", "ref_loss_db", "exponent", "ref_distance_m",
                     "fading_var_db2", "sensitivity_dbm"):
            value = getattr(self, name)
            check(_finite(value), f"channel.{name}", f"must be a finite number, got {value!r}")
        check(self.exponent > 0, "channel.exponent", f"must be > 0, got {self.exponent}")
        check(self.ref_distance_m > 0, "channel.ref_distance_m",
              f"must be > 0 m, got {self.ref_distance_m}")
        check(self.fading_var_db2 >= 0, "channel.fading_var_db2",
              f"must be >= 0 dB², got {self.fading_var_db2}")
        choice(self.ue_model, UE_MODELS, "channel.ue_model")
        choice(self.environment, A2G_ENVIRONMENTS, "channel.environment")
        for name in ("carrier_hz", "bandwidth_hz"):
            value = getattr(self, name)
            check(_finite(value) and value > 0, f"channel.{name}",
                  f"must be > 0 Hz, got {value!r}")
        for name in ("noise_figure_db", "outage_sinr_db"):
            value = getattr(self, name)
            check(_finite(value), f"channel.{name}", f"must be a finite number, got {value!r}")
        check(isinstance(self.reuse, int) and not isinstance(self.reuse, bool)
              and self.reuse >= 1, "channel.reuse",
              f"must be an integer >= 1, got {self.reuse!r}")

    @property
    def fading_std_db(self) -> float:
        """Standard deviation of the fading in dB (0 when fading is off)."""
        return float(math.sqrt(self.fading_var_db2)) if self.fading else 0.0

    def range_m(self) -> float:
        """Distance (m) at which the expected RSS equals the sensitivity."""
        margin = self.tx_power_dbm - self.ref_loss_db - self.sensitivity_dbm
        return float(self.ref_distance_m * 10.0 ** (margin / (10.0 * self.exponent)))



DEFAULT_CHANNEL = ChannelParams()


@dataclass(frozen=True)
class RoiParams:
    """How the ROI is built from UE positions.

    Attributes
    ----------
    cell_size : float [m]
        Side of a square cell, metres.
    level : float
        Probability mass of the concentration ellipse, in (0, 1).
    sigma_min : float [m]
        Floor added to the covariance diagonal as ``sigma_min**2``, metres.
    """

    cell_size: float = 10.0
    level: float = 0.95
    sigma_min: float = 10.0

    def __post_init__(self) -> None:
        check_fields(self, "roi")
        check(_finite(self.cell_size) and self.cell_size > 0, "roi.cell_size",
              f"must be > 0 m, got {self.cell_size}")
        check(_finite(self.level) and 0.0 < self.level < 1.0, "roi.level",
              f"must be in (0, 1), got {self.level}")
        check(_finite(self.sigma_min) and self.sigma_min >= 0, "roi.sigma_min",
              f"must be >= 0 m, got {self.sigma_min}")


@dataclass(frozen=True)
class SwarmParams:
    """The UAVs.

    Attributes
    ----------
    n_uavs : int
        Number of UAVs.
    altitude : float [m]
        Flight height.
    spacing : float or None [m]
        Pitch of the start grid (omitted = the preset's: 2 m, or 50 m for ``scale``).
    v_max : float [m/s]
        Speed limit per axis.
    accel_max : float [m/s²]
        Largest acceleration per axis.
    accel_step : float [m/s²]
        Step of the action grid (``accel_max`` must be a whole multiple of it).
    speed_limit : {"axis", "norm"}
        How ``v_max`` applies (:data:`SPEED_LIMITS`): "axis" (the default, the paper's: each of
        vx, vy clipped to ``v_max``, so a diagonal flies at up to sqrt(2) v_max) or "norm" (the
        horizontal speed ``|(vx, vy)|`` scaled down to ``v_max``; docs/energy.md).
    battery_wh : float or None [Wh]
        Each UAV's usable battery energy (omitted = none, and the summary's endurance is null),
        for the summary's ``endurance_left_s`` (docs/energy.md).
    accel_z_max : float [m/s²]
        Largest vertical acceleration (docs/altitude.md; 0, the default, flies every UAV at
        ``altitude``, the paper's setting; > 0 makes the action set the product of the planar
        grid and the vertical steps ``-accel_z_max..accel_z_max`` in ``accel_z_step``).
    accel_z_step : float [m/s²]
        Step of the vertical actions.
    vz_max : float [m/s]
        Vertical speed limit.
    altitude_min : float [m]
        Lowest altitude of the band the UAVs fly in with altitude decisions.
    altitude_max : float [m]
        Highest altitude of that band (default 120 m, the usual 400 ft ceiling of small-UAV
        rules).
    """

    n_uavs: int = 5
    altitude: float = 20.0
    spacing: float | None = None
    v_max: float = 5.0
    accel_max: float = 3.0
    accel_step: float = 1.0
    speed_limit: str = "axis"
    battery_wh: float | None = None
    accel_z_max: float = 0.0
    accel_z_step: float = 1.0
    vz_max: float = 3.0
    altitude_min: float = 10.0
    altitude_max: float = 120.0

    def __post_init__(self):
        check_fields(self, "swarm")
        check(self.n_uavs >= 1, "swarm.n_uavs", f"need at least one UAV, got {self.n_uavs}")
        check(self.altitude >= 0, "swarm.altitude", f"must be >= 0 m, got {self.altitude}")
        check(self.spacing is None or self.spacing > 0, "swarm.spacing", f"must be > 0 m, got {self.spacing}")
        check(self.v_max > 0, "swarm.v_max", f"must be > 0 m/s, got {self.v_max}")
        check(self.accel_max > 0, "swarm.accel_max", f"must be > 0 m/s², got {self.accel_max}")
        check(0 < self.accel_step <= self.accel_max, "swarm.accel_step",
              f"must be in (0, accel_max], got {self.accel_step}")
        ratio = self.accel_max / self.accel_step
        check(abs(ratio - round(ratio)) < 1e-9, "swarm.accel_step",
              "accel_max must be a whole multiple of accel_step")
        choice(self.speed_limit, SPEED_LIMITS, "swarm.speed_limit")
        check(self.battery_wh is None or self.battery_wh > 0, "swarm.battery_wh",
              f"must be > 0 Wh, got {self.battery_wh}")
        check(self.accel_z_max >= 0, "swarm.accel_z_max",
              f"must be >= 0 m/s² (0: fixed altitude), got {self.accel_z_max}")
        check(self.accel_z_step > 0, "swarm.accel_z_step",
              f"must be > 0 m/s², got {self.accel_z_step}")
        check(self.vz_max > 0, "swarm.vz_max", f"must be > 0 m/s, got {self.vz_max}")
        check(0 <= self.altitude_min <= self.altitude_max, "swarm.altitude_min",
              f"must be in [0, altitude_max = {self.altitude_max}] m, got {self.altitude_min}")
        if self.altitude_decisions:
            ratio = self.accel_z_max / self.accel_z_step
            check(abs(ratio - round(ratio)) < 1e-9, "swarm.accel_z_step",
                  "accel_z_max must be a whole multiple of accel_z_step")
            check(self.altitude_min <= self.altitude <= self.altitude_max, "swarm.altitude",
                  f"must be in [altitude_min, altitude_max] = [{self.altitude_min}, "
                  f"{self.altitude_max}] m with altitude decisions, got {self.altitude}")

    @property
    def altitude_decisions(self) -> bool:
        """Whether the UAVs choose their altitude (``accel_z_max > 0``)."""
        return self.accel_z_max > 0


@dataclass(frozen=True)
class UeParams:
    """The user equipment (UEs).

    Attributes
    ----------
    n_ues : int or None
        Number of UEs (omitted = the preset's: 5, or n_uavs for ``scale`` and ``city``).
    height : float [m]
        Antenna height.
    spread : (float, float) or None [m]
        Standard deviation of the initial positions in x, y (omitted = the preset's: (60, 30),
        or grown with n for ``scale``).
    motion : {"static", "goal_walk", "hotspot_walk"} or None
        "static" (the UEs stand still), "goal_walk" (they hold, then walk to goals) or
        "hotspot_walk" (the ``city`` preset's: a share of them walks to another hotspot);
        omitted = the preset's: "goal_walk" for ``moving``, "hotspot_walk" for ``city``.
    speed : float [m/s]
        Walking speed of ``goal_walk``.
    hold : float [s]
        Time before the UEs start walking.
    goal_distance : float [m]
        Distance of the goal centre from the origin.
    goal_spread : float [m]
        Standard deviation of the goals around it.
    avoidance : {"orca", "none"}
        "orca" (UE-UE collision avoidance) or "none".
    radius : float [m]
        UE radius for ORCA.
    """

    n_ues: int | None = None
    height: float = 1.5
    spread: tuple[float, float] | None = None
    motion: str | None = None
    speed: float = 1.5
    hold: float = 10.0
    goal_distance: float = 100.0
    goal_spread: float = 30.0
    avoidance: str = "orca"
    radius: float = 1.0

    def __post_init__(self):
        check_fields(self, "ues")
        check(self.n_ues is None or self.n_ues >= 1, "ues.n_ues",
              f"need at least one UE, got {self.n_ues}")
        check(self.spread is None or all(s >= 0 for s in self.spread), "ues.spread",
              "must be >= 0 m")
        if self.motion is not None:
            choice(self.motion, UE_MOTIONS, "ues.motion")
        check(self.height >= 0, "ues.height", f"must be >= 0 m, got {self.height}")
        check(self.speed >= 0, "ues.speed", f"must be >= 0 m/s, got {self.speed}")
        check(self.hold >= 0, "ues.hold", f"must be >= 0 s, got {self.hold}")
        check(self.goal_distance >= 0, "ues.goal_distance",
              f"must be >= 0 m, got {self.goal_distance}")
        check(self.goal_spread >= 0, "ues.goal_spread", "must be >= 0 m")
        check(self.radius > 0, "ues.radius", "must be > 0 m")
        choice(self.avoidance, AVOIDANCE, "ues.avoidance")


@dataclass(frozen=True)
class GameParams:
    """The CoCo stage game and its solver.

    Attributes
    ----------
    hop_limit : int
        k, the neighbourhood hop limit (N_i = the UAVs within k hops of i).
    alpha_a : float
        Weight of the coverage term.
    alpha_b : float
        Weight of the pairwise RSS term.
    coverage : {"fixed", "expected"}
        "fixed" (neighbours held at their coasting predictions inside the coverage max; the
        default, chosen by measurement: same final RSS as "expected", ~40x cheaper) or
        "expected" (exact expectation of the max under the neighbours' marginals), SPEC §6.
    solve : {"distributed", "centralized"}
        One local game per UAV on its neighbourhood (the paper's setting), or one game over all.
    settle : {"braking", "effort", "braking+effort", "none"}
        How chattering is prevented (SPEC §5): "braking" evaluates each action at the point
        where the UAV could come to rest braking at the largest acceleration, "effort"
        subtracts effort_weight·|a|², "braking+effort" does both, "none" is the plain myopic
        one-stage prediction of the paper.
    effort_weight : float [dB/(m/s²)²]
        Weight of the effort term of ``settle = "effort"``.
    rest_tolerance_db : float [dB]
        Actions whose expected payoff is within this many dB of the best count as tied when the
        executed action is chosen, and ties go to the action that brings the UAV closest to rest
        (0 breaks exact ties only), with ``rest_rule = "absolute"``.
    rest_rule : {"absolute", "relative"} or None
        How the rest tie-break's tolerance is set (issue 24; omitted = the preset's:
        "absolute" for stationary, moving and city, where with ``coverage_norm = "reach"``
        it gains more than "relative" in each of 4 seeds; "relative" for scale, where with
        the reach norm and ``pairwise_norm = "mean"`` 256 and 1000 UAVs keep improving the
        coverage while they slow down, and the absolute rule rests them within 5 s,
        docs/city.md). "absolute":
        ``rest_tolerance_db`` dB, the rule before issue 24. "relative": ``rest_fraction``
        times the player's own payoff range in its local game (max - min of its expected
        payoff over its feasible actions: what its own actions can change); invariant to the
        scale of the payoffs, so it means the same for one UAV of five and one of ten
        thousand, where the ROI weights of a UAV's cells shrink as 1/n (the site's page
        "Large swarms that coordinate", docs/city.md).
    coverage_norm : {"roi", "reach"} or None
        Over which cells a player's coverage term is averaged (issue 24; omitted = the
        preset's: "roi" for stationary and moving, "reach" for scale and city; docs/city.md
        has the measurements behind each). "roi" (the
        paper's game): the ROI weights as they are, normalised over the whole ROI, so that
        under a coverage horizon what one UAV's action changes shrinks as 1/n when the ROI
        grows with the swarm. "reach": player p's coverage is multiplied by 1 / (the ROI
        weight of the cells within p's coverage horizon), the weights renormalised over what
        p can reach, so that the coverage term is the average RSS over p's reach, in dB
        at every swarm size, against the same pairwise term and the same rest tolerance.
        Where p's reach holds every ROI cell (the paper's configurations, any game without a
        horizon) the factor is exactly 1: the same game as "roi". A player that reaches no
        cell keeps the factor 1. Not with ``horizon = "bounded"`` (its proven bound is on the
        unscaled term).
    pairwise_norm : {"sum", "mean"} or None
        How player i's pairwise term ``alpha_b psi_R(c_i, c_j)`` is taken over its
        neighbours j in its game (issue 24; omitted = the preset's: "sum" for stationary,
        moving and city, "mean" for scale).
        "sum" (the paper's game, SPEC §6): the sum over N_i, so that its pull toward the
        neighbours grows with |N_i| (4 in the paper's n = 5, about 30 in a 3-hop neighbourhood
        at n = 1000) while the coverage term does not. "mean": the sum divided by |N_i|, the
        average over the neighbours, as a mean-field game's interaction is the average over
        the population (Huang, Malhamé and Caines, Commun. Inf. Syst. 2006; Lasry and Lions,
        Jpn. J. Math. 2007), so that the balance of the two terms does not depend on how many
        neighbours a player has (docs/city.md).
    rest_fraction : float
        The relative rule's tolerance, a fraction in [0, 1) of the payoff range (0.4: 0.02 dB
        over 0.047 dB, the median payoff range of a player's actions in the paper's stationary
        n = 5 and n = 8 runs, so that at the paper's scale it is the old tolerance).
    tol : float
        Mean-field stopping rule: largest change of a marginal in a sweep.
    max_sweeps : int
        Mean-field sweep cap.
    solver : str
        The stage solver, a name of the solver registry (``cocogames.solvers`` entry points) or
        ``package.module:Class``: "fast" (:mod:`cocogames.game.fast`, locality and compiled
        kernels) or "reference" (:mod:`cocogames.game.reference`, the plain transcription);
        both give the same marginals (to 1e-9) and actions.
    threads : int
        Local games solved in parallel threads, or worker processes with ``executor =
        "processes"`` (0 = one per core).
    executor : {"threads", "processes"}
        Where a stage's local games are solved (issue 25): "threads" (the default, a thread
        pool in this process) or "processes" (worker processes, the stage's shared inputs sent
        once per stage through shared memory; the same decisions,
        :class:`cocogames.controllers.executor.ProcessExecutor`).
    horizon : {"auto", "none"} or float [m]
        The coverage horizon, "auto" (the default), "none" or a distance in metres. For player
        p of a stage game, a ROI cell whose 3D distance (UAV altitude to the UE height) to every
        one of p's candidate points (the evaluation points of its feasible actions and of its
        coasting action) exceeds the horizon contributes nothing to p's terms: p's coverage
        sums over the cells within the horizon only (the neighbours' RSS still enters the max
        there). "none" is the exact paper game (every cell counts); "auto" is
        :meth:`horizon_m`'s distance at which the expected RSS plus horizon_sigmas fading
        standard deviations falls to the sensitivity, chosen by measurement (the site's
        page "Coverage horizon"). "bounded" (issue 25) sets the horizon per local game so that
        the cells it drops change every difference between two of a player's actions' payoffs
        by at most horizon_error_db in total (a proven bound, the site's page "A coverage
        horizon with a bounded error"): a player's best response is the exact game's wherever
        its margin exceeds twice that. Needs the log-distance UE channel.
    horizon_sigmas : float
        Fading standard deviations of margin of ``horizon = "auto"``.
    horizon_error_db : float [dB]
        The bound δ of ``horizon = "bounded"``: the largest total effect of the dropped cells
        on any difference between two of a player's expected payoffs (> 0; ignored otherwise).
    energy_weight : float [dB/kJ]
        The energy term of the payoff (docs/energy.md; 0, the default, is the paper's game):
        each action's payoff less energy_weight times its predicted propulsion energy over the
        stage (:func:`cocogames.models.energy.predicted_energy_j`).
    keep_connected : {"none", "lmst"}
        Connectivity keeping (issue 23, docs/connectivity.md): "none", the paper's game, or
        "lmst": each UAV keeps the links of its local minimum spanning tree (Li, Hou and Sha,
        IEEE INFOCOM 2003) over the UAVs it believes within the keep range, as a constraint on
        its own feasible actions: only the actions that keep the most of those links whatever
        the neighbours do in the stage stay feasible (all of them where some action keeps
        every link), and the game's payoff chooses among them. Each UAV uses only its own
        beliefs. The disk baseline has its own switch, ``[disk] keep_connected``.
    keep_margin_db : float [dB]
        The keep range of ``keep_connected``: a link is kept when the expected RSS at its
        predicted worst-case distance reaches the sensitivity plus this margin (room for the
        error of the beliefs, over the 0 dB of ``[network] physical_margin_db``; 1 dB is 8 %
        of the distance at the default path-loss exponent 3).
    """

    hop_limit: int = 3
    alpha_a: float = 1.0
    alpha_b: float = 0.001
    coverage: str = "fixed"
    solve: str = "distributed"
    settle: str = "braking"
    effort_weight: float = 0.01
    rest_tolerance_db: float = 0.02
    rest_rule: str | None = None
    rest_fraction: float = 0.4
    coverage_norm: str | None = None
    pairwise_norm: str | None = None
    tol: float = 1e-6
    max_sweeps: int = 200
    solver: str = "fast"
    threads: int = 0
    executor: str = "threads"
    horizon: Any = "auto"
    horizon_sigmas: float = 5.0
    horizon_error_db: float = 0.002
    energy_weight: float = 0.0
    keep_connected: str = "none"
    keep_margin_db: float = 1.0

    def __post_init__(self):
        check_fields(self, "game")
        choice(self.keep_connected, KEEP_MODES, "game.keep_connected")
        check(_finite(self.keep_margin_db) and abs(self.keep_margin_db) <= 60,
              "game.keep_margin_db", f"must be a margin in [-60, 60] dB, got "
              f"{self.keep_margin_db!r}")
        h = self.horizon
        if isinstance(h, str):
            choice(h, HORIZON_MODES, "game.horizon")
        else:
            check(_finite(h) and not isinstance(h, bool) and h > 0, "game.horizon",
                  f"must be \"auto\", \"none\", \"bounded\" or a distance > 0 m, got {h!r}")
            object.__setattr__(self, "horizon", float(h))
        check(self.horizon_sigmas >= 0, "game.horizon_sigmas",
              f"must be >= 0 fading standard deviations, got {self.horizon_sigmas}")
        check(_finite(self.horizon_error_db) and self.horizon_error_db > 0,
              "game.horizon_error_db", f"must be a finite bound > 0 dB, got "
              f"{self.horizon_error_db}")
        check(self.hop_limit >= 1, "game.hop_limit", f"must be >= 1, got {self.hop_limit}")
        check(self.alpha_a >= 0, "game.alpha_a", "must be >= 0")
        check(self.alpha_b >= 0, "game.alpha_b", "must be >= 0")
        choice(self.coverage, COVERAGE_MODES, "game.coverage")
        choice(self.solve, SOLVE_MODES, "game.solve")
        choice(self.settle, SETTLE_MODES, "game.settle")
        check(isinstance(self.solver, str) and self.solver.strip() != "", "game.solver",
              "must name a stage solver")
        choice(self.executor, ("threads", "processes"), "game.executor")
        check(self.threads >= 0, "game.threads", f"must be >= 0 (0 = one per core), got "
              f"{self.threads}")
        check(self.effort_weight >= 0, "game.effort_weight", "must be >= 0")
        check(self.energy_weight >= 0, "game.energy_weight", "must be >= 0 dB per kJ")
        check(self.energy_weight == 0 or self.alpha_a > 0, "game.energy_weight",
              "needs alpha_a > 0 (the fast solver adds the energy term to the coverage's "
              "linear part)")
        check(self.rest_tolerance_db >= 0, "game.rest_tolerance_db", "must be >= 0 dB")
        if self.rest_rule is not None:
            choice(self.rest_rule, REST_RULES, "game.rest_rule")
        check(_finite(self.rest_fraction) and 0.0 <= self.rest_fraction < 1.0,
              "game.rest_fraction", f"must be in [0, 1), got {self.rest_fraction}")
        if self.coverage_norm is not None:
            choice(self.coverage_norm, COVERAGE_NORMS, "game.coverage_norm")
        if self.pairwise_norm is not None:
            choice(self.pairwise_norm, PAIRWISE_NORMS, "game.pairwise_norm")
        check(not (self.coverage_norm == "reach" and self.horizon == "bounded"),
              "game.coverage_norm", "\"reach\" does not go with horizon = \"bounded\" (the "
              "bounded horizon's proof bounds the unscaled coverage term); use \"roi\" or "
              "another horizon")
        check(self.tol > 0, "game.tol", "must be > 0")
        check(self.max_sweeps >= 1, "game.max_sweeps", "must be >= 1")

    def rest_rule_args(self) -> tuple[float, str]:
        """``(rest_tolerance, rest_rule)`` for :func:`cocogames.game.solver.best_actions`
        (an unresolved ``rest_rule``, outside a scenario, is "absolute")."""
        if self.rest_rule == "relative":
            return self.rest_fraction, "relative"
        return self.rest_tolerance_db, "absolute"

    def horizon_m(self, channel: ChannelParams | None = None) -> float:
        """The coverage horizon in metres (``inf`` for "none" and for "bounded", whose horizon
        each local game sets, :func:`cocogames.game.horizon.bounded_horizon_m`) of the
        log-distance channel:
        with "auto", the distance d at which ``T0 - L0 - 10 n log10(d / d0) + horizon_sigmas
        sigma_F = S`` for ``channel`` (default the SPEC's), never below d0. The horizon of
        the scenario's UE channel, whichever it is, is
        :func:`cocogames.models.channel.coverage_horizon_m` (this, for the log-distance one)."""
        if self.horizon in ("none", "bounded"):  # "bounded": set per game, not one distance
            return math.inf
        if self.horizon != "auto":
            return float(self.horizon)
        ch = DEFAULT_CHANNEL if channel is None else channel
        margin = (ch.tx_power_dbm - ch.ref_loss_db + self.horizon_sigmas * ch.fading_std_db
                  - ch.sensitivity_dbm)
        return float(ch.ref_distance_m * 10.0 ** (max(margin, 0.0) / (10.0 * ch.exponent)))


@dataclass(frozen=True)
class NetworkParams:
    """The embedded ``analytic`` network, and the 802.11 MAC a state message crosses
    each hop with (:mod:`cocogames.models.mac`, which cites NS-3 3.44's source for every default).

    Attributes
    ----------
    link_hold : float [s]
        How long a link stays in the routing view after it was last heard. The default is
        OLSR's default neighbour hold time (3 x the 2 s HELLO interval): a link survives a few
        unlucky fading draws, as it does in OLSR. 0 gives the instantaneous faded graph.
    hop_latency : float [s]
        Time a state message takes per hop with ``retry_limit = 0``.
    sensing : {"hold", "hello"}
        How links enter the routing view: "hold" (one symmetric fading draw per link per stage,
        kept ``link_hold`` s) or "hello" (OLSR's link sensing, :mod:`cocogames.models.sensing`:
        a HELLO from every UAV each ``hello_interval`` s, every reception a fresh draw, a link
        held while each end heard the other within 3 x ``hello_interval``; ``link_hold`` is then
        unused).
    hello_interval : float [s]
        HELLO period of ``sensing = "hello"`` (the ns3 backend's "fast" profile's).
    retry_limit : int
        Retransmissions of a unicast frame after its first attempt (NS-3's
        ``WifiMac::FrameRetryLimit`` = 7 transmissions, so 6; each attempt a fresh fading draw
        for the data frame and for its ACK; 0: one attempt and ``hop_latency`` per hop, the
        model before retransmission, draw for draw).
    frame_bytes : int [bytes]
        The beacon's data frame (PSDU).
    data_rate_mbps : float [Mbit/s]
        PHY rate of the data frame (an 802.11a OFDM rate).
    control_rate_mbps : float [Mbit/s]
        PHY rate of the ACK (an 802.11a OFDM rate).
    slot_us : float [µs]
        Slot time.
    sifs_us : float [µs]
        SIFS.
    aifsn : int
        DIFS = SIFS + aifsn x slot.
    cw_min : int [slots]
        Lower bound of the contention window.
    cw_max : int [slots]
        Upper bound of the contention window.
    physical_margin_db : float [dB]
        The physical link graph of the connectivity metrics (``physical_connected_fraction``,
        docs/connectivity.md), on every backend: a pair is linked when its expected (unfaded)
        RSS reaches the sensitivity plus this margin. At 0 dB a frame over such a link gets
        through at least half the time (the fading is zero-mean in dB); at m dB with
        probability Phi(m / sigma) or more.
    """

    link_hold: float = 6.0
    hop_latency: float = 0.002
    sensing: str = "hold"
    hello_interval: float = 0.25
    retry_limit: int = 6
    frame_bytes: int = 144
    data_rate_mbps: float = 6.0
    control_rate_mbps: float = 6.0
    slot_us: float = 9.0
    sifs_us: float = 16.0
    aifsn: int = 2
    cw_min: int = 15
    cw_max: int = 1023
    physical_margin_db: float = 0.0

    def __post_init__(self):
        check_fields(self, "network")
        check(self.link_hold >= 0, "network.link_hold", f"must be >= 0 s, got {self.link_hold}")
        check(_finite(self.hop_latency) and self.hop_latency > 0, "network.hop_latency",
              f"must be > 0 s, got {self.hop_latency}")
        choice(self.sensing, SENSING_MODES, "network.sensing")
        check(_finite(self.hello_interval) and self.hello_interval > 0, "network.hello_interval",
              f"must be > 0 s, got {self.hello_interval}")
        for key, low, high in (("retry_limit", 0, 65534), ("frame_bytes", 28, 4095),
                               ("aifsn", 1, 15), ("cw_min", 0, 32767), ("cw_max", 0, 32767)):
            value = getattr(self, key)
            check(_integer(value) and low <= value <= high, f"network.{key}",
                  f"must be an integer in [{low}, {high}], got {value!r}")
        check(self.cw_max >= self.cw_min, "network.cw_max",
              f"must be >= cw_min ({self.cw_min}), got {self.cw_max}")
        for key in ("data_rate_mbps", "control_rate_mbps"):
            check(getattr(self, key) in OFDM_RATES_MBPS, f"network.{key}",
                  f"must be an 802.11a rate ({', '.join(f'{r:g}' for r in OFDM_RATES_MBPS)} "
                  f"Mbit/s), got {getattr(self, key)!r}")
        for key in ("slot_us", "sifs_us"):
            check(_finite(getattr(self, key)) and getattr(self, key) > 0, f"network.{key}",
                  f"must be > 0 us, got {getattr(self, key)!r}")
        check(_finite(self.physical_margin_db) and abs(self.physical_margin_db) <= 60,
              "network.physical_margin_db",
              f"must be a margin in [-60, 60] dB, got {self.physical_margin_db!r}")


@dataclass(frozen=True)
class InformationParams:
    """What the UAVs know of each other.

    Attributes
    ----------
    mode : {"network", "perfect"}
        "network" (each UAV decides from the state messages that reached it over the network:
        beliefs) or "perfect" (every UAV reads every UAV's true state, the ablation).
    period : float or None [s]
        Time between a UAV's state messages (omitted = one stage).
    jitter : bool
        Whether send times are spread uniformly over the period (on the dt grid) or all at its
        start.
    max_age : float or None [s]
        Age after which a belief is forgotten (omitted = 3 stages).
    loss_rate : float
        Probability that a delivered message is dropped anyway, on top of the network's own
        losses (for loss sweeps; 0 = none).
    intentions : bool
        Whether a state message also carries the acceleration its sender executes in the stage
        (and until when), so that receivers predict it along that command instead of at
        constant velocity (false: the paper's plain state messages; docs/consensus.md; on by
        default because the velocity the plain messages carry is the measured cause of the
        games' disagreement).
    negotiation_rounds : int
        Rounds of distributed mean field over the network before each decision (0 = none, the
        paper's local games): in each round every UAV sends its own marginal ``Q_i`` to the
        UAVs within ``game.hop_limit`` hops and solves its game again with the marginals that
        arrived pinned (docs/consensus.md).
    negotiation_round_s : float [s]
        How long a negotiation round lasts: a marginal counts in the next round only if it
        arrived within this time of being sent.
    negotiation_message : {"marginal", "action"}
        What a negotiation message carries: "marginal" (the sender's ``Q_i``, the distributed
        mean field) or "action" (the action its game chose, as a point mass: best-response
        rounds).
    """

    mode: str = "network"
    period: float | None = None
    jitter: bool = True
    max_age: float | None = None
    loss_rate: float = 0.0
    intentions: bool = True
    negotiation_rounds: int = 0
    negotiation_round_s: float = 0.02
    negotiation_message: str = "marginal"

    def __post_init__(self):
        check_fields(self, "information")
        choice(self.mode, INFORMATION_MODES, "information.mode")
        check(self.period is None or (_finite(self.period) and self.period > 0),
              "information.period", f"must be > 0 s, got {self.period}")
        check(self.max_age is None or (_finite(self.max_age) and self.max_age > 0),
              "information.max_age", f"must be > 0 s, got {self.max_age}")
        check(_finite(self.loss_rate) and 0.0 <= self.loss_rate <= 1.0, "information.loss_rate",
              f"must be in [0, 1], got {self.loss_rate}")
        choice(self.negotiation_message, NEGOTIATION_MESSAGES, "information.negotiation_message")
        check(0 <= self.negotiation_rounds <= 20, "information.negotiation_rounds",
              f"must be an integer in 0..20, got {self.negotiation_rounds!r}")
        check(_finite(self.negotiation_round_s) and 0 < self.negotiation_round_s <= 0.25,
              "information.negotiation_round_s",
              f"must be in (0, 0.25] s, got {self.negotiation_round_s!r}")


@dataclass(frozen=True)
class CityParams:
    """The ``city`` preset's layout (issue 24, docs/city.md); the formulas are
    :func:`cocogames.config.scenario.city_geometry`'s.

    Attributes
    ----------
    ues_per_hotspot : float
        Mean UEs per hotspot: ``hotspots = max(3, round(n_ues / ues_per_hotspot))``.
    size_exponent : float
        Hotspot h = 0, 1, ... holds a share of the UEs proportional to
        ``(h + 1) ** -size_exponent`` (Zipf; 0: equal sizes), at least 2 each.
    area_per_ue : float [m²]
        The area of a hotspot's 95 % ellipse per UE it holds (constant density: 2500 m², the
        ``scale`` preset's 50 m x 50 m per UAV).
    fill : float
        The share of the city's square that the hotspots' ellipses cover (it sets the side).
    walk_share : float
        The share of each hotspot's UEs (rounded) that walk to another hotspot
        (``ues.motion = "hotspot_walk"``: straight lines at ``ues.speed`` after ``ues.hold``).
    uavs_per_depot : int
        ``depots = max(2, ceil(n_uavs / uavs_per_depot))``.
    settle_time : float [s]
        Added to the farthest depot-to-hotspot travel time at ``swarm.v_max`` in the duration.
    """

    ues_per_hotspot: float = 32.0
    size_exponent: float = 1.0
    area_per_ue: float = 2500.0
    fill: float = 0.35
    walk_share: float = 0.2
    uavs_per_depot: int = 250
    settle_time: float = 30.0

    def __post_init__(self):
        check_fields(self, "city")
        check(_finite(self.ues_per_hotspot) and self.ues_per_hotspot >= 2,
              "city.ues_per_hotspot", f"must be >= 2 UEs, got {self.ues_per_hotspot}")
        check(_finite(self.size_exponent) and 0 <= self.size_exponent <= 3,
              "city.size_exponent", f"must be in [0, 3], got {self.size_exponent}")
        check(_finite(self.area_per_ue) and self.area_per_ue > 0, "city.area_per_ue",
              f"must be > 0 m², got {self.area_per_ue}")
        check(_finite(self.fill) and 0 < self.fill <= 0.6, "city.fill",
              f"must be in (0, 0.6] (hotspots must fit in the square), got {self.fill}")
        check(_finite(self.walk_share) and 0 <= self.walk_share <= 1, "city.walk_share",
              f"must be in [0, 1], got {self.walk_share}")
        check(_integer(self.uavs_per_depot) and self.uavs_per_depot >= 1,
              "city.uavs_per_depot", f"must be a whole number >= 1, got {self.uavs_per_depot!r}")
        check(_finite(self.settle_time) and self.settle_time >= 0, "city.settle_time",
              f"must be >= 0 s, got {self.settle_time}")


@dataclass(frozen=True)
class DiskParams:
    """The disk-model baseline.

    Attributes
    ----------
    radius : float [m]
        Radius of a neighbourhood.
    keep_connected : {"none", "lmst"}
        The disk baseline's connectivity keeping, as ``[game] keep_connected`` (with the
        game's ``keep_margin_db``); "none", the default, is the baseline as the paper has it.
    """

    radius: float = 60.0
    keep_connected: str = "none"

    def __post_init__(self):
        check_fields(self, "disk")
        check(self.radius > 0, "disk.radius", f"must be > 0 m, got {self.radius}")
        choice(self.keep_connected, KEEP_MODES, "disk.keep_connected")


@dataclass(frozen=True)
class AdaptiveParams:
    """The ``adaptive`` and ``lloyd`` baselines (Schwager, Rus, Slotine, IJRR 2009; SPEC §8).

    Both are single integrators, speed-limited by ``swarm.v_max``: ``u_i = K (C_hat_i - p_i)``
    toward the centroid of robot i's Voronoi cell on the ROI grid. ``lloyd`` uses the true
    density and only reads ``gain``. Units follow from a dimensionless density (a Gaussian with
    peak 1) and positions in metres; see ``docs/baselines.md``.

    Attributes
    ----------
    gain : float [1/s]
        ``K``, control gain; with the 1 s stage, ``gain = 1`` is one Lloyd step per stage, and
        the held command is stable for ``gain * stage_period < 2``.
    adapt_gain : float [1/m⁴]
        ``Gamma``, adaptation gain (scalar times identity).
    gamma : float [m⁴/s²]
        Weight of the data term ``gamma (Lambda_i a_i - lambda_i)``.
    zeta : float [m³/s]
        Weight of the consensus term ``zeta sum_j l_ij (a_i - a_j)`` (per metre of shared
        Voronoi edge).
    a_min : float
        Lower bound of every parameter, the projection's floor (> 0).
    a_init : float
        Initial value of every parameter (>= a_min).
    basis_per_axis : int
        Gaussian basis functions per axis over the ROI ellipse's bounding rectangle in its
        principal frame (m = basis_per_axis²).
    basis_width : float
        Standard deviation of a basis function, as a multiple of the centre spacing.
    data_weight : float
        ``w``, the data-collection weight while data are collected.
    data_window : float or None [s]
        Time after which ``w(t) = 0``; omitted: data are collected for the whole run.
    consensus : bool
        Whether the consensus term between Voronoi neighbours is on.
    """

    gain: float = 1.0
    adapt_gain: float = 1.0e-7
    gamma: float = 1.0e7
    zeta: float = 1.0e6
    a_min: float = 0.01
    a_init: float = 0.01
    basis_per_axis: int = 5
    basis_width: float = 0.75
    data_weight: float = 1.0
    data_window: float | None = None
    consensus: bool = True

    def __post_init__(self):
        check_fields(self, "adaptive")
        check(self.gain > 0, "adaptive.gain", f"must be > 0 1/s, got {self.gain}")
        check(self.adapt_gain > 0, "adaptive.adapt_gain", f"must be > 0 1/m⁴, got {self.adapt_gain}")
        check(self.gamma >= 0, "adaptive.gamma", f"must be >= 0 m⁴/s², got {self.gamma}")
        check(self.zeta >= 0, "adaptive.zeta", f"must be >= 0 m³/s, got {self.zeta}")
        check(self.a_min > 0, "adaptive.a_min", f"must be > 0, got {self.a_min}")
        check(self.a_init >= self.a_min, "adaptive.a_init",
              f"must be >= a_min ({self.a_min}), got {self.a_init}")
        check(isinstance(self.basis_per_axis, int) and self.basis_per_axis >= 1,
              "adaptive.basis_per_axis", f"must be a whole number >= 1, got {self.basis_per_axis}")
        check(self.basis_width > 0, "adaptive.basis_width", f"must be > 0, got {self.basis_width}")
        check(self.data_weight >= 0, "adaptive.data_weight", f"must be >= 0, got {self.data_weight}")
        check(self.data_window is None or self.data_window >= 0, "adaptive.data_window",
              f"must be >= 0 s (or omitted), got {self.data_window}")
        check(isinstance(self.consensus, bool), "adaptive.consensus",
              f"must be true or false, got {self.consensus!r}")


@dataclass(frozen=True)
class Ns3Params:
    """The NS-3 backend's OLSR timers (used only when ``backend = "ns3"``).

    See docs/ns3.md for the measurements behind the default profile.

    Attributes
    ----------
    profile : {"paper", "fast"}
        A named timer set of :data:`NS3_PROFILES`: "paper" (NS-3's and RFC 3626's defaults,
        HELLO 2 s / TC 5 s, as the paper's authors ran OLSR through their ROS-NS-3 bridge; 20 s
        warm-up) or "fast" (HELLO 0.25 s / TC 0.5 s; 3 s warm-up).
    hello_interval : float or None [s]
        OLSR HELLO period (omitted = the profile's; given, it overrides it). NS-3 holds a
        neighbour for 3 x hello_interval after the last HELLO.
    tc_interval : float or None [s]
        OLSR TC period (omitted = the profile's). NS-3 holds a topology entry for 3 x
        tc_interval.
    warmup : float or None [s]
        Time OLSR runs at the first stage's positions before the first table is read (omitted
        = the profile's; OLSR converges from cold in about 1.5 s with the fast timers and ~15 s
        with the paper's).
    motion : {"glide", "hold"}
        How the UAVs move inside a stage in NS-3: "glide" (straight line from the previous
        stage's position, arriving at the read) or "hold" (jump, then stand still for the
        stage).
    """

    profile: str = "fast"
    hello_interval: float | None = None
    tc_interval: float | None = None
    warmup: float | None = None
    motion: str = "glide"

    def timers(self) -> dict:
        """The resolved ``hello_interval``, ``tc_interval`` and ``warmup`` (s): the profile's,
        overridden by whichever of them is given."""
        out = dict(NS3_PROFILES[self.profile])
        for key in out:
            if getattr(self, key) is not None:
                out[key] = float(getattr(self, key))
        return out

    def __post_init__(self):
        check_fields(self, "ns3")
        choice(self.profile, tuple(NS3_PROFILES), "ns3.profile")
        for key in ("hello_interval", "tc_interval"):
            value = getattr(self, key)
            check(value is None or (_finite(value) and value > 0), f"ns3.{key}",
                  f"must be > 0 s, got {value}")
        check(self.warmup is None or (_finite(self.warmup) and self.warmup >= 0), "ns3.warmup",
              f"must be >= 0 s, got {self.warmup}")
        choice(self.motion, NS3_MOTIONS, "ns3.motion")


@dataclass(frozen=True)
class SummaryParams:
    """How a run's summary judges where the swarm ended (``summary.json``'s ``at_rest`` and
    ``settled``; :func:`cocogames.sim.metrics.at_rest` and :func:`~cocogames.sim.metrics.settled`
    are the one definition every table uses).

    Attributes
    ----------
    rest_speed : float [m/s]
        The swarm is *at rest* when the mean UAV speed over the run's last 5 s
        (``mean_speed_last_5s``) is below this (a tenth of ``swarm.v_max``: the chattering of
        the paper's plain game runs at 2-4 m/s).
    settled_gain_db : float [dB]
        The swarm has *settled* when it is at rest and its RSS gain (final minus initial
        average UE RSS, ``rss_gain_db``) is at least this: at rest somewhere better than where
        it started, not stuck at the start.
    """

    rest_speed: float = 0.5
    settled_gain_db: float = 4.0

    def __post_init__(self):
        check_fields(self, "summary")
        check(_finite(self.rest_speed) and self.rest_speed > 0, "summary.rest_speed",
              f"must be > 0 m/s, got {self.rest_speed}")
        check(_finite(self.settled_gain_db), "summary.settled_gain_db",
              f"must be a finite number of dB, got {self.settled_gain_db}")


# --- energy (issue 27): the airframe of the rotary-wing propulsion model -----------------------
@dataclass(frozen=True)
class AirframeParams:
    """The rotary-wing airframe of the propulsion-power model (:mod:`cocogames.models.energy`).

    The defaults are the parameter table of Y. Zeng, J. Xu and R. Zhang, "Energy
    Minimization for Wireless Communication With Rotary-Wing UAV", IEEE Trans. Wireless
    Commun. 18(4), 2019 (Table I). The paper's derived constants follow from them:
    ``P0 = delta/8 rho s A Omega³ R³`` = 79.86 W, ``Pi = (1 + k) W^(3/2) / sqrt(2 rho A)``
    = 88.63 W, ``U_tip = Omega R`` = 120 m/s, ``v0 = sqrt(W / (2 rho A))`` = 4.03 m/s.

    Attributes
    ----------
    weight_n : float [N]
        W, the aircraft weight (20); the mass is W / g.
    air_density : float [kg/m³]
        rho (1.225).
    rotor_solidity : float
        s (0.05).
    rotor_disc_area : float [m²]
        A (0.503).
    blade_angular_velocity : float [rad/s]
        Omega (300).
    rotor_radius : float [m]
        R (0.4).
    profile_drag_coefficient : float
        delta (0.012).
    induced_power_correction : float
        k (0.1).
    fuselage_drag_ratio : float
        d0 (0.6).
    gravity : float [m/s²]
        g (9.80665).
    """

    weight_n: float = 20.0
    air_density: float = 1.225
    rotor_solidity: float = 0.05
    rotor_disc_area: float = 0.503
    blade_angular_velocity: float = 300.0
    rotor_radius: float = 0.4
    profile_drag_coefficient: float = 0.012
    induced_power_correction: float = 0.1
    fuselage_drag_ratio: float = 0.6
    gravity: float = 9.80665

    def __post_init__(self):
        check_fields(self, "airframe")
        for key in ("weight_n", "air_density", "rotor_solidity", "rotor_disc_area",
                    "blade_angular_velocity", "rotor_radius", "gravity"):
            value = getattr(self, key)
            check(value > 0, f"airframe.{key}", f"must be > 0, got {value}")
        for key in ("profile_drag_coefficient", "induced_power_correction",
                    "fuselage_drag_ratio"):
            value = getattr(self, key)
            check(value >= 0, f"airframe.{key}", f"must be >= 0, got {value}")
