"""Scenarios: every parameter of a run in one frozen, validated object (SPEC §1, §7).

A :class:`Scenario` is built in code (``Scenario(preset="moving", swarm=SwarmParams(n_uavs=8))``)
or from a TOML file (:func:`load_scenario`); both go through the same checks. Files name their
sections ``[scenario]``, ``[swarm]``, ``[ues]``, ``[game]``, ``[channel]``, ``[roi]``, ...

A preset (:class:`Preset`) is a named set of defaults: the duration, the UEs' motion model and,
for ``scale``, a UE population, ROI and start grid that grow with the swarm. Every field a
preset decides is ``None`` until the scenario is built, and then resolved, so
``Scenario(preset="scale", swarm=SwarmParams(n_uavs=1000))`` is the scaled scenario and a
field set explicitly always wins.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from .schema import ConfigError, check, check_fields, from_dict, suggest, to_dict
from .sections import (
    AdaptiveParams,
    AirframeParams,
    ChannelParams,
    CityParams,
    DiskParams,
    GameParams,
    InformationParams,
    NetworkParams,
    Ns3Params,
    RoiParams,
    SummaryParams,
    SwarmParams,
    UeParams,
    choice,
)

__all__ = ["Preset", "PRESETS", "PRESET_FIELDS", "SCALE_SPACING", "Scenario", "load_scenario",
           "read_scenario_file", "merge_tables", "scale_scenario", "scenario_to_toml", "CityGeometry",
           "city_geometry"]

#: the ``scale`` preset's UAV start-grid pitch (m), also the side of the ROI area per UAV
SCALE_SPACING = 50.0
_CHI2_95 = 5.991464547107979  # chi2 with 2 dof at 0.95, the default ROI level


@dataclass(frozen=True)
class Preset:
    """A named scenario kind: the defaults it gives the fields it decides.

    duration: simulated time (s); ue_motion: a :data:`~cocogames.config.sections.UE_MOTIONS`
    model; spacing: the UAVs' start-grid pitch (m); grows: whether the UEs (count and spread)
    grow with the number of UAVs at constant density (``scale``); rest_rule,
    coverage_norm, pairwise_norm: the ``game`` keys it gives (issue 24: the paper's
    ``"absolute"``, ``"roi"``, ``"sum"`` but ``"reach"`` for ``city`` and ``"relative"``,
    ``"reach"``, ``"mean"`` for ``scale``, docs/city.md). A
    ``duration`` of None is computed from the swarm (``city``: :func:`city_geometry`).
    """

    name: str
    duration: float | None
    ue_motion: str = "static"
    spacing: float = 2.0
    grows: bool = False
    rest_rule: str = "absolute"
    coverage_norm: str = "roi"
    pairwise_norm: str = "sum"

    def ue_defaults(self, n_uavs: int) -> tuple[int, tuple[float, float]]:
        """``(n_ues, spread)`` for a swarm of ``n_uavs``.

        ``scale``: ``n_ues = n_uavs`` and spread ``(2, 1) * spacing * sqrt(n / (2 pi chi2))``
        m, so that the ROI's 95 % ellipse (area ``pi chi2 sigma_x sigma_y``) holds about
        ``spacing²`` per UAV: 25 cells of 10 m per UAV (8 UAVs: ~200 cells; 1000: ~25,000).
        Otherwise 5 UEs spread (60, 30) m.
        """
        if self.name == "city":  # one UE per UAV; their spread is the layout's (world.city)
            return int(n_uavs), (0.0, 0.0)
        if not self.grows:
            return 5, (60.0, 30.0)
        sy = self.spacing * math.sqrt(n_uavs / (2.0 * math.pi * _CHI2_95))
        return int(n_uavs), (2.0 * sy, sy)


#: the presets by name. ``scale``: stationary UEs, one per UAV, a ROI and a 50 m start grid
#: (just inside the 51.5 m expected link range) that grow with n, 20 s. At 50 m each UAV hears
#: its grid neighbours about half the time, the network is mostly one component, and a 3-hop
#: neighbourhood holds ~20 UAVs whatever n is, so the work per local game stays bounded.
PRESETS = {
    "stationary": Preset("stationary", 40.0),
    "moving": Preset("moving", 80.0, ue_motion="goal_walk"),
    "scale": Preset("scale", 20.0, spacing=SCALE_SPACING, grows=True, rest_rule="relative",
                    coverage_norm="reach", pairwise_norm="mean"),
    "city": Preset("city", None, ue_motion="hotspot_walk", spacing=SCALE_SPACING, grows=True,
                   coverage_norm="reach"),
}

#: the fields a preset decides (``section.field``); :meth:`Scenario.with_preset` clears them
PRESET_FIELDS = ("duration", "swarm.spacing", "ues.n_ues", "ues.spread", "ues.motion",
                 "game.rest_rule", "game.coverage_norm", "game.pairwise_norm")


@dataclass(frozen=True)
class Scenario:
    """Everything that defines one run: the top-level keys of a scenario file and its
    sections (``[swarm]``, ``[ues]``, ``[game]``, ...; each a dataclass of
    :mod:`cocogames.config.sections`).

    Plug-in names are checked when the plug-in is built (:mod:`cocogames.config.plugins`).

    Attributes
    ----------
    preset : {"stationary", "moving", "scale"}
        A name of :data:`PRESETS` (see :class:`Preset`).
    duration : float or None [s]
        Simulated time (omitted = the preset's 40/80/20 s).
    seed : int
        The one seed every random stream derives from.
    stage_period : float [s]
        tau: the game is solved every tau s.
    dt : float [s]
        Integration step.
    controller : str
        Which controller flies the UAVs: a name of the controller registry or
        ``package.module:Class``.
    backend : str
        The network model: a name of the backend registry ("analytic", embedded; "ns3",
        packet-level, needs the ns3 extra) or ``package.module:Class``; the ``network`` and
        ``ns3`` sections hold their options.
    """

    preset: str = "stationary"
    duration: float | None = None
    seed: int = 0
    stage_period: float = 1.0
    dt: float = 0.1
    controller: str = "coco"
    backend: str = "analytic"
    swarm: SwarmParams = field(default_factory=SwarmParams)
    ues: UeParams = field(default_factory=UeParams)
    game: GameParams = field(default_factory=GameParams)
    channel: ChannelParams = field(default_factory=ChannelParams)
    roi: RoiParams = field(default_factory=RoiParams)
    network: NetworkParams = field(default_factory=NetworkParams)
    information: InformationParams = field(default_factory=InformationParams)
    disk: DiskParams = field(default_factory=DiskParams)
    city: CityParams = field(default_factory=CityParams)
    adaptive: AdaptiveParams = field(default_factory=AdaptiveParams)
    ns3: Ns3Params = field(default_factory=Ns3Params)
    summary: SummaryParams = field(default_factory=SummaryParams)
    airframe: AirframeParams = field(default_factory=AirframeParams)

    def __post_init__(self):
        check_fields(self, "scenario")
        choice(self.preset, tuple(PRESETS), "scenario.preset")
        preset = PRESETS[self.preset]
        if self.swarm.spacing is None:
            object.__setattr__(self, "swarm", dataclasses.replace(self.swarm,
                                                                  spacing=preset.spacing))
        if self.duration is None and preset.duration is None:  # city: the travel formula
            object.__setattr__(self, "duration", city_geometry(self).duration)
        if self.duration is None:
            object.__setattr__(self, "duration", preset.duration)
        check(isinstance(self.duration, (int, float)) and math.isfinite(self.duration)
              and self.duration > 0, "scenario.duration",
              f"must be a positive number of seconds, got {self.duration}")
        check(isinstance(self.seed, int) and self.seed >= 0, "scenario.seed",
              f"must be a whole number >= 0, got {self.seed}")
        check(self.stage_period > 0, "scenario.stage_period", "must be > 0 s")
        check(0 < self.dt <= self.stage_period, "scenario.dt",
              f"must be in (0, stage_period = {self.stage_period:g} s], got {self.dt:g}")
        _check_dt_divides_stage(self.dt, self.stage_period)
        for key in ("controller", "backend"):
            value = getattr(self, key)
            check(isinstance(value, str) and value.strip() != "", f"scenario.{key}",
                  f"must name a {key}, got {value!r}")
        info = self.information
        if info.period is None or info.max_age is None:
            object.__setattr__(self, "information", dataclasses.replace(
                info, period=self.stage_period if info.period is None else info.period,
                max_age=3.0 * self.stage_period if info.max_age is None else info.max_age))
        decided = {k: getattr(preset, k) for k in ("rest_rule", "coverage_norm", "pairwise_norm")
                   if getattr(self.game, k) is None}
        if "coverage_norm" in decided and self.game.horizon == "bounded":
            decided["coverage_norm"] = "roi"  # "bounded" horizons keep the unscaled term
        if decided:
            object.__setattr__(self, "game", dataclasses.replace(self.game, **decided))
        n_ues, spread = preset.ue_defaults(self.swarm.n_uavs)
        ues = {k: v for k, v in (("n_ues", n_ues), ("spread", spread),
                                 ("motion", preset.ue_motion))
               if getattr(self.ues, k) is None}
        if ues:
            object.__setattr__(self, "ues", dataclasses.replace(self.ues, **ues))
        _check_roi_not_singular(self)
        check(self.game.horizon != "bounded" or self.channel.ue_model == "log_distance",
              "game.horizon", "\"bounded\" needs channel.ue_model = \"log_distance\" (its "
              f"bound is the log-distance RSS's), got {self.channel.ue_model!r}")
        check(self.game.horizon != "bounded" or not self.swarm.altitude_decisions,
              "game.horizon", "\"bounded\" needs a fixed altitude (its bound is proved for "
              "candidates at one height; [swarm] accel_z_max = 0)")
        check(self.preset != "city" or self.ues.n_ues >= 2, "ues.n_ues",
              f"the city preset needs at least 2 UEs (a hotspot of 2), got {self.ues.n_ues}")
        check(self.ues.motion != "hotspot_walk" or self.preset == "city", "ues.motion",
              "\"hotspot_walk\" needs the city preset's hotspots (scenario.preset = \"city\")")

    @property
    def n_stages(self) -> int:
        """Number of decisions: one at t = 0, tau, ..., duration (the last is not executed)."""
        return int(math.floor(self.duration / self.stage_period + 1e-9)) + 1

    def replace(self, **changes) -> Scenario:
        """A copy with top-level fields or ``section__field`` entries changed."""
        top, nested = {}, {}
        for key, value in changes.items():
            if "__" in key:
                sec, name = key.split("__", 1)
                nested.setdefault(sec, {})[name] = value
            else:
                top[key] = value
        for sec, values in nested.items():
            top[sec] = dataclasses.replace(getattr(self, sec), **values)
        return dataclasses.replace(self, **top)

    def with_preset(self, preset: str) -> Scenario:
        """The same scenario under another preset: the fields the preset decides
        (:data:`PRESET_FIELDS`) take the new preset's values, everything else is kept."""
        cleared = {key.replace(".", "__"): None for key in PRESET_FIELDS}
        return self.replace(preset=preset, **cleared)

    @classmethod
    def from_dict(cls, data: dict, source: str | None = None) -> Scenario:
        """Build from the file layout: a ``[scenario]`` table plus one table per section."""
        where = f" in {source}" if source else ""
        sections = {f.name for f in dataclasses.fields(cls)
                    if f.default_factory is not dataclasses.MISSING}
        top = {f.name for f in dataclasses.fields(cls)} - sections
        flat = {}
        for key, value in data.items():
            if key == "scenario":
                if not isinstance(value, dict):
                    raise ConfigError(f"[scenario] must be a table{where}")
                flat.update(value)
            elif key in sections:
                if not isinstance(value, dict):
                    raise ConfigError(f"{key} must be a table ([{key}] followed by its keys), "
                                      f"got {value!r}{where}")
                flat[key] = value
            elif key in top:
                raise ConfigError(f"{key!r} at the top level{where}: put it under [scenario] "
                                  f"([scenario] then {key} = ...)")
            else:
                raise ConfigError(f"unknown section or key {key!r}{where}"
                                  f"{suggest(key, sections | {'scenario'})}")
        return from_dict(cls, flat, "", source, root="scenario")

    def to_dict(self) -> dict:
        """The file layout of :meth:`from_dict` (``duration`` resolved)."""
        d = to_dict(self)
        top = {k: d.pop(k) for k in list(d) if not isinstance(d[k], dict)}
        return {"scenario": top, **d}


def _check_dt_divides_stage(dt: float, stage_period: float) -> None:
    """Refuse an integration step that does not cut a stage into whole steps: the UAVs and the
    UEs integrate ``stage_period / dt`` steps per stage, and a remainder would be lost (or
    added) every stage."""
    ratio = stage_period / dt
    steps = round(ratio)
    if steps >= 1 and abs(ratio - steps) <= 1e-9 * max(1.0, ratio):
        return
    lo, hi = math.floor(ratio), math.ceil(ratio)
    near = ", ".join(f"{stage_period / k:.6g}" for k in sorted({hi, lo}) if k >= 1)
    raise ConfigError(f"scenario.dt: must divide the stage ({stage_period:g} s) into whole "
                      f"steps, got {dt:g} s ({ratio:.4g} steps); the nearest that do: {near}")


@dataclass(frozen=True)
class CityGeometry:
    """The ``city`` preset's sizes, arithmetic on the scenario (docs/city.md).

    hotspots, depots: counts; team_sizes: UEs per hotspot (largest first); side: the city
    square's side L (m), centred on the origin; depot_radius: m, the depots' distance from
    the centre; depot_sizes: UAVs per depot; block_half_diagonal: m, half the diagonal of the
    largest depot's start grid; duration: s.
    """

    hotspots: int
    team_sizes: tuple
    side: float
    depots: int
    depot_sizes: tuple
    depot_radius: float
    block_half_diagonal: float
    duration: float


def city_geometry(sc: Scenario) -> CityGeometry:
    """The sizes of the ``city`` layout of ``sc`` (the random part, hotspot centres and UEs,
    is :mod:`cocogames.world.city`'s).

    - ``n_ues`` UEs (default one per UAV) in ``H = max(3, round(n_ues / ues_per_hotspot))``
      hotspots (at most ``n_ues // 2``); hotspot h holds a share ``(h + 1) **
      -size_exponent`` (normalised) of them, by largest remainders with at least 2 each.
    - The hotspots' 95 % ellipses cover ``area_per_ue`` m² per UE, and ``fill`` of a square
      of side ``L = sqrt(n_ues * area_per_ue / fill)`` centred on the origin: constant
      density, so L grows as sqrt(n).
    - ``D = max(2, ceil(n_uavs / uavs_per_depot))`` depots on the circle of radius
      ``L / sqrt(2) + b + spacing`` around the centre (outside the square, so outside every
      hotspot), at the angles ``2 pi (k + 1/2) / D``; each holds ``n_uavs / D`` UAVs (the
      first ``n_uavs % D`` one more) at rest on a square grid of pitch ``swarm.spacing``;
      ``b`` is half the diagonal of the largest depot's grid.
    - ``duration = ceil((depot_radius + L / sqrt(2) + b) / v_max + settle_time)`` whole
      stages: the farthest UAV of the farthest depot reaches the farthest point of the
      square (beyond every hotspot) at ``v_max`` (the per-axis limit, a lower bound on the
      speed along any line), then ``settle_time`` to settle.
    """
    c, n = sc.city, int(sc.swarm.n_uavs)
    m = int(sc.ues.n_ues) if sc.ues.n_ues is not None else n
    hotspots = max(3, int(round(m / c.ues_per_hotspot)))
    hotspots = max(1, min(hotspots, m // 2))
    raw = [(h + 1.0) ** -c.size_exponent for h in range(hotspots)]
    total = sum(raw)
    extra = m - 2 * hotspots  # at least 2 each, the rest by share
    ideal = [extra * r / total for r in raw]
    sizes = [int(math.floor(x)) for x in ideal]
    order = sorted(range(hotspots), key=lambda h: (-(ideal[h] - sizes[h]), h))
    for h in order[:extra - sum(sizes)]:
        sizes[h] += 1
    sizes = tuple(2 + s for s in sizes)
    side = math.sqrt(m * c.area_per_ue / c.fill)
    depots = max(2, math.ceil(n / c.uavs_per_depot))
    depots = min(depots, n)
    depot_sizes = tuple(n // depots + (1 if k < n % depots else 0) for k in range(depots))
    grid = math.ceil(math.sqrt(depot_sizes[0]))
    b = (grid - 1) * sc.swarm.spacing / math.sqrt(2.0)
    radius = side / math.sqrt(2.0) + b + sc.swarm.spacing
    travel = (radius + side / math.sqrt(2.0) + b) / sc.swarm.v_max + c.settle_time
    stages = math.ceil(travel / sc.stage_period - 1e-9)
    return CityGeometry(hotspots, sizes, side, depots, depot_sizes, radius, b,
                        stages * sc.stage_period)


def _check_roi_not_singular(sc: Scenario) -> None:
    """With ``roi.sigma_min = 0`` the ROI's covariance is the UEs' own: refuse the cases where
    it is singular from the start (one UE, or no spread on an axis) or becomes so (UEs walking
    onto one goal point)."""
    if sc.roi.sigma_min > 0:
        return
    u = sc.ues
    why = None
    if sc.preset == "city":
        why = "the city preset (its hotspots may hold 2 UEs)"
    elif u.n_ues < 2:
        why = f"ues.n_ues = {u.n_ues}"
    elif min(u.spread) == 0:
        why = f"ues.spread = {list(u.spread)}"
    elif u.motion == "goal_walk" and u.goal_spread == 0:
        why = "ues.goal_spread = 0 with goal_walk"
    if why:
        raise ConfigError(f"roi.sigma_min: 0 with {why} makes the ROI's covariance singular "
                          f"(the UEs stand on a point or a line); give roi.sigma_min > 0")


def scale_scenario(n_uavs: int, **changes) -> Scenario:
    """``Scenario(preset="scale")`` for ``n_uavs`` UAVs (see :class:`Preset`); ``changes`` go to
    :meth:`Scenario.replace` (e.g. ``seed=3``)."""
    base = Scenario(preset="scale", swarm=SwarmParams(n_uavs=int(n_uavs)))
    return base.replace(**changes) if changes else base


def read_scenario_file(path) -> dict:
    """The tables of a scenario TOML file as they are written (nothing resolved); errors name
    the file: unreadable, not UTF-8, not TOML."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ConfigError(f"cannot read scenario file {path}: {exc.strerror}") from None
    if raw[:2] in (b"\xff\xfe", b"\xfe\xff"):
        raise ConfigError(f"{path} is UTF-16 text; save it as UTF-8 (TOML files are UTF-8)")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path} is not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset "
                          f"{exc.start}); save it as UTF-8 (TOML files are UTF-8)") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path} is not valid TOML: {exc}") from None


def merge_tables(data: dict, overrides: dict) -> dict:
    """``data`` (file layout) with ``overrides`` (same layout) laid over it, table by table."""
    out = {k: dict(v) if isinstance(v, dict) else v for k, v in data.items()}
    for key, value in overrides.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key].update(value)
        else:
            out[key] = dict(value) if isinstance(value, dict) else value
    return out


def load_scenario(path, overrides: dict | None = None) -> Scenario:
    """Read a scenario TOML file; errors name the file and the offending key.

    ``overrides`` (the file layout: ``{"scenario": {"preset": "moving"}, "swarm": {...}}``)
    are laid over the file's tables before anything is resolved, so the precedence is:
    ``overrides`` > the file > the preset's defaults. A preset named in ``overrides`` fills
    only the fields neither the file nor ``overrides`` sets.
    """
    data = read_scenario_file(path)
    if overrides:
        data = merge_tables(data, overrides)
    return Scenario.from_dict(data, source=str(path))


def scenario_to_toml(scenario: Scenario) -> str:
    """The fully resolved scenario as TOML; ``load_scenario`` reads it back to an equal object."""
    import tomli_w
    header = ("# cocogames scenario, fully resolved. Repeat the run with: coco run <this file>\n"
              "# Units: metres, seconds, m/s, m/s², dBm, dB.\n")
    return header + tomli_w.dumps(scenario.to_dict())


