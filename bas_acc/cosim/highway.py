"""A :class:`~bas_acc.cosim.world.World` with highway-env traffic around a SUMO follower.

highway-env (default ``highway-v0``) simulates the traffic; SUMO holds the
follower ("ego") and one mirrored vehicle, the lead, on a straight road of the
same lanes (``sumo_configs/highway_env/``: 10 km, 4-m lanes). The two run in
lockstep at an integer ratio: SUMO and the controller at ``1/dt`` (100 Hz),
highway-env at its ``simulation_frequency`` (default 10 Hz, so 10 SUMO steps
per highway-env step).

At each highway-env step, at time ``t_k``:

1. highway-env's ego has just been slaved to SUMO's follower (position, speed,
   heading 0, its lane kept; its own controller is replaced by a vehicle whose
   ``act`` does nothing), so the traffic reacts to the follower as it really drives;
2. the lead is the vehicle in front of highway-env's ego in its lane (the rule of
   ``road.neighbour_vehicles``, minus vehicles still alongside ego: rear bumper
   not yet ahead of ego's front bumper);
3. highway-env's road acts and steps to ``t_k + 1/f``.

Between ``t_k`` and ``t_k + 1/f`` the mirrored lead in SUMO follows the lead's
highway-env trajectory interpolated linearly in position and speed. Linear in
position is *exact*: highway-env integrates with explicit Euler
(``position += speed·dt`` with the speed at ``t_k``), so its vehicles move at
constant velocity over a step. Each control step the lead is placed in SUMO
(``moveTo`` + ``setSpeed``, speed mode 0) so that after SUMO's step it is where
highway-env has it; SUMO's own gap is then the gap that counts, and collisions
are SUMO's. When the lead changes (cut-in, lead changes lane, lead gone) the old
SUMO vehicle is removed and the new one added with id ``hw_<index>`` (its index
in ``road.vehicles`` at reset), so SUMO's leader id changes and
:class:`~bas_acc.cosim.sumo.SumoWorld` emits ``lead_changed`` with the old and
new gap; this world adds ``reason`` (``cut_in``, ``lead_left``, ``lead_appeared``).
Crashes inside highway-env (not mirrored into SUMO) become ``warning`` events.

Coordinates: SUMO's road starts where highway-env's lanes start (x = 0), so
``ego_x`` is highway-env's ego centre + half its length (SUMO positions are front
bumpers). Lane ids are mirrored: SUMO lane = ``lanes_count - 1 - highway-env lane``
(highway-env's lane 0 is the leftmost, SUMO's the rightmost).

Its one run option is ``highway``, a table (``[highway]`` in a run TOML) read by
:meth:`HighwayConfig.from_mapping`. highway_env and gymnasium are imported when
the options are checked or the world is built, not by ``import bas_acc.cosim``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import shutil
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

from bas_acc.cosim.scenarios import scenario_dir
from bas_acc.cosim.sumo import MODEL_VTYPES, EgoModel, SumoWorld
from bas_acc.cosim.world import BaseWorld, TrafficSnapshot, WorldEvent, WorldSnapshot
from bas_acc.errors import ConfigError, WorldError, check_positive
from bas_acc.plugins import Option
from bas_acc.vehicle import FollowerState

if TYPE_CHECKING:
    from bas_acc.config import RunConfig

__all__ = [
    "HIGHWAY_SUMO_ROOT",
    "MAX_LANES",
    "HighwayConfig",
    "HighwayWorld",
]

#: Folder of the SUMO networks and template routes of the highway world.
HIGHWAY_SUMO_ROOT = scenario_dir("highway_env")
#: Lane counts with a shipped network ``lanes_<n>.net.xml``.
MAX_LANES = 6
_ROAD_LENGTH = 10_000.0  # [m] highway-env's straight_road_network default, and the SUMO edge
_LANE_WIDTH = 4.0  # [m] highway-env's StraightLane.DEFAULT_WIDTH
_OWN_KEYS = ("env", "simulation_frequency", "initial_time_headway", "fast_neighbours")
_REFUSED_KEYS = {
    "policy_frequency": "the world steps highway-env's road at simulation_frequency itself",
    "controlled_vehicles": "the world slaves exactly one highway-env ego to the SUMO follower",
}


# Bounds on env options whose size is the run's cost (25 vehicles already run at ~1.4x real
# time when stepped at 100 Hz): past these, a typo, not an experiment.
_MAX_ENV_OPTION = {"vehicles_count": 1000, "controlled_vehicles": 100}


@functools.lru_cache(maxsize=16)
def env_defaults(env: str) -> dict[str, Any]:
    """The ``default_config()`` of the highway-env id ``env`` (ConfigError if unknown)."""
    import gymnasium as gym
    import highway_env  # noqa: F401 - registers the highway-env ids

    try:
        spec = gym.spec(env)
    except gym.error.Error:
        ids = sorted(k for k in gym.registry if "-v" in k and "highway" in str(
            gym.registry[k].entry_point))  # fmt: skip
        raise ConfigError(
            f"unknown highway env {env!r}; highway-env ids: {', '.join(ids)}"
        ) from None
    cls = gym.envs.registration.load_env_creator(spec.entry_point)
    return dict(cls.default_config()) if hasattr(cls, "default_config") else {}


def _check_env_option(key: str, value: Any, default: Any) -> None:
    """An env option must be of its default's kind (and >= 0 where the default is)."""

    def bad(what: str) -> ConfigError:
        return ConfigError(f"highway {key} must be {what}, got {key}={value!r}")

    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise bad("true or false")
    elif isinstance(default, (int, float)):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise bad("a number")
        if isinstance(default, int) and not isinstance(value, int):
            raise bad("an integer")
        if not math.isfinite(value):
            raise bad("a finite number")
        if default >= 0 and value < 0:
            raise bad("a number >= 0")
        if key in _MAX_ENV_OPTION and value > _MAX_ENV_OPTION[key]:
            raise bad(f"at most {_MAX_ENV_OPTION[key]}")
    elif isinstance(default, str) and not isinstance(value, str):
        raise bad("a string")
    elif isinstance(default, (list, tuple)) and not isinstance(value, (list, tuple)):
        raise bad("a list")


@dataclass(frozen=True)
class HighwayConfig:
    """What the highway world runs: env id, its frequency, its config.

    ``env_config`` is passed to ``gymnasium.make(env, config=...)``; its keys must be
    keys of the env's ``default_config()`` (checked when the world is built).
    Default on top of highway-env's: ``vehicles_count = 25`` (where the env has it).
    ``initial_time_headway`` [s]: at reset, if ego's gap to the vehicle ahead in its
    lane is below ``initial_time_headway · v_ego``, ego is moved back to that gap
    (highway-v0 creates ego first, behind all traffic, ~20 m from the next car);
    ``None`` keeps highway-env's placement.
    """

    env: str = "highway-v0"
    simulation_frequency: float = 10.0  # [Hz]
    initial_time_headway: float | None = 2.5  # [s]
    fast_neighbours: bool = True
    env_config: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.env, str) or not self.env:
            raise ConfigError(f"highway env must be a gymnasium id, got env={self.env!r}")
        check_positive("simulation_frequency", self.simulation_frequency)
        object.__setattr__(self, "simulation_frequency", float(self.simulation_frequency))
        if self.initial_time_headway is not None:
            check_positive("initial_time_headway", self.initial_time_headway)
        if not isinstance(self.fast_neighbours, bool):
            raise ConfigError(
                f"fast_neighbours must be true or false, got {self.fast_neighbours!r}"
            )
        conf = dict(self.env_config)
        for key, why in _REFUSED_KEYS.items():
            if key in conf:
                raise ConfigError(f"highway option {key!r} is not settable: {why}")
        if "simulation_frequency" in conf:
            raise ConfigError("give simulation_frequency at the top of the highway options")
        lanes = conf.get("lanes_count")
        if lanes is not None and (
            isinstance(lanes, bool) or not isinstance(lanes, int) or not 1 <= lanes <= MAX_LANES
        ):
            raise ConfigError(
                f"lanes_count must be an integer in [1, {MAX_LANES}] (one SUMO network each in "
                f"{HIGHWAY_SUMO_ROOT}), got lanes_count={lanes!r}"
            )
        object.__setattr__(self, "env_config", MappingProxyType(conf))

    @classmethod
    def from_mapping(cls, options: Mapping[str, Any] | None) -> HighwayConfig:
        """From a flat mapping (``RunConfig.highway``): own keys, the rest is the env's config."""
        options = dict(options or {})
        own = {k: options.pop(k) for k in _OWN_KEYS if k in options}
        return cls(**own, env_config=options)

    def check_env_options(self) -> dict[str, Any]:
        """Check ``env_config`` against the env's ``default_config()``; return the defaults.

        Each option must be a key of the defaults and of the same kind as its default
        (an integer for an integer, a finite number >= 0 where the default is >= 0, a
        boolean, a string, a list). Imports highway-env (about 2 s, once per process).
        """
        defaults = env_defaults(self.env)
        unknown = sorted(set(self.env_config) - set(defaults))
        if unknown:
            allowed = sorted(set(defaults) - set(_REFUSED_KEYS) - set(_OWN_KEYS))
            raise ConfigError(
                f"unknown highway option {unknown[0]!r} for {self.env}; allowed: "
                f"{', '.join(list(_OWN_KEYS) + allowed)}"
            )
        for key, value in self.env_config.items():
            _check_env_option(key, value, defaults[key])
        return defaults

    def to_dict(self) -> dict[str, Any]:
        """The flat JSON-able form accepted by :meth:`from_mapping`."""
        out: dict[str, Any] = {
            "env": self.env,
            "simulation_frequency": self.simulation_frequency,
            "initial_time_headway": self.initial_time_headway,
            "fast_neighbours": self.fast_neighbours,
        }
        out.update(self.env_config)
        return out

    def steps_per_highway_step(self, dt: float) -> int:
        """SUMO steps per highway-env step; :class:`ConfigError` unless an integer."""
        ratio = 1.0 / (self.simulation_frequency * dt)
        n = int(round(ratio))
        if n < 1 or abs(ratio - n) > 1e-6:
            raise ConfigError(
                "simulation_frequency must divide the control rate 1/dt by an integer "
                f"(1/dt = {1 / dt:g} Hz: e.g. {1 / (10 * dt):g} or {1 / (5 * dt):g} Hz), "
                f"got simulation_frequency={self.simulation_frequency:g}"
            )
        return n


@functools.cache
def _slaved_vehicle_class() -> type:
    """highway-env vehicle class for an ego driven from outside (built on first use)."""
    from highway_env.vehicle.controller import ControlledVehicle

    class SlavedVehicle(ControlledVehicle):  # type: ignore[misc, valid-type]
        """highway-env's ego slaved to SUMO's follower.

        No own controller; between syncs it moves straight at constant speed (as
        highway-env's Euler step would), impacts ignored.
        """

        def act(self, action: Any = None) -> None:
            """Do nothing: the follower is commanded by the co-simulation loop."""

        def step(self, dt: float) -> None:
            """Advance at constant speed along the (straight) lane."""
            self.position = self.position + self.speed * self.direction * dt
            self.impact = None
            self.on_state_update()

    return SlavedVehicle


def _use_fast_neighbours(road: Any) -> bool:
    """Give ``road`` a vectorized ``neighbour_vehicles`` if its lanes allow one (else False).

    For highway-env's axis-aligned straight lanes (direction exactly (1, 0)) its
    ``local_coordinates`` are plain differences, so the vectorized search below does
    the same float operations and the same tie-breaks (front: last of equal ``s``,
    rear: first) as ``Road.neighbour_vehicles``: results are identical, and it is
    about 40 % of highway-env's step time for 25 vehicles. No objects, no connected
    lanes; otherwise highway-env's own method stays.

    Kept because it pays for a whole run: ``python bench/tricks.py --only highway``
    (a logged 60-s highway-v0 run, 25 vehicles) used 15 % less CPU time with it
    (median of 5 interleaved pairs, 2026-12-16); ``tests/cosim/test_highway.py``
    checks highway-env's trajectories are bit for bit those of its own method.
    """
    import numpy as np
    from highway_env.road.lane import StraightLane

    net = road.network
    lanes = [ln for tos in net.graph.values() for ls in tos.values() for ln in ls]
    if (
        road.objects
        or road.neighbour_vehicles_connected_lanes
        or not all(
            type(ln) is StraightLane and ln.direction[0] == 1.0 and ln.direction[1] == 0.0
            for ln in lanes
        )
    ):
        return False

    def neighbour_vehicles(vehicle: Any, lane_index: Any = None) -> tuple[Any, Any]:
        lane_index = lane_index or vehicle.lane_index
        if not lane_index:
            return None, None
        lane = net.get_lane(lane_index)
        vehicles = road.vehicles
        p = np.array([v.position for v in vehicles])
        s = float(vehicle.position[0] - lane.start[0])
        s_v = p[:, 0] - lane.start[0]
        on = np.abs(p[:, 1] - lane.start[1]) <= lane.width / 2 + 1
        on &= (-lane.VEHICLE_LENGTH <= s_v) & (s_v < lane.length + lane.VEHICLE_LENGTH)
        for i, v in enumerate(vehicles):
            if v is vehicle:
                on[i] = False
        ahead = np.flatnonzero(on & (s <= s_v))
        behind = np.flatnonzero(on & (s_v < s))
        front = rear = None
        if ahead.size:
            a = s_v[ahead]
            front = vehicles[ahead[np.flatnonzero(a == a.min())[-1]]]
        if behind.size:
            b = s_v[behind]
            rear = vehicles[behind[np.flatnonzero(b == b.max())[0]]]
        return front, rear

    road.neighbour_vehicles = neighbour_vehicles
    return True


_HIGHWAY = Option(
    "highway", dict, None,
    help="env, simulation_frequency [Hz], initial_time_headway [s], fast_neighbours and keys "
    "of the env's default_config()",
)  # fmt: skip


class HighwayWorld(BaseWorld):
    """highway-env traffic, SUMO follower and mirrored lead, stepped in lockstep.

    Parameters
    ----------
    settings
        A :class:`HighwayConfig` or its flat mapping (``RunConfig.highway``, e.g.
        ``{"env": "highway-v0", "vehicles_count": 25, "lanes_count": 3}``).
    dt
        Control period and SUMO step [s]; ``1/(simulation_frequency·dt)`` must be an integer.
    seed
        Seed of ``env.reset(seed=...)`` (and SUMO's ``--seed``) when ``reset`` gets none.
    ego_model, ego_type
        As :class:`~bas_acc.cosim.sumo.SumoWorld`: ``"sumo"`` with ``ego_acc``/``ego_idm``
        lets SUMO's ACC or IDM drive the follower behind the mirrored lead.
    """

    options = (_HIGHWAY,)
    simulator_models = frozenset(MODEL_VTYPES)

    @classmethod
    def resolve_options(cls, options: dict[str, Any], run: RunConfig) -> dict[str, Any]:
        """The ``highway`` table checked against the env's ``default_config()`` and ``dt``.

        Imports highway-env (about 2 s, once per process).
        """
        table = options.get("highway")
        table = {} if table is None else _HIGHWAY.parse(table)
        settings = HighwayConfig.from_mapping(table)
        settings.check_env_options()
        settings.steps_per_highway_step(run.dt)
        return {"highway": table}

    @classmethod
    def from_config(cls, cfg: RunConfig, disturbance: Any = None) -> HighwayWorld:
        """The run's ``highway`` table; SUMO's own model drives ego for ``sumo-acc``/``-idm``."""
        ego_type = MODEL_VTYPES.get(cfg.simulator_model)
        return cls(
            cfg.highway,
            dt=cfg.dt,
            seed=cfg.seed,
            ego_model=EgoModel.SUMO if ego_type else EgoModel.EXTERNAL,
            ego_type=ego_type,
        )

    def __init__(
        self,
        settings: HighwayConfig | Mapping[str, Any] | None = None,
        *,
        dt: float = 0.01,
        seed: int | None = None,
        ego_model: EgoModel | str = EgoModel.EXTERNAL,
        ego_type: str | None = None,
    ) -> None:
        if not isinstance(settings, HighwayConfig):
            settings = HighwayConfig.from_mapping(settings)  # type: ignore[arg-type]
        self.settings: HighwayConfig = settings
        self.dt = check_positive("dt", dt)
        self.ratio = settings.steps_per_highway_step(self.dt)
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
            raise ConfigError(f"seed must be an integer >= 0, got seed={seed!r}")
        self.seed = seed
        self.ego_model = EgoModel(ego_model)
        self.ego_type = ego_type
        self.env: Any = self._make_env()
        self.sumo: SumoWorld | None = None
        self._tmp: Path | None = None
        self._n = 0
        self._labels: dict[int, str] = {}
        self._crashed: set[int] = set()
        self._seg: tuple[str, float, float, float, float, float] | None = None
        self._mirrored: str | None = None
        self.lanes: int | None = None  # known after reset

    # ------------------------------------------------------------------ building

    def _make_env(self) -> Any:
        import gymnasium as gym

        s = self.settings
        defaults = s.check_env_options()
        if "vehicles_count" in defaults and "vehicles_count" not in s.env_config:
            s = self.settings = dataclasses.replace(
                s, env_config={**s.env_config, "vehicles_count": 25}
            )
        config = dict(s.env_config)
        config["simulation_frequency"] = s.simulation_frequency
        config["policy_frequency"] = s.simulation_frequency
        return gym.make(s.env, render_mode=None, config=config)

    def _write_sumo_inputs(self, lanes: int, lane: int, x_front: float, v: float,
                           length: float) -> Path:  # fmt: skip
        """Write a per-reset copy of the template: net for ``lanes``, ego where highway-env is."""
        if self._tmp is None:
            self._tmp = Path(tempfile.mkdtemp(prefix="bas_acc_highway_"))
        routes = ET.parse(HIGHWAY_SUMO_ROOT / "highway_env.rou.xml")
        root = routes.getroot()
        for vt in root.iter("vType"):
            if vt.get("id", "").startswith("ego_"):
                vt.set("length", repr(length))
        ego = next(el for el in root.iter("vehicle") if el.get("id") == "ego")
        ego.set("departLane", str(lane))
        ego.set("departPos", repr(x_front))
        ego.set("departSpeed", repr(v))
        routes.write(self._tmp / "highway_env.rou.xml", encoding="UTF-8", xml_declaration=True)
        net = (HIGHWAY_SUMO_ROOT / f"lanes_{lanes}.net.xml").resolve()
        cfg = ET.parse(HIGHWAY_SUMO_ROOT / "highway_env.sumocfg")
        next(cfg.getroot().iter("net-file")).set("value", str(net))
        path = self._tmp / "highway_env.sumocfg"
        cfg.write(path, encoding="UTF-8", xml_declaration=True)
        return path

    @property
    def files(self) -> tuple[Path, ...]:
        """The shipped SUMO files this world runs on (to attach to a log)."""
        lanes = getattr(self, "lanes", None) or self.settings.env_config.get("lanes_count", 4)
        names = ("highway_env.sumocfg", "highway_env.rou.xml", f"lanes_{lanes}.net.xml",
                 "highway_env.nod.xml", "highway_env.edg.xml", "generate.sh")  # fmt: skip
        return tuple(HIGHWAY_SUMO_ROOT / n for n in names)

    def attachments(self) -> list[Path]:
        """The shipped SUMO files this world runs on (:attr:`files`)."""
        return list(self.files)

    def metadata(self) -> dict[str, Any]:
        """``highway_resolved``: the settings the world ran with, defaults included."""
        return {"highway_resolved": self.settings.to_dict()}

    # ------------------------------------------------------------------ lifecycle

    def reset(self, *, seed: int | None = None) -> WorldSnapshot:
        """Reset highway-env and SUMO and return the first snapshot.

        highway-env is reset with ``env.reset(seed=...)``; SUMO starts with ego where
        highway-env has its ego, and the first lead is mirrored before the first snapshot.
        """
        seed = self.seed if seed is None else seed
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
            raise ConfigError(f"seed must be an integer >= 0, got seed={seed!r}")
        if self.sumo is not None:
            self.sumo.close()
            self.sumo = None
        if self.env is None:
            self.env = self._make_env()
        self.env.reset(seed=seed)
        u = self.env.unwrapped
        road = u.road
        self.fast_neighbours = self.settings.fast_neighbours and _use_fast_neighbours(road)
        old = u.controlled_vehicles[0]
        lane = road.network.get_lane(old.lane_index)
        self._check_road(lane, old.lane_index)
        self.lanes = lanes = len(road.network.graph[old.lane_index[0]][old.lane_index[1]])
        if lanes > MAX_LANES:
            raise ConfigError(f"lanes_count must be an integer in [1, {MAX_LANES}], got {lanes}")
        slaved = _slaved_vehicle_class()(
            road, old.position.copy(), 0.0, float(old.speed),
            target_lane_index=old.lane_index, target_speed=float(old.speed),
        )  # fmt: skip
        road.vehicles[road.vehicles.index(old)] = slaved
        u.controlled_vehicles[0] = slaved
        self.ego = ego = slaved
        self._lane = lane
        self._lane_index = old.lane_index
        self._y = float(lane.position(0.0, 0.0)[1])
        self._place_initial_ego(road, ego)
        self._labels = {id(v): f"hw_{i}" for i, v in enumerate(road.vehicles)}
        self._crashed = {id(v) for v in road.vehicles if v.crashed}
        self.sumo_lane = lanes - 1 - int(old.lane_index[2])
        cfg_path = self._write_sumo_inputs(
            lanes, self.sumo_lane, float(ego.position[0]) + ego.LENGTH / 2, float(ego.speed),
            float(ego.LENGTH),
        )  # fmt: skip
        self.sumo = SumoWorld(
            cfg_path, dt=self.dt, seed=seed, ego_model=self.ego_model, ego_type=self.ego_type,
            leader_range=_ROAD_LENGTH, precheck=False,
        )  # fmt: skip
        self.sumo.reset(seed=seed)
        self._n = 0
        self._mirrored = None
        self._seg = None
        front = self._front(road, ego)
        if front is not None:
            x = float(front.position[0]) + front.LENGTH / 2
            v = self._speed(front)
            self._mirror(front, x + v * self.dt, v)  # where it is now, before SUMO's step
            snap = self.sumo.remeasure()
        else:
            snap = self.sumo.observe()
        self._sync_ego(snap)
        return snap

    def _check_road(self, lane: Any, lane_index: Any) -> None:
        from highway_env.road.lane import StraightLane

        d = getattr(lane, "direction", None)
        if (
            not isinstance(lane, StraightLane)
            or d is None
            or abs(d[0] - 1.0) > 1e-9
            or abs(float(lane.start[0])) > 1e-9
            or abs(lane.length - _ROAD_LENGTH) > 1e-6
            or abs(lane.width - _LANE_WIDTH) > 1e-9
        ):
            raise ConfigError(
                f"the highway world needs highway-env's straight road (StraightLanes along +x "
                f"from x=0, {_ROAD_LENGTH:.0f} m, {_LANE_WIDTH:g} m wide); env "
                f"{self.settings.env!r} puts ego on lane {lane_index} ({type(lane).__name__})"
            )

    def _place_initial_ego(self, road: Any, ego: Any) -> None:
        """Move ego back to ``initial_time_headway`` behind the vehicle ahead (if closer)."""
        th = self.settings.initial_time_headway
        if th is None:
            return
        front = self._front(road, ego)
        if front is None:
            return
        gap = front.position[0] - front.LENGTH / 2 - (ego.position[0] + ego.LENGTH / 2)
        wanted = th * ego.speed
        if gap >= wanted:
            return
        x = float(ego.position[0]) - (wanted - gap)
        for v in road.vehicles:
            if v is not ego and self._on_ego_lane(v) and abs(v.position[0] - x) < (
                v.LENGTH + ego.LENGTH) / 2 + 1.0:  # fmt: skip
                raise ConfigError(
                    f"cannot give ego an initial time headway of {th:g} s: a vehicle is behind "
                    "it in its lane; set initial_time_headway=None or another seed"
                )
        if x - ego.LENGTH / 2 < 0.0:
            raise ConfigError(
                f"cannot give ego an initial time headway of {th:g} s: the road starts at x=0"
            )
        ego.position = ego.position.copy()
        ego.position[0] = x
        ego.on_state_update()

    def close(self) -> None:
        """Close SUMO and highway-env; safe to call twice."""
        if self.sumo is not None:
            self.sumo.close()
            self.sumo = None
        if self.env is not None:
            self.env.close()
            self.env = None
        if self._tmp is not None:
            shutil.rmtree(self._tmp, ignore_errors=True)
            self._tmp = None

    def __enter__(self) -> HighwayWorld:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ helpers

    def _on_ego_lane(self, v: Any) -> bool:
        lane = self._lane
        s, lat = lane.local_coordinates(v.position)
        return bool(lane.on_lane(v.position, s, lat, margin=1))

    def _front(self, road: Any, ego: Any) -> Any:
        """Return the lead: the nearest vehicle ahead on ego's lane.

        The lane test is ``road.neighbour_vehicles``'s (``on_lane`` with a 1-m margin);
        a vehicle counts only once its rear bumper is ahead of ego's front bumper.
        """
        x_front = ego.position[0] + ego.LENGTH / 2
        best, best_s = None, math.inf
        lane = self._lane
        for v in road.vehicles:
            if v is ego:
                continue
            s, lat = lane.local_coordinates(v.position)
            if s - v.LENGTH / 2 <= x_front or s >= best_s:
                continue
            if not lane.on_lane(v.position, s, lat, margin=1):
                continue
            if s + v.LENGTH / 2 > _ROAD_LENGTH:  # off SUMO's road
                continue
            best, best_s = v, s
        return best

    @staticmethod
    def _speed(v: Any) -> float:
        """Longitudinal speed [m/s] (along x, the road's direction)."""
        return float(v.velocity[0])

    def _label(self, v: Any) -> str:
        key = id(v)
        label = self._labels.get(key)
        if label is None:
            label = self._labels[key] = f"hw_{len(self._labels)}"
        return label

    def _mirror(self, v: Any, x_front: float, speed: float) -> None:
        assert self.sumo is not None
        vid = self._label(v)
        if vid != self._mirrored:
            if self._mirrored is not None:
                self.sumo.remove_vehicle(self._mirrored)
            self._mirrored = vid
        self.sumo.mirror_vehicle(vid, self.sumo_lane, x_front, speed, float(v.LENGTH))

    def _sync_ego(self, snap: WorldSnapshot) -> None:
        """Slave highway-env's ego to SUMO's follower (centre = front bumper − L/2)."""
        ego = self.ego
        ego.position = self._lane.position(snap.ego_x - ego.LENGTH / 2, 0.0)
        ego.heading = 0.0
        ego.speed = snap.ego_v
        ego.target_speed = snap.ego_v
        ego.on_state_update()

    def _advance_highway(self, t: float) -> list[WorldEvent]:
        """One highway-env step from ``t_k``: choose the lead, act, step; remember its segment."""
        u = self.env.unwrapped
        road = u.road
        front = self._front(road, self.ego)
        if front is not None:
            x0 = float(front.position[0]) + front.LENGTH / 2
            v0 = self._speed(front)
        road.act()
        road.step(1.0 / self.settings.simulation_frequency)
        u.time += 1.0 / self.settings.simulation_frequency
        u.steps += 1
        if front is not None:
            x1 = float(front.position[0]) + front.LENGTH / 2
            v1 = self._speed(front)
            if x1 > _ROAD_LENGTH:
                front = None
        if front is None:
            self._seg = None
            if self._mirrored is not None:
                assert self.sumo is not None
                self.sumo.remove_vehicle(self._mirrored)
                self._mirrored = None
        else:
            self._seg = (front, x0, x1, v0, v1)  # type: ignore[assignment]
        events = []
        for v in road.vehicles:
            if v.crashed and id(v) not in self._crashed:
                self._crashed.add(id(v))
                who = "ego" if v is self.ego else self._label(v)
                events.append(
                    WorldEvent(
                        t,
                        "warning",
                        {
                            "source": "highway_env",
                            "message": f"{who} crashed in highway-env (not mirrored into SUMO)",
                            "vehicle": who,
                        },
                    )
                )
        return events

    # ------------------------------------------------------------------ stepping

    def observe(self) -> WorldSnapshot:
        """The snapshot measured by SUMO after the last :meth:`reset` or :meth:`step`."""
        if self.sumo is None:
            raise WorldError("HighwayWorld is not running: call reset() first")
        return self.sumo.observe()

    def traffic(self) -> TrafficSnapshot:
        """Ego (SUMO's speed) and every other highway-env vehicle (its speed along the road).

        highway-env's speeds change at its own steps (10-15 Hz) and hold between them; a
        speed along the road below 0 (a vehicle turned across it) counts as 0.
        """
        if self.sumo is None:
            raise WorldError("HighwayWorld is not running: call reset() first")
        ids, v = [self.sumo.ego_id], [self.sumo.observe().ego_v]
        for other in self.env.unwrapped.road.vehicles:
            if other is not self.ego:
                ids.append(self._label(other))
                v.append(max(0.0, self._speed(other)))
        return TrafficSnapshot(tuple(ids), tuple(v))

    def apply(self, follower: FollowerState | None) -> None:
        """Command the SUMO follower for the next step (see :meth:`SumoWorld.apply`)."""
        if self.sumo is None:
            raise WorldError("HighwayWorld is not running: call reset() first")
        self.sumo.apply(follower)

    def step(self) -> list[WorldEvent]:
        """Advance SUMO by ``dt`` (and highway-env by ``1/f`` every ``ratio`` steps)."""
        sumo = self.sumo
        if sumo is None:
            raise WorldError("HighwayWorld is not running: call reset() first")
        prev = sumo.observe()
        if prev.ended is not None:
            raise WorldError(f"the world has ended ({prev.ended}); reset() to run again")
        n, N = self._n, self.ratio
        events: list[WorldEvent] = []
        if n % N == 0:
            events = self._advance_highway(prev.t)
        seg = self._seg
        if seg is not None:
            front, x0, x1, v0, v1 = seg
            f = (n % N + 1) / N
            self._mirror(front, x0 + (x1 - x0) * f, v0 + (v1 - v0) * f)
        sumo_events = sumo.step()
        self._n = n + 1
        snap = sumo.observe()
        if self._n % N == 0 and snap.ended is None:
            self._sync_ego(snap)
        for ev in sumo_events:
            if ev.kind == "lead_changed" and ev.detail is not None:
                old, new = ev.detail.get("old_gap"), ev.detail.get("new_gap")
                if new is None:
                    reason = "lead_left"
                elif old is None:
                    reason = "lead_appeared"
                else:
                    reason = "cut_in" if new < old else "lead_left"
                ev = WorldEvent(ev.t, ev.kind, {**ev.detail, "reason": reason})
            events.append(ev)
        return events
