"""SUMO scenarios shipped in ``sumo_configs/``: one folder each, with a ``scenario.toml``.

A scenario folder holds the SUMO inputs (``<name>.sumocfg``, ``.net.xml``,
``.rou.xml``), the plain-XML sources of the network, the script that
regenerates the network, and ``scenario.toml``::

    description = "..."
    ego = "ego"            # id of the follower in the routes
    duration = 100.0       # [s]
    dt = 0.01              # [s] default control period
    v_desired = 22.0       # [m/s]
    tau_d = 1.8            # [s] desired time headway
    lead = "lead"          # optional: id of the scripted/initial lead
    lead_speed = 10.0      # optional [m/s]: lead held at this speed by the world
    lead_profile = [[0.0, 30.0], [5.0, 30.0], [8.75, 0.0]]  # optional [s, m/s], piecewise linear
    lead_sine = {mean = 30.0, amp = 2.0, period = 5.0, start = 10.0}  # optional [m/s, s]:
                           # v = mean + amp·sin(2π(t − start)/period) from start, sampled
                           # every `step` (default 0.1 s) into lead_profile up to
                           # `duration`, then held
    collision_ends = true  # optional: a collision involving ego ends the run
    ego_lane_change = false  # optional: let SUMO change ego's lane
    [initial]              # optional: the paper's initial conditions, for the analytic world
    v_lead = 10.0
    v_ego = 18.0
    gap = 150.0            # [m] bumper to bumper

The folders live in the repository's top-level ``sumo_configs/``, installed as the package
``bas_acc.sumo_configs`` (a build-time mapping in ``pyproject.toml``); :func:`scenario_dir`
is where the code finds them. Only this module knows the file layout; :mod:`bas_acc.cosim.sumo`
takes the resulting :class:`Scenario`.
"""

from __future__ import annotations

import bisect
import functools
import math
import tomllib
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import bas_acc.sumo_configs
from bas_acc.errors import ConfigError

__all__ = [
    "SCENARIO_ROOT",
    "InitialConditions",
    "Scenario",
    "list_scenarios",
    "scenario_dir",
    "load_scenario",
    "named_scenario",
    "scenario_run_fields",
    "scenario_for_config",
    "sumocfg_inputs",
    "sumocfg_begin",
    "RouteInfo",
    "read_routes",
]

SCENARIO_ROOT = Path(bas_acc.sumo_configs.__file__).resolve().parent
"""The folder of the bundled scenarios: ``sumo_configs/`` in a checkout, installed or editable."""

_KEYS = {
    "description",
    "ego",
    "duration",
    "dt",
    "v_desired",
    "tau_d",
    "lead",
    "lead_speed",
    "lead_profile",
    "lead_sine",
    "collision_ends",
    "ego_lane_change",
    "initial",
}
_INITIAL_KEYS = ("v_lead", "v_ego", "gap")
_SINE_KEYS = ("mean", "amp", "period", "start", "step")


class InitialConditions(NamedTuple):
    """The paper's initial state: lead speed [m/s], ego speed [m/s], bumper gap [m]."""

    v_lead: float
    v_ego: float
    gap: float


@dataclass(frozen=True)
class Scenario:
    """One SUMO scenario, resolved from its ``scenario.toml``."""

    name: str
    folder: Path
    sumocfg: Path
    description: str
    ego_id: str
    duration: float  # [s]
    dt: float  # [s]
    v_desired: float  # [m/s]
    tau_d: float  # [s]
    lead_id: str | None = None
    lead_profile: tuple[tuple[float, float], ...] = ()  # (t [s], v [m/s]) breakpoints
    collision_ends: bool = True
    ego_lane_change: bool = False
    initial: InitialConditions | None = None

    def __post_init__(self) -> None:
        where = f"in {self.folder / 'scenario.toml'}"
        for key in ("duration", "dt", "v_desired", "tau_d"):
            value = getattr(self, key)
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
                raise ConfigError(f"{key} must be > 0, got {key}={value!r} {where}")
        times = [t for t, _ in self.lead_profile]
        if any(b <= a for a, b in zip(times, times[1:], strict=False)):
            raise ConfigError(f"lead_profile times must increase, got {times} {where}")
        if any(v < 0 for _, v in self.lead_profile):
            raise ConfigError(f"lead_profile speeds must be >= 0 {where}")
        if self.lead_profile and self.lead_id is None:
            raise ConfigError(
                f"lead_profile/lead_speed/lead_sine needs 'lead' (the lead's id) {where}"
            )

    @property
    def files(self) -> tuple[Path, ...]:
        """The files a run uses: ``scenario.toml``, the ``.sumocfg`` and the inputs it names."""
        return (self.folder / "scenario.toml", self.sumocfg, *sumocfg_inputs(self.sumocfg))

    @property
    def route_files(self) -> tuple[Path, ...]:
        """The route files named by the ``.sumocfg``."""
        return sumocfg_inputs(self.sumocfg, kinds=("route-files",))

    def lead_speed_at(self, t: float) -> float | None:
        """Scripted lead speed [m/s] at time ``t`` [s] (piecewise linear, held at the ends)."""
        prof = self.lead_profile
        if not prof:
            return None
        if t <= prof[0][0]:
            return prof[0][1]
        k = bisect.bisect_left(self._profile_times, t)  # first breakpoint at or after t
        if k == len(prof):
            return prof[-1][1]
        (t0, v0), (t1, v1) = prof[k - 1], prof[k]
        return v0 + (v1 - v0) * (t - t0) / (t1 - t0)

    @functools.cached_property
    def _profile_times(self) -> list[float]:
        return [t for t, _ in self.lead_profile]


def sumocfg_inputs(
    sumocfg: Path, kinds: tuple[str, ...] = ("net-file", "route-files", "additional-files")
) -> tuple[Path, ...]:
    """Input files named by a ``.sumocfg`` (resolved against its folder)."""
    try:
        root = ET.parse(sumocfg).getroot()
    except (OSError, ET.ParseError) as exc:
        raise ConfigError(f"cannot read SUMO config {sumocfg}: {exc}") from None
    out: list[Path] = []
    for kind in kinds:
        for node in root.iter(kind):
            for name in (node.get("value") or "").replace(",", " ").split():
                out.append((sumocfg.parent / name).resolve())
    return tuple(out)


@dataclass(frozen=True)
class RouteInfo:
    """Routes' vehicles (id → depart [s], ``None`` if not a number), flows, vTypes.

    ``vtype_of``: each vehicle's vType (``DEFAULT_VEHTYPE`` where it names none).
    """

    vehicles: dict[str, float | None]
    flows: list[str]
    vtypes: set[str]
    vtype_of: dict[str, str] = field(default_factory=dict)


def read_routes(files: Sequence[Path]) -> RouteInfo:
    """Parse route/additional files for vehicles (``vehicle``, ``trip``), flows and vTypes."""
    vehicles: dict[str, float | None] = {}
    vtype_of: dict[str, str] = {}
    flows: list[str] = []
    vtypes: set[str] = set()
    for path in files:
        try:
            root = ET.parse(path).getroot()
        except (OSError, ET.ParseError) as exc:
            raise ConfigError(f"cannot read route file {path}: {exc}") from None
        for el in root.iter():
            vid = el.get("id")
            if vid is None:
                continue
            if el.tag in ("vehicle", "trip"):
                try:
                    vehicles[vid] = float(el.get("depart", "0"))
                except ValueError:
                    vehicles[vid] = None
                vtype_of[vid] = el.get("type", "DEFAULT_VEHTYPE")
            elif el.tag == "flow":
                flows.append(vid)
            elif el.tag == "vType":
                vtypes.add(vid)
    return RouteInfo(vehicles, flows, vtypes, vtype_of)


def sumocfg_begin(sumocfg: Path) -> float:
    """The ``begin`` time [s] of a ``.sumocfg`` (0 if it sets none)."""
    try:
        root = ET.parse(sumocfg).getroot()
    except (OSError, ET.ParseError):
        return 0.0
    node = next(root.iter("begin"), None)
    try:
        return float(node.get("value", "0")) if node is not None else 0.0
    except ValueError:
        return 0.0


def _number(raw: dict[str, Any], key: str, where: Path, default: float | None = None) -> float:
    if key not in raw:
        if default is None:
            raise ConfigError(f"missing key '{key}' in {where}")
        return default
    value = raw[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{key} must be a number, got {key}={value!r} in {where}")
    return float(value)


def _bool(raw: dict[str, Any], key: str, where: Path, default: bool) -> bool:
    value = raw.get(key, default)
    if not isinstance(value, bool):
        raise ConfigError(f"{key} must be true or false, got {key}={value!r} in {where}")
    return value


def _sine(raw: dict[str, Any], where: Path, duration: float) -> tuple[tuple[float, float], ...]:
    """``lead_sine`` sampled into breakpoints from 0 to past ``duration``."""
    table = raw["lead_sine"]
    if not isinstance(table, dict):
        raise ConfigError(f"lead_sine must be a table, got lead_sine={table!r} in {where}")
    unknown = sorted(set(table) - set(_SINE_KEYS))
    if unknown:
        raise ConfigError(
            f"unknown key 'lead_sine.{unknown[0]}' in {where}; allowed: {', '.join(_SINE_KEYS)}"
        )
    mean, amp, period = (_number(table, k, where) for k in ("mean", "amp", "period"))
    start = _number(table, "start", where, default=0.0)
    step = _number(table, "step", where, default=0.1)
    if not (period > 0 and step > 0 and start >= 0 and 0 <= amp <= mean):
        raise ConfigError(
            f"lead_sine needs period > 0, step > 0, start >= 0 and 0 <= amp <= mean, got "
            f"{table} in {where}"
        )
    out = [(0.0, mean)] if start > 0 else []
    n = math.ceil((duration - start) / step) + 1
    for k in range(max(n, 1) + 1):
        t = start + k * step
        out.append((t, mean + amp * math.sin(2 * math.pi * (t - start) / period)))
    return tuple(out)


def _profile(raw: dict[str, Any], where: Path, duration: float) -> tuple[tuple[float, float], ...]:
    given = [k for k in ("lead_speed", "lead_profile", "lead_sine") if k in raw]
    if len(given) > 1:
        raise ConfigError(
            f"give one of lead_speed, lead_profile, lead_sine, got {given} in {where}"
        )
    if "lead_sine" in raw:
        return _sine(raw, where, duration)
    if "lead_speed" in raw:
        return ((0.0, _number(raw, "lead_speed", where)),)
    rows = raw.get("lead_profile", [])
    out: list[tuple[float, float]] = []
    for row in rows:
        if (
            not isinstance(row, list)
            or len(row) != 2
            or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in row)
        ):
            raise ConfigError(f"lead_profile rows must be [t, v] numbers, got {row!r} in {where}")
        out.append((float(row[0]), float(row[1])))
    return tuple(out)


def _initial(raw: dict[str, Any], where: Path) -> InitialConditions | None:
    table = raw.get("initial")
    if table is None:
        return None
    if not isinstance(table, dict):
        raise ConfigError(f"initial must be a table, got initial={table!r} in {where}")
    unknown = sorted(set(table) - set(_INITIAL_KEYS))
    if unknown:
        raise ConfigError(
            f"unknown key 'initial.{unknown[0]}' in {where}; allowed: {', '.join(_INITIAL_KEYS)}"
        )
    return InitialConditions(*(_number(table, k, where) for k in _INITIAL_KEYS))


def _from_folder(folder: Path) -> Scenario:
    where = folder / "scenario.toml"
    try:
        raw = tomllib.loads(where.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(f"cannot read {where}: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"invalid TOML in {where}: {exc}") from None
    unknown = sorted(set(raw) - _KEYS)
    if unknown:
        raise ConfigError(
            f"unknown key '{unknown[0]}' in {where}; allowed: {', '.join(sorted(_KEYS))}"
        )
    cfgs = sorted(folder.glob("*.sumocfg"))
    if len(cfgs) != 1:
        raise ConfigError(f"expected one .sumocfg in {folder}, found {len(cfgs)}")
    for key in ("description", "ego", "lead"):
        if key in raw and not isinstance(raw[key], str):
            raise ConfigError(f"{key} must be a string, got {key}={raw[key]!r} in {where}")
    duration = _number(raw, "duration", where)
    return Scenario(
        name=folder.name,
        folder=folder,
        sumocfg=cfgs[0],
        description=raw.get("description", ""),
        ego_id=raw.get("ego", "ego"),
        duration=duration,
        dt=_number(raw, "dt", where, default=0.01),
        v_desired=_number(raw, "v_desired", where),
        tau_d=_number(raw, "tau_d", where),
        lead_id=raw.get("lead"),
        lead_profile=_profile(raw, where, duration),
        collision_ends=_bool(raw, "collision_ends", where, True),
        ego_lane_change=_bool(raw, "ego_lane_change", where, False),
        initial=_initial(raw, where),
    )


def scenario_dir(name: str) -> Path:
    """The folder of the bundled SUMO scenario ``name`` (``sumo_configs/<name>/``).

    Raises
    ------
    ConfigError
        If no bundled folder is called ``name``.
    """
    names = sorted({p.parent.name for p in SCENARIO_ROOT.glob("*/*.sumocfg")})
    if name not in names:
        raise ConfigError(f"unknown SUMO scenario folder {name!r}; available: {', '.join(names)}")
    return SCENARIO_ROOT / name


def list_scenarios(root: Path = SCENARIO_ROOT) -> list[Scenario]:
    """Every scenario under ``root``, sorted by name."""
    return [_from_folder(p.parent) for p in sorted(root.glob("*/scenario.toml"))]


def load_scenario(name_or_path: str | Path, root: Path = SCENARIO_ROOT) -> Scenario:
    """A scenario by name (``"paper"``), by folder, or by its ``scenario.toml`` path."""
    text = str(name_or_path)
    path = Path(text)
    if path.name == "scenario.toml":
        path = path.parent
    if ("/" in text or path.is_absolute()) and path.is_dir():
        if not (path / "scenario.toml").is_file():
            raise ConfigError(f"no scenario.toml in {path}")
        return _from_folder(path.resolve())
    folder = root / text
    if not (folder / "scenario.toml").is_file():
        names = ", ".join(p.parent.name for p in sorted(root.glob("*/scenario.toml")))
        raise ConfigError(f"unknown scenario {text!r}; available: {names}")
    return _from_folder(folder)


def named_scenario(value: object) -> Scenario:
    """The scenario a run option ``scenario`` names (:class:`ConfigError` if none)."""
    if not isinstance(value, str):
        raise ConfigError(f"scenario must be a scenario name, got scenario={value!r}")
    return load_scenario(value)


def scenario_run_fields(scenario: Scenario) -> dict[str, float]:
    """The run fields a scenario sets: ``duration``, ``dt``, ``v_desired``, ``tau_d``."""
    return {"duration": scenario.duration, "dt": scenario.dt, "v_desired": scenario.v_desired,
            "tau_d": scenario.tau_d}  # fmt: skip


def scenario_for_config(sumocfg: Path) -> Scenario | None:
    """The scenario whose folder holds ``sumocfg`` (``None`` if it has no ``scenario.toml``)."""
    folder = Path(sumocfg).resolve().parent
    if not (folder / "scenario.toml").is_file():
        return None
    scenario = _from_folder(folder)
    return scenario if scenario.sumocfg.resolve() == Path(sumocfg).resolve() else None
