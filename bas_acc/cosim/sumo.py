"""A :class:`~bas_acc.cosim.world.World` backed by SUMO through libsumo.

SUMO drives the lead and the traffic; the follower ("ego") is a SUMO vehicle.
With ``ego_model="external"`` the co-simulation loop integrates the follower and
:meth:`SumoWorld.apply` sets ego's speed for the next SUMO step (speed mode 0:
SUMO's safety checks, acceleration and speed limits off), so after
:meth:`SumoWorld.step` ego's speed is exactly the commanded one and, with SUMO's
default Euler update, its position advanced by ``v·dt``. With
``ego_model="sumo"`` ego is switched to a SUMO car-following type of the
scenario's routes (``ego_acc``: SUMO's ACC model, ``ego_idm``: IDM) and
``apply(None)`` leaves it to SUMO.

This is the only module that talks to libsumo. It imports libsumo lazily,
maps "no leader" to ``None``, adds ego's minGap back to SUMO's leader gap
(``vehicle.getLeader`` excludes it) and reports collisions from
``simulation.getCollisions`` (``--collision.action warn``,
``--collision.mingap-factor 0``: only bumpers touching count, not a gap below
minGap, which is SUMO's default). libsumo holds one simulation per process:
a second world started while one is open raises :class:`WorldFatalError`;
after ``close()`` another may start.

Times are SUMO's clock: ego is inserted during the step that ends at its depart
time + ``dt``, so the first snapshot of ``paper`` is at ``t = 0.01``. Positions
are along ego's route (``ego_x`` = depart position + SUMO's odometer), and the
lead's ``x`` is ``ego_x + D``. SUMO buffers its ``--error-log``: its warnings
and errors become ``warning``/``error`` events when they reach the file (each
stamped with the ``time=`` SUMO wrote), and the rest is in
:attr:`SumoWorld.messages` after :meth:`SumoWorld.close`.

Its run options are ``scenario`` (a bundled scenario, default ``paper``) or
``sumo_config`` (a ``.sumocfg`` of your own), and ``ego`` (the follower's id).
"""

from __future__ import annotations

import contextlib
import enum
import functools
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any, ClassVar, NamedTuple

from bas_acc.cosim.scenarios import (
    Scenario,
    load_scenario,
    named_scenario,
    read_routes,
    scenario_for_config,
    scenario_run_fields,
    sumocfg_begin,
    sumocfg_inputs,
)
from bas_acc.cosim.world import (
    BaseWorld,
    LeadSnapshot,
    TrafficSnapshot,
    WorldEvent,
    WorldSnapshot,
)
from bas_acc.errors import ConfigError, WorldError, WorldFatalError, check_positive
from bas_acc.interrupt import PENDING, Interrupted
from bas_acc.plugins import Option
from bas_acc.vehicle import FollowerState

if TYPE_CHECKING:
    from bas_acc.config import RunConfig

__all__ = [
    "EgoModel",
    "SumoWorld",
    "sumo_binary",
    "sumocfg_end",
    "MODEL_VTYPES",
    "SUMO_MODEL_VTYPES",
    "controlled_vehicles",
    "natural_key",
]

#: SUMO's own car-following models a controller can hand ego to (``simulator_model``), and
#: the ego vType of every bundled scenario that uses each.
MODEL_VTYPES = {"ACC": "ego_acc", "IDM": "ego_idm"}
#: The same for the SUMO world alone: SUMO's CACC too (``ego_cacc``: the platoon scenarios).
SUMO_MODEL_VTYPES = {**MODEL_VTYPES, "CACC": "ego_cacc"}

_INF = math.inf
_NAN = math.nan
_LISTED = 40  # ids named in an error line, at most


def natural_key(vid: str) -> tuple[Any, ...]:
    """Sort key putting ``f2`` before ``f10`` (digit runs compared as numbers)."""
    return tuple(int(p) if p.isdigit() else p for p in re.split(r"(\d+)", vid))


def _ids(ids: Sequence[str]) -> str:
    """Vehicle ids for an error line: naturally sorted, at most ``_LISTED`` of them."""
    names = sorted(ids, key=natural_key)
    more = f", ... ({len(names)} in all)" if len(names) > _LISTED else ""
    return ", ".join(names[:_LISTED]) + more or "none"


_MSG_RE = re.compile(r"^(Warning|Error): (.*)$")
_TIME_RE = re.compile(r"time=(-?[0-9]+(?:\.[0-9]+)?)")


class EgoModel(enum.StrEnum):
    """Who drives ego: the co-simulation loop (``external``) or SUMO's own model (``sumo``)."""

    EXTERNAL = "external"
    SUMO = "sumo"


def _libsumo() -> ModuleType:
    """Import libsumo; its import-time notices (e.g. a pyarrow version note) go to stderr."""
    mod = sys.modules.get("libsumo")
    if mod is not None:
        return mod
    with contextlib.redirect_stdout(sys.stderr):
        import libsumo
    return libsumo


def sumo_binary(name: str = "sumo") -> Path:
    """Path of an executable (``sumo``, ``netconvert``, ``netgenerate``) of the installed SUMO."""
    import sumo

    return Path(sumo.SUMO_HOME) / "bin" / name


_PRECHECKED: set[tuple[str, tuple[float, ...]]] = set()
_PRECHECK_POLL_S = 0.05  # [s] how often the precheck looks for a signal
_PRECHECK_TIMEOUT_S = 120.0  # [s]


def _precheck(sumocfg: Path) -> None:
    """Load ``sumocfg`` in a ``sumo`` subprocess; :class:`ConfigError` if SUMO fails or crashes."""
    files = (sumocfg, *sumocfg_inputs(sumocfg))
    key = (str(sumocfg), tuple(f.stat().st_mtime for f in files))
    if key in _PRECHECKED:
        return
    binary = sumo_binary("sumo")
    env = {**os.environ, "SUMO_HOME": str(binary.parent.parent)}
    cmd = [str(binary), "-c", str(sumocfg), "--end", str(sumocfg_begin(sumocfg))]
    cmd += ["--no-step-log", "true", "--duration-log.disable", "true", "--no-warnings", "true"]
    try:
        proc = subprocess.Popen(
            cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env
        )
    except OSError as exc:
        raise ConfigError(f"cannot check {sumocfg.name} with {binary}: {exc}") from None
    waited = 0.0
    try:
        while True:  # in steps, so that SIGINT/SIGTERM (signals_deferred) stop it at once
            try:
                stdout, stderr = proc.communicate(timeout=_PRECHECK_POLL_S)
                break
            except subprocess.TimeoutExpired:
                waited += _PRECHECK_POLL_S
                if PENDING:
                    why = f"while SUMO checked {sumocfg.name}"
                    raise Interrupted(PENDING[0], why) from None
                if waited >= _PRECHECK_TIMEOUT_S:
                    raise ConfigError(
                        f"cannot check {sumocfg.name} with {binary}: it took more than "
                        f"{_PRECHECK_TIMEOUT_S:.0f} s"
                    ) from None
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    if proc.returncode != 0:
        text = stderr + stdout
        why = ""
        if "Error: " in text:
            why = " ".join(text[text.find("Error: ") + 7 :].split())
        elif proc.returncode < 0:
            why = f"SUMO crashed (signal {-proc.returncode}) loading it"
        raise ConfigError(f"SUMO cannot load {sumocfg.name}: {why or proc.returncode}")
    _PRECHECKED.add(key)


def sumocfg_end(sumocfg: Path) -> float | None:
    """The ``end`` time [s] of a ``.sumocfg``, or None if it sets none (or a negative one)."""
    try:
        root = ET.parse(sumocfg).getroot()
    except (OSError, ET.ParseError):
        return None
    node = next(root.iter("end"), None)
    try:
        end = float(node.get("value", "-1")) if node is not None else -1.0
    except ValueError:
        return None
    return end if end >= 0 and math.isfinite(end) else None


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text or type(exc).__name__


_SCENARIO = Option("scenario", str, "paper", help="a bundled scenario (bas-acc scenarios)")
_SUMO_CONFIG = Option("sumo_config", str, None, help="a .sumocfg of your own instead of a scenario")
_EGO = Option(
    "ego", str, None,
    help="the follower's id in the routes (default the scenario's); a list (a,b,c or a TOML "
    "list) controls each; 'all': every vehicle but a scripted lead",
)  # fmt: skip
_PENETRATION = Option(
    "penetration", float, None, minimum=0.0, maximum=1.0,
    help="control this fraction of the scenario's vehicles, chosen by the seed",
)  # fmt: skip
_PENETRATION_COUNT = Option(
    "penetration_count", int, None, minimum=0,
    help="control this many of the scenario's vehicles, chosen by the seed",
)  # fmt: skip
_BY_VTYPE = Option("controller_by_vtype", dict, None,
                   help="a controller per SUMO vType of the controlled vehicles, e.g. "
                        "{ego_acc = 'pidb', human = 'idm'}")  # fmt: skip


class _Routes(NamedTuple):
    """A config's vehicles in file order with their vType, and its vTypes."""

    vtype_of: dict[str, str]
    vtypes: frozenset[str]


@functools.lru_cache(maxsize=64)
def _routes(sumocfg: str) -> _Routes:
    """The vehicles (``vehicle``, ``trip``) of a ``.sumocfg``'s route files and their vTypes."""
    routes = read_routes(sumocfg_inputs(Path(sumocfg), kinds=("route-files", "additional-files")))
    return _Routes(routes.vtype_of, frozenset(routes.vtypes))


def _sumocfg_of(options: Mapping[str, Any]) -> Path:
    sumo_config = options.get("sumo_config")
    if sumo_config is not None:
        return Path(sumo_config).resolve()
    return load_scenario(options.get("scenario") or "paper").sumocfg.resolve()


def _scripted_lead(options: Mapping[str, Any], path: Path) -> str | None:
    """The scenario's lead if the world drives it (a speed profile), else None."""
    sc = scenario_for_config(path)
    return sc.lead_id if sc is not None and sc.lead_profile else None


def _candidates(options: Mapping[str, Any]) -> tuple[Path, list[str]]:
    """The vehicles a run may control: every one of the routes but a scripted lead."""
    path = _sumocfg_of(options)
    lead = _scripted_lead(options, path)
    ids = sorted((v for v in _routes(str(path)).vtype_of if v != lead), key=natural_key)
    return path, ids


def _penetration_k(options: Mapping[str, Any], n: int) -> int | None:
    """How many vehicles ``penetration``/``penetration_count`` control (None: neither)."""
    p, k = options.get("penetration"), options.get("penetration_count")
    if p is not None:
        return math.floor(p * n + 0.5)
    return k


def controlled_vehicles(options: Mapping[str, Any], seed: int) -> tuple[str, ...] | None:
    """The controlled vehicles of resolved sumo world ``options`` (None: one ego, today's).

    A list of ``ego`` as given; ``penetration`` P (or ``penetration_count`` k): k =
    round(P·N) of the N vehicles the run may control (all but a scripted lead), drawn
    by ``random.Random(seed)``, in natural id order.
    """
    ego = options.get("ego")
    if isinstance(ego, tuple):
        return ego
    _, ids = _candidates(options)
    k = _penetration_k(options, len(ids))
    if k is None:
        return None
    import random

    return tuple(sorted(random.Random(seed).sample(ids, k), key=natural_key))


def _ego_list(value: Any) -> tuple[str, ...] | str | None:
    """``ego`` as one id (str), a list (tuple), or ``"all"``."""
    if value is None:
        return None
    if isinstance(value, (list, tuple)):
        if not value:
            raise ConfigError("ego must name at least one vehicle, got ego=[]")
        if not all(isinstance(v, str) and v.strip() for v in value):
            raise ConfigError(f"ego must be vehicle ids (strings), got ego={list(value)!r}")
        return tuple(v.strip() for v in value)
    if not isinstance(value, str) or not value.strip():
        raise ConfigError(
            f"ego must be a non-empty string (a vehicle id) or a list of them, got ego={value!r}"
        )
    if "," in value:
        parts = [p.strip() for p in value.split(",")]
        if not all(parts):
            raise ConfigError(f"ego list must name a vehicle in every place, got ego={value!r}")
        return tuple(parts)
    return value.strip()


class SumoWorld(BaseWorld):
    """SUMO (libsumo) world: lead and traffic from a ``.sumocfg``, ego commanded each step.

    Parameters
    ----------
    config_path
        The ``.sumocfg``. Its folder's ``scenario.toml`` (if it names this config)
        supplies the scripted lead, whether collisions end the run and whether ego
        may change lanes, unless ``scenario`` is given.
    ego_id
        Ego's vehicle id in the routes (default: the scenario's, else ``"ego"``).
    dt
        Control period and SUMO step length [s].
    seed
        SUMO ``--seed`` (``None``: SUMO's fixed default seed, so still deterministic).
    extra_args
        More SUMO command-line arguments, appended last.
    step_method
        SUMO's position update: ``"ballistic"`` (default, x += (v_old + v_new)/2·dt, the
        trapezoid of the follower's continuous speed, so SUMO agrees with the analytic
        world to micrometres) or ``"euler"`` (SUMO's default, x += v_new·dt).
    ego_model
        ``"external"``: the loop commands ego's speed; ``"sumo"``: SUMO drives ego with
        vType ``ego_type`` (default ``"ego_acc"``, SUMO's ACC model; ``"ego_idm"``: IDM).
    ego_type
        vType to switch ego to after it departs (must be in the routes).
    leader_range
        Look-ahead for ``vehicle.getLeader`` [m] (SUMO also scans the rest of ego's lane).
    depart_timeout
        How long after its listed depart time ego may wait for insertion [s].
    max_depart_wait
        How much simulated time [s] :meth:`reset` may step from the config's begin
        to ego's listed depart (``None``: no limit but the config's ``end``). A depart
        past either is a :class:`ConfigError` here, before SUMO starts: ego could not
        depart in time, or the warm-up alone would be longer than the run.
    precheck
        Load the config once in a ``sumo`` subprocess first (cached per config and
        file times): SUMO 1.28 segfaults on some bad inputs (e.g. an empty ``<net/>``),
        which in-process would kill the run and its log.
    vehicles
        Several controlled vehicles instead of one ego (the world is then a
        :class:`~bas_acc.cosim.world.ManyWorld`; ``ego_id``, ``ego_model`` and ``ego_type``
        are not used). Empty: no controlled vehicle, SUMO drives all (the traffic alone).
        :meth:`reset` steps until every one of them has departed.
    vehicle_types
        Per vehicle of ``vehicles``: the vType SUMO's own model drives it with
        (``ego_acc``, ``ego_idm``), or ``None``: commanded by the loop (speed mode 0).
    """

    _open: ClassVar[SumoWorld | None] = None
    options = (_SCENARIO, _SUMO_CONFIG, _EGO, _PENETRATION, _PENETRATION_COUNT, _BY_VTYPE)
    simulator_models = frozenset(SUMO_MODEL_VTYPES)

    @classmethod
    def run_defaults(cls, given: Mapping[str, Any]) -> dict[str, Any]:
        """The scenario's duration, dt, v_d, τ_d and ego (nothing for a ``sumo_config``)."""
        if given.get("sumo_config") is not None:
            return {}
        scenario = named_scenario(given.get("scenario", "paper"))
        ego = given.get("ego")
        if ego is not None and ego == scenario.lead_id:
            raise ConfigError(
                f"ego must be the follower, not the scenario's lead, got ego={ego!r} "
                f"in scenario {scenario.name!r}"
            )
        fields = scenario_run_fields(scenario)
        if given.get("penetration") is not None or given.get("penetration_count") is not None:
            return fields  # the seed chooses the controlled vehicles
        return {**fields, "ego": scenario.ego_id}

    @classmethod
    def resolve_options(cls, options: dict[str, Any], run: RunConfig) -> dict[str, Any]:
        """A scenario (default ``paper``) or an existing ``.sumocfg``, not both; ego's id(s).

        ``ego`` a list, ``penetration`` or ``penetration_count`` control several
        vehicles (at most one of the three); each id must be a vehicle of the routes,
        listed once, not a scripted lead; ``controller_by_vtype`` maps vTypes of the
        routes to registered controllers.
        """
        raw = dict(options)
        ego = _ego_list(raw.pop("ego", None))
        raw.pop("controller_by_vtype", None)
        for key in ("penetration", "penetration_count"):
            if isinstance(raw.get(key), str):
                raw[key] = _number_text(key, raw[key])
        parsed = {o.name: None if raw.get(o.name) is None else o.parse(raw[o.name])
                  for o in cls.options if o.name in raw}  # fmt: skip
        scenario, sumo_config = parsed.get("scenario"), parsed.get("sumo_config")
        if sumo_config is None and scenario is None:
            scenario = "paper"
        if sumo_config is not None:
            if scenario is not None:
                raise ConfigError(
                    f"give scenario or sumo_config, not both, got scenario={scenario!r} and "
                    f"sumo_config={sumo_config!r}"
                )
            p = Path(sumo_config)
            if p.suffix != ".sumocfg" or not p.is_file():
                raise ConfigError(
                    f"sumo_config must be an existing .sumocfg file, got sumo_config='{p}'"
                )
        out: dict[str, Any] = {"scenario": scenario, "sumo_config": sumo_config}
        p, k = parsed.get("penetration"), parsed.get("penetration_count")
        many = [
            f"{n}={v!r}" for n, v in (("penetration", p), ("penetration_count", k)) if v is not None
        ]
        if isinstance(ego, tuple) and many or len(many) > 1:
            given = ([f"ego={list(ego)!r}"] if isinstance(ego, tuple) else []) + many
            raise ConfigError(
                "give one of ego (a list), penetration, penetration_count, got "
                + " and ".join(given)
            )
        if many:
            ego = None
        by_vtype = options.get("controller_by_vtype")
        if not (many or isinstance(ego, tuple) or ego == "all"):
            if by_vtype:
                raise ConfigError(
                    "controller_by_vtype needs several controlled vehicles (ego a list, "
                    f"penetration or penetration_count), got ego={ego or 'ego'!r}"
                )
            out["ego"] = ego or "ego"
            return out
        path, ids = _candidates(out)
        routes = _routes(str(path))
        if ego == "all":
            ego = tuple(ids)
        if isinstance(ego, tuple):
            known = routes.vtype_of
            for vid in ego:
                if vid not in known:
                    raise ConfigError(
                        f"ego {vid!r} is not a vehicle of {path.name} "
                        f"(vehicles: {_ids(list(known))})"
                    )
            twice = sorted({v for v in ego if ego.count(v) > 1}, key=natural_key)
            if twice:
                raise ConfigError(f"ego lists {twice[0]!r} twice, got ego={list(ego)!r}")
            lead = _scripted_lead(out, path)
            if lead in ego:
                raise ConfigError(
                    f"ego must be followers, not the scenario's scripted lead, got {lead!r} in "
                    f"ego={list(ego)!r}"
                )
            out["ego"] = ego
        elif k is not None and k > len(ids):
            raise ConfigError(
                f"penetration_count must be at most the {len(ids)} vehicles of {path.name} a "
                f"run may control, got penetration_count={k}"
            )
        out["penetration"], out["penetration_count"] = p, k
        if run.disturbances:
            raise ConfigError(
                "disturbances are not yet supported with several controlled vehicles, got "
                f"disturbances={list(run.disturbances)}"
            )
        if by_vtype is not None:
            out["controller_by_vtype"] = _check_by_vtype(cls, by_vtype, routes, path)
        return out

    @classmethod
    def controlled_count(cls, options: Mapping[str, Any]) -> int | None:
        """The length of an ``ego`` list, or the penetration's count (None: one ego)."""
        ego = options.get("ego")
        if isinstance(ego, tuple):
            return len(ego)
        if options.get("penetration") is None and options.get("penetration_count") is None:
            return None
        return _penetration_k(options, len(_candidates(options)[1]))

    @classmethod
    def from_config(cls, cfg: RunConfig, disturbance: Any = None) -> SumoWorld:
        """The run's scenario or ``.sumocfg``; SUMO drives ego for ``sumo-acc``, ``sumo-idm``.

        With several controlled vehicles (:func:`controlled_vehicles`), each is driven by
        SUMO's model where its controller (:func:`vehicle_controllers`) is one.
        """
        path = Path(cfg.sumo_config) if cfg.sumo_config else load_scenario(cfg.scenario).sumocfg
        vehicles = controlled_vehicles(cfg.world_options, cfg.seed)
        if vehicles is not None:
            from bas_acc.controllers import CONTROLLERS

            types = [
                SUMO_MODEL_VTYPES.get(getattr(CONTROLLERS.load(c), "simulator_model", "") or "")
                for c in vehicle_controllers(cfg, vehicles)
            ]
            return cls(path, vehicles=vehicles, vehicle_types=types, dt=cfg.dt, seed=cfg.seed,
                       max_depart_wait=cfg.duration)  # fmt: skip
        ego_type = SUMO_MODEL_VTYPES.get(cfg.simulator_model)
        return cls(
            path,
            ego_id=cfg.ego,
            dt=cfg.dt,
            seed=cfg.seed,
            ego_model=EgoModel.SUMO if ego_type else EgoModel.EXTERNAL,
            ego_type=ego_type,
            max_depart_wait=cfg.duration,  # an ego departing after the run would end is refused
        )

    def metadata(self) -> dict[str, Any]:
        """With several controlled vehicles: their ids (``vehicles``) and vTypes."""
        if not self.many:
            return {}
        routes = _routes(str(self.config_path))
        return {
            "vehicles": list(self.vehicles),
            "vehicle_vtypes": {v: routes.vtype_of.get(v) for v in self.vehicles},
        }

    def __init__(
        self,
        config_path: Path | str,
        *,
        ego_id: str | None = None,
        dt: float = 0.01,
        seed: int | None = None,
        extra_args: Sequence[str] = (),
        step_method: str = "ballistic",
        ego_model: EgoModel | str = EgoModel.EXTERNAL,
        ego_type: str | None = None,
        scenario: Scenario | None = None,
        leader_range: float = 1000.0,
        depart_timeout: float = 60.0,
        max_depart_wait: float | None = None,
        precheck: bool = True,
        vehicles: Sequence[str] | None = None,
        vehicle_types: Sequence[str | None] | None = None,
    ) -> None:
        path = Path(config_path)
        if not path.is_file():
            raise ConfigError(f"SUMO config not found: {path}")
        self.config_path = path.resolve()
        self.dt = check_positive("dt", dt)
        self.leader_range = check_positive("leader_range", leader_range)
        self.depart_timeout = check_positive("depart_timeout", depart_timeout)
        try:
            self.ego_model = EgoModel(ego_model)
        except ValueError:
            raise ConfigError(
                f"ego_model must be 'external' or 'sumo', got ego_model={ego_model!r}"
            ) from None
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
            raise ConfigError(f"seed must be an integer >= 0, got seed={seed!r}")
        self.seed = seed
        self.extra_args = tuple(str(a) for a in extra_args)
        if step_method not in ("ballistic", "euler"):
            raise ConfigError(
                f"step_method must be ballistic or euler, got step_method={step_method!r}"
            )
        self.step_method = step_method
        self.scenario = scenario if scenario is not None else scenario_for_config(self.config_path)
        default_ego = self.scenario.ego_id if self.scenario is not None else "ego"
        self.ego_id = ego_id if ego_id is not None else default_ego
        self.begin = sumocfg_begin(self.config_path)

        for needed in sumocfg_inputs(self.config_path):
            if not needed.is_file():
                raise ConfigError(f"{self.config_path.name} names a missing file: {needed}")
            try:
                for _ in ET.iterparse(needed):
                    pass
            except ET.ParseError as exc:
                raise ConfigError(f"malformed XML in {needed}: {exc}") from None
        route_files = sumocfg_inputs(self.config_path, kinds=("route-files", "additional-files"))
        routes = read_routes(route_files)
        self.end = sumocfg_end(self.config_path)
        self.many = vehicles is not None
        if self.many:
            self._check_vehicles(routes, vehicles, vehicle_types, max_depart_wait)  # type: ignore[arg-type]
            self.step = self._step_many  # type: ignore[method-assign]  # single: step() untouched
        else:
            if self.ego_id not in routes.vehicles:
                names = sorted(routes.vehicles)
                shown = ", ".join(names[:12]) + (", ..." if len(names) > 12 else "")
                flows = f"; flows: {', '.join(routes.flows)}" if routes.flows else ""
                raise ConfigError(
                    f"ego {self.ego_id!r} is not in the routes of {self.config_path.name} "
                    f"(vehicles: {shown or 'none'}{flows})"
                )
            listed = routes.vehicles[self.ego_id]
            self.ego_depart = listed if listed is not None else self.begin
            self._check_depart(max_depart_wait)
            if ego_type is None and self.ego_model is EgoModel.SUMO:
                ego_type = "ego_acc"
            if ego_type is not None and ego_type not in routes.vtypes:
                raise ConfigError(
                    f"ego_type {ego_type!r} is not a vType in the routes of "
                    f"{self.config_path.name} "
                    f"(vTypes: {', '.join(sorted(routes.vtypes))})"
                )
            self.ego_type = ego_type
            self.vehicles = (self.ego_id,)
        if precheck:
            _precheck(self.config_path)

        sc = self.scenario
        self.lead_id = sc.lead_id if sc is not None else None
        self._profile = sc.lead_profile if sc is not None else ()
        self.collision_ends = sc.collision_ends if sc is not None else True
        self.ego_lane_change = sc.ego_lane_change if sc is not None else False

        self._ls: Any = None
        self._logdir: Path | None = None
        self._log: Any = None
        self._snap: WorldSnapshot | None = None
        self.ego_length = math.nan  # [m], known after reset
        self.ego_min_gap = math.nan  # [m], known after reset
        self.messages: list[WorldEvent] = []  # every SUMO warning/error read so far
        self.warning_count = 0
        self._seen_collisions: set[tuple[str, str]] = set()

    def _check_depart(
        self, max_depart_wait: float | None, ego: str | None = None, depart: float | None = None
    ) -> None:
        """Refuse an ego that departs after the config's end, or later than the run allows."""
        name = self.config_path.name
        ego = self.ego_id if ego is None else ego
        depart = self.ego_depart if depart is None else depart
        if self.end is not None and self.end > self.begin and depart >= self.end:
            raise ConfigError(
                f"ego {ego!r} departs at t={depart:g} s, not before the end of {name} "
                f"(end={self.end:g} s): it would never drive; give it a depart in "
                f"[{self.begin:g}, {self.end:g}) s"
            )
        if max_depart_wait is not None and depart - self.begin > max_depart_wait:
            raise ConfigError(
                f"ego {ego!r} departs at t={depart:g} s, {depart - self.begin:g} s after the "
                f"begin of {name} (begin={self.begin:g} s): more than the {max_depart_wait:g} s "
                "allowed to step before it (the run's duration); give it an earlier depart "
                "or a later begin"
            )

    def _check_vehicles(
        self,
        routes: Any,
        vehicles: Sequence[str],
        types: Sequence[str | None] | None,
        max_depart_wait: float | None,
    ) -> None:
        """The controlled vehicles: distinct ids of the routes, not the lead; their vTypes."""
        name = self.config_path.name
        if isinstance(vehicles, str):
            vehicles = [vehicles]
        vehicles = tuple(vehicles)
        listed = _ids(list(routes.vehicles))
        for vid in vehicles:
            if not isinstance(vid, str) or vid not in routes.vehicles:
                raise ConfigError(f"ego {vid!r} is not a vehicle of {name} (vehicles: {listed})")
        twice = sorted({v for v in vehicles if vehicles.count(v) > 1})
        if twice:
            raise ConfigError(f"ego lists {twice[0]!r} twice, got ego={list(vehicles)}")
        lead = self.scenario.lead_id if self.scenario is not None else None
        if lead is not None and lead in vehicles and self.scenario.lead_profile:  # type: ignore[union-attr]
            raise ConfigError(
                f"ego must be followers, not the scenario's scripted lead, got {lead!r} in "
                f"ego={list(vehicles)}"
            )
        types = tuple(types) if types is not None else (None,) * len(vehicles)
        if len(types) != len(vehicles):
            raise ConfigError(
                f"vehicle_types must give one vType (or None) per vehicle ({len(vehicles)}), "
                f"got {len(types)}"
            )
        for vid, vtype in zip(vehicles, types, strict=True):
            if vtype is not None and vtype not in routes.vtypes:
                raise ConfigError(
                    f"vType {vtype!r} for {vid!r} is not a vType in the routes of {name} "
                    f"(vTypes: {', '.join(sorted(routes.vtypes))})"
                )
            depart = routes.vehicles[vid]
            self._check_depart(max_depart_wait, vid, depart if depart is not None else self.begin)
        self.vehicles = vehicles
        self.vehicle_types = types
        departs = [routes.vehicles[v] for v in vehicles]
        self.ego_id = vehicles[0] if vehicles else ""
        self.ego_depart = max((d for d in departs if d is not None), default=self.begin)
        self.ego_type = None

    # ------------------------------------------------------------------ lifecycle

    def attachments(self) -> list[Path]:
        """The scenario's files (``scenario.toml``, ``.sumocfg``, its inputs), else the config."""
        sc = self.scenario
        if sc is not None and sc.sumocfg.resolve() == self.config_path:
            return list(sc.files)
        return [self.config_path]

    @property
    def is_open(self) -> bool:
        """Whether this world holds the process's libsumo simulation."""
        return SumoWorld._open is self

    def sumo_args(self, seed: int | None = None) -> list[str]:
        """The SUMO command line this world starts (without the error-log path)."""
        args = [
            "sumo",
            "-c", str(self.config_path),
            "--step-length", repr(self.dt),
            "--collision.action", "warn",
            "--collision.mingap-factor", "0",
            "--time-to-teleport", "-1",
            "--no-step-log", "true",
            "--duration-log.disable", "true",
            "--no-warnings", "true",
            "--step-method.ballistic", "true" if self.step_method == "ballistic" else "false",
        ]  # fmt: skip
        seed = self.seed if seed is None else seed
        if seed is not None:
            args += ["--seed", str(seed)]
        return args + list(self.extra_args)

    def _start(self, seed: int | None) -> None:
        other = SumoWorld._open
        if other is not None and other is not self:
            raise WorldFatalError(
                f"libsumo runs one simulation per process and {other.config_path.name} is open; "
                "close() that world first"
            )
        ls = _libsumo()
        if other is None and ls.isLoaded():
            raise WorldFatalError(
                "libsumo already has a simulation loaded in this process (not by a SumoWorld)"
            )
        self._logdir = Path(tempfile.mkdtemp(prefix="bas_acc_sumo_"))
        log_path = self._logdir / "sumo-messages.log"
        log_path.touch()
        try:
            ls.start([*self.sumo_args(seed), "--error-log", str(log_path)])
        except BaseException as exc:  # libsumo raises TraCIException / FatalTraCIError
            with contextlib.suppress(Exception):
                ls.close()
            text = log_path.read_text(errors="replace")
            shutil.rmtree(self._logdir, ignore_errors=True)
            self._logdir = None
            if not isinstance(exc, Exception):  # Ctrl-C: cleaned up, on its way
                raise
            first_error = text[text.find("Error: ") :] if "Error: " in text else ""
            why = " ".join(first_error.split("Error: ", 2)[1].split()) if first_error else ""
            if not why:
                why = _one_line(exc)
                if why == "Process Error":
                    why += " (SUMO wrote the reason to stderr)"
            raise WorldError(f"SUMO failed to start {self.config_path.name}: {why}") from None
        SumoWorld._open = self
        self._ls = ls
        self._log = log_path.open(encoding="utf-8", errors="replace")

    def reset(self, *, seed: int | None = None) -> WorldSnapshot:
        """(Re)start SUMO, step until ego is in the network and return the first snapshot.

        ``seed`` overrides the constructor's seed for this run (SUMO ``--seed``).
        Raises :class:`WorldError` if ego is not inserted within ``depart_timeout``
        seconds of its listed depart time.
        """
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
            raise ConfigError(f"seed must be an integer >= 0, got seed={seed!r}")
        self.close()
        self._snap = None
        self._start(seed)
        ls = self._ls
        v, sim = ls.vehicle, ls.simulation
        ego, lead = self.ego_id, self.lead_id
        deadline = self.ego_depart + self.depart_timeout
        if self.end is not None and self.end > self.begin:
            deadline = min(deadline, self.end)
        stopping = PENDING  # SIGINT/SIGTERM under signals_deferred(): stop stepping
        waiting = set(self.vehicles)  # steps until every controlled vehicle has departed
        self._lead_in_net = False
        self._lead_v_set: float | None = None
        self._scripting = bool(self._profile)  # False once a constant profile has been set
        self._seen_collisions = set()
        self.messages = []
        self.warning_count = 0
        while True:
            self._command_lead(sim.getTime() + self.dt)
            ls.simulationStep()
            departed = sim.getDepartedIDList()
            if lead is not None and lead in departed:
                self._lead_in_net = True
                if self._profile:
                    v.setSpeedMode(lead, 0)
                    self._command_lead(sim.getTime() + self.dt)
            waiting.difference_update(departed)
            if not waiting:
                break
            if stopping:
                break
            if sim.getTime() > deadline + 1e-9:
                t = sim.getTime()
                self.close()
                limit = (
                    f"the end of {self.config_path.name}"
                    if deadline == self.end
                    else f"listed depart {self.ego_depart:.2f} s + depart_timeout "
                    f"{self.depart_timeout:.0f} s"
                )
                ego = ", ".join(repr(v) for v in sorted(waiting, key=natural_key))
                raise WorldError(
                    f"ego {ego} did not depart by t={t:.2f} s ({limit}); "
                    "its insertion is blocked or its route is invalid"
                )
        if stopping:  # a signal while SUMO started: no run, nothing left behind
            self.close()
            raise Interrupted(stopping[0], "while SUMO was starting (no log written)")
        if self.many:
            return self._reset_many()
        if self.ego_model is EgoModel.SUMO:
            v.setType(ego, self.ego_type)
        elif self.ego_type is not None:
            v.setType(ego, self.ego_type)
        if self.ego_model is EgoModel.EXTERNAL:
            v.setSpeedMode(ego, 0)
        if not self.ego_lane_change:
            v.setLaneChangeMode(ego, 0)
        self.ego_length = v.getLength(ego)
        self.ego_min_gap = v.getMinGap(ego)
        self._x0 = v.getLanePosition(ego) - v.getDistance(ego)
        self._commanded = False
        self._external = self.ego_model is EgoModel.EXTERNAL
        # libsumo's public API, bound once. Calling the SWIG functions behind it instead
        # (``_libsumo.vehicle_getSpeed``) saved 1.7 k of 186 k instructions per step, 0.7 %
        # of a logged 300-s paper run (``python bench/tricks.py --only sumo --instructions``,
        # 2026-12-16), so the trick was dropped.
        self._bind_libsumo()
        self._move_to = v.moveTo
        self._mirrored: dict[str, float] = {}  # mirrored vehicle id -> its last speed
        self._lead_pending = lead is not None and not self._lead_in_net
        self._steps = 0
        self._poll_every = max(1, int(round(1.0 / self.dt)))
        self._snap = self._measure(None)
        self._poll_messages()
        return self._snap

    def _bind_libsumo(self) -> None:
        """Bind the libsumo functions the step calls, once (single and many egos)."""
        v, sim = self._ls.vehicle, self._ls.simulation
        self._get_leader = v.getLeader
        self._get_speed = v.getSpeed
        self._get_accel = v.getAcceleration
        self._get_distance = v.getDistance
        self._set_speed = v.setSpeed
        self._sim_step = sim.step
        self._sim_time = sim.getTime
        self._colliding = sim.getCollidingVehiclesNumber
        self._arrived_number = sim.getArrivedNumber
        self._arrived_ids = sim.getArrivedIDList

    # ------------------------------------------------------------- many controlled vehicles

    def _reset_many(self) -> WorldSnapshot:
        """After every controlled vehicle departed: hand each to the loop or to its vType."""
        ls = self._ls
        v, sim = ls.vehicle, ls.simulation
        self._external = [t is None for t in self.vehicle_types]
        for vid, vtype in zip(self.vehicles, self.vehicle_types, strict=True):
            if vtype is not None:
                v.setType(vid, vtype)
            else:
                v.setSpeedMode(vid, 0)
            if not self.ego_lane_change:
                v.setLaneChangeMode(vid, 0)
        self._index = {vid: i for i, vid in enumerate(self.vehicles)}
        self._min_gaps = [v.getMinGap(vid) for vid in self.vehicles]
        self._x0s = [v.getLanePosition(vid) - v.getDistance(vid) for vid in self.vehicles]
        self._commanded_many = [False] * len(self.vehicles)
        self.ego_length = v.getLength(self.ego_id) if self.vehicles else math.nan
        self.ego_min_gap = self._min_gaps[0] if self.vehicles else math.nan
        self._bind_libsumo()
        self._lead_pending = self.lead_id is not None and not self._lead_in_net
        self._steps = 0
        self._poll_every = max(1, int(round(1.0 / self.dt)))
        t = sim.getTime()
        self._snap = WorldSnapshot(t, _NAN, _NAN, _NAN, None, None, None)
        self._snaps: tuple[WorldSnapshot, ...] = self._measure_many(t, (), {})
        self._poll_messages()
        return self._snap

    def observe_vehicles(self) -> tuple[WorldSnapshot, ...]:
        """One snapshot per controlled vehicle (``vehicles`` order), measured after the step."""
        if self._snap is None:
            raise WorldError("SumoWorld is not running: call reset() first")
        return self._snaps

    def apply_vehicles(self, states: list[FollowerState | None]) -> None:
        """Command each external vehicle's speed for the next step; ``None``: SUMO drives it."""
        set_speed = self._set_speed
        snaps = self._snaps
        for i, state in enumerate(states):
            if snaps[i].ended is not None:
                continue
            vid = self.vehicles[i]
            if state is None:
                if self._commanded_many[i]:
                    set_speed(vid, -1.0)
                    self._commanded_many[i] = False
                continue
            if not self._external[i]:
                raise WorldError(f"SUMO's own model drives {vid!r}: apply None for it")
            speed = state.v
            if not math.isfinite(speed):
                raise WorldError(f"commanded speed of {vid!r} must be finite, got v={speed!r}")
            try:
                set_speed(vid, speed if speed >= 0.0 else 0.0)
            except Exception as exc:  # noqa: BLE001 - it left between step() and apply()
                raise WorldError(f"cannot command {vid!r}: {_one_line(exc)}") from None
            self._commanded_many[i] = True

    def _step_many(self) -> list[WorldEvent]:
        """:meth:`step` with several controlled vehicles: events carry ``vehicle``."""
        failed = self._advance()
        if failed is not None:
            return failed
        events: list[WorldEvent] = []
        ended: str | None = None
        collided: set[str] = set()
        if self._colliding():
            ended = self._collisions_many(events, collided)
        gone: dict[str, str] = {}
        if self._arrived_number():
            for vid in self._arrived_ids():
                if vid in self._index:
                    gone[vid] = "ego_arrived"
                elif vid == self.lead_id:
                    self._lead_in_net = False
        t = self._sim_time()
        self._snap = WorldSnapshot(t, _NAN, _NAN, _NAN, None, None, ended)
        old = self._snaps
        self._snaps = new = self._measure_many(t, old, gone)
        for i, (a, b) in enumerate(zip(old, new, strict=True)):
            if b.ended is not None and a.ended is not None:
                continue
            a_id = a.lead.id if a.lead is not None else None
            b_id = b.lead.id if b.lead is not None else None
            if a_id != b_id and b.ended is None:
                events.append(WorldEvent(t, "lead_changed", {
                    "vehicle": self.vehicles[i], "old_id": a_id, "new_id": b_id,
                    "old_gap": a.D, "new_gap": b.D}))  # fmt: skip
        if self._steps % self._poll_every == 0:
            events.extend(self._poll_messages())
        return events

    def _measure_many(
        self, t: float, prev: Sequence[WorldSnapshot], gone: Mapping[str, str]
    ) -> tuple[WorldSnapshot, ...]:
        """Each controlled vehicle and its leader, as :meth:`_measure` reads ego's."""
        get_speed, get_leader, get_distance = self._get_speed, self._get_leader, self._get_distance
        dt, rng = self.dt, self.leader_range
        new = tuple.__new__  # the named tuples without their Python-level __new__
        speeds: dict[str, float] = {}  # this pass's speeds, by id (a leader read once)
        out = []
        for i, vid in enumerate(self.vehicles):
            p = prev[i] if prev else None
            if p is not None and p.ended is not None:  # gone: stays gone
                out.append(p)
                continue
            why = gone.get(vid)
            if why is not None and p is not None:
                out.append(WorldSnapshot(t, p.ego_x, p.ego_v, p.ego_a, None, None, why))
                continue
            try:
                v = get_speed(vid)
                x = self._x0s[i] + get_distance(vid)
                leader = get_leader(vid, rng)
            except Exception:  # noqa: BLE001 - removed, teleported
                if p is None:
                    raise WorldError(f"{vid!r} left the simulation at t={t:.2f} s") from None
                out.append(WorldSnapshot(t, p.ego_x, p.ego_v, p.ego_a, None, None, "ego_left"))
                continue
            speeds[vid] = v
            a = (v - p.ego_v) / dt if p is not None else self._get_accel(vid)
            if leader is None or not leader[0]:
                out.append(new(WorldSnapshot, (t, x, v, a, None, None, None)))
                continue
            lid, gap = leader
            D = gap + self._min_gaps[i]
            lv = speeds.get(lid)  # a controlled leader was read in this pass
            if lv is None:
                lv = get_speed(lid)
            old = p.lead if p is not None else None
            la = (lv - old.v) / dt if old is not None and old.id == lid else self._get_accel(lid)
            lead = new(LeadSnapshot, (lid, x + D, lv, la))
            out.append(new(WorldSnapshot, (t, x, v, a, lead, D, None)))
        return tuple(out)

    def _collisions_many(self, events: list[WorldEvent], collided: set[str]) -> str | None:
        """SUMO's collisions, each with ``vehicle`` (the controlled one in it, collider first)."""
        ended = None
        t = self._sim_time()
        for c in self._ls.simulation.getCollisions():
            key = (c.collider, c.victim)
            if key in self._seen_collisions:
                continue
            self._seen_collisions.add(key)
            detail = {
                "collider": c.collider, "victim": c.victim, "type": c.type, "lane": c.lane,
                "pos": c.pos, "collider_speed": c.colliderSpeed, "victim_speed": c.victimSpeed,
            }  # fmt: skip
            mine = next((vid for vid in key if vid in self._index), None)
            if mine is not None:
                detail["vehicle"] = mine
                collided.add(mine)
                if self.collision_ends:
                    ended = "collision"
            events.append(WorldEvent(t, "collision", detail))
        return ended

    # ------------------------------------------------------------- mirrored vehicles
    def mirror_vehicle(
        self, vid: str, lane: int, x_front: float, v: float, length: float, *,
        edge: str = "road", route: str = "r_road", vtype: str = "hw_vehicle",
    ) -> None:  # fmt: skip
        """Place ``vid`` so that after the next :meth:`step` it is where another simulator has it.

        It is then on lane ``lane`` of ``edge`` with its front bumper at ``x_front`` [m]
        and speed ``v`` [m/s]. It is added first if needed (``moveTo`` inserts it at once,
        without SUMO's insertion checks), with speed checks and lane changes off. The
        position put now is one step back along SUMO's own update: ``v·dt`` (Euler) or
        ``(v_prev + v)/2·dt`` (ballistic).
        """
        veh = self._ls.vehicle
        v_prev = self._mirrored.get(vid)
        if v_prev is None:
            veh.add(vid, route, vtype, depart="now", departLane=str(lane),
                    departPos="0", departSpeed=repr(max(v, 0.0)))  # fmt: skip
            v_prev = max(v, 0.0)
        if self.step_method == "ballistic":
            pos = x_front - 0.5 * (v_prev + v) * self.dt
        else:
            pos = x_front - v * self.dt
        self._move_to(vid, f"{edge}_{lane}", pos)
        if vid not in self._mirrored:
            veh.setSpeedMode(vid, 0)
            veh.setLaneChangeMode(vid, 0)
            if abs(veh.getLength(vid) - length) > 1e-9:
                veh.setLength(vid, length)
        self._set_speed(vid, v)
        self._mirrored[vid] = v

    def remove_vehicle(self, vid: str) -> None:
        """Take a mirrored vehicle out of SUMO at once."""
        if self._mirrored.pop(vid, None) is not None:
            self._ls.vehicle.remove(vid)

    def remeasure(self) -> WorldSnapshot:
        """Re-read the current snapshot (after placing vehicles without stepping)."""
        self._snap = self._measure(None)
        return self._snap

    def close(self) -> None:
        """End the simulation and release libsumo; safe to call twice."""
        if SumoWorld._open is self:
            SumoWorld._open = None
            try:
                self._ls.close()
            except Exception:  # noqa: BLE001 - closing a broken simulation must not raise
                pass
            self._poll_messages()
        if self._log is not None:
            self._log.close()
            self._log = None
        if self._logdir is not None:
            shutil.rmtree(self._logdir, ignore_errors=True)
            self._logdir = None

    def __enter__(self) -> SumoWorld:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        with contextlib.suppress(Exception):
            self.close()

    # ------------------------------------------------------------------ stepping

    def observe(self) -> WorldSnapshot:
        """The snapshot measured after the last :meth:`reset` or :meth:`step`."""
        if self._snap is None:
            raise WorldError("SumoWorld is not running: call reset() first")
        return self._snap

    def apply(self, follower: FollowerState | None) -> None:
        """Command ego to ``follower.v`` [m/s] for the next step; ``None`` lets SUMO drive it.

        Only the speed is applied; SUMO advances ego's position by ``v·dt``.
        """
        if follower is None:
            if self._commanded:
                self._set_speed(self.ego_id, -1.0)  # hand control back to SUMO's model
                self._commanded = False
            return
        speed = follower.v
        if self._external and 0.0 <= speed < _INF:
            try:
                self._set_speed(self.ego_id, speed)
            except Exception as exc:  # noqa: BLE001 - ego left between step() and apply()
                raise WorldError(f"cannot command ego {self.ego_id!r}: {_one_line(exc)}") from None
            self._commanded = True
            return
        if SumoWorld._open is not self:
            raise WorldError("SumoWorld is not running: call reset() first")
        if not self._external:
            raise WorldError("ego_model='sumo' drives ego itself: call apply(None)")
        if not math.isfinite(speed):
            raise WorldError(f"commanded ego speed must be finite, got v={speed!r}")
        self._set_speed(self.ego_id, 0.0)  # a negative speed: stop (SUMO reads v < 0 as "resume")
        self._commanded = True

    def traffic(self) -> TrafficSnapshot:
        """Every vehicle in SUMO's network now (ego and mirrored ones included): ids, speeds."""
        if SumoWorld._open is not self:
            raise WorldError("SumoWorld is not running: call reset() first")
        ids = self._ls.vehicle.getIDList()
        get_speed = self._get_speed
        return TrafficSnapshot(ids, tuple(map(get_speed, ids)))

    def _look_for_lead(self) -> None:
        vehicle = self._ls.vehicle
        if self.lead_id in vehicle.getIDList():
            self._lead_in_net = True
            self._lead_pending = False
            if self._profile:
                vehicle.setSpeedMode(self.lead_id, 0)

    def _command_lead(self, t_next: float) -> None:
        """Set the scripted lead's speed for the step ending at ``t_next`` (when it changes)."""
        if not (self._scripting and self._lead_in_net):
            return
        v = self.scenario.lead_speed_at(t_next - self.begin)  # type: ignore[union-attr]
        if v != self._lead_v_set:
            self._ls.vehicle.setSpeed(self.lead_id, v)  # holds until set again
            self._lead_v_set = v
        if len(self._profile) == 1:
            self._scripting = False

    def _advance(self) -> list[WorldEvent] | None:
        """SUMO's step of :meth:`step` (one or several egos): checks, the lead, ``simulationStep``.

        Returns the ``error`` event if SUMO failed (the world then ends, ``sumo_error``),
        else None.
        """
        prev = self._snap
        if prev is None or SumoWorld._open is not self:
            raise WorldError("SumoWorld is not running: call reset() first")
        if prev.ended is not None:
            raise WorldError(f"the world has ended ({prev.ended}); reset() to run again")
        if self._lead_pending:  # the named lead departs after ego
            self._look_for_lead()
        if self._scripting:
            self._command_lead(prev.t + self.dt)
        try:
            self._sim_step()
        except Exception as exc:  # noqa: BLE001 - SUMO reports its errors as exceptions
            t = self._sim_time()
            self._snap = prev._replace(t=t, ended="sumo_error")
            return [WorldEvent(t, "error", {"message": _one_line(exc), "source": "sumo"})]
        self._steps += 1
        return None

    def step(self) -> list[WorldEvent]:
        """Advance SUMO by ``dt`` and return this step's events."""
        prev = self._snap  # the step before: lead_changed compares against it
        failed = self._advance()
        if failed is not None:
            return failed
        events: list[WorldEvent] = []
        ended: str | None = None
        if self._colliding():
            ended = self._collisions(events)
        if self._arrived_number():
            arrived = self._arrived_ids()
            if self.ego_id in arrived:
                ended = ended or "ego_arrived"
            elif self.lead_id is not None and self.lead_id in arrived:
                self._lead_in_net = False
                ended = ended or "lead_arrived"
        self._snap = snap = self._measure(ended)
        old, new = prev.lead, snap.lead
        if (old.id if old else None) != (new.id if new else None):
            events.append(
                WorldEvent(
                    snap.t,
                    "lead_changed",
                    {
                        "old_id": old.id if old else None,
                        "new_id": new.id if new else None,
                        "old_gap": prev.D,
                        "new_gap": snap.D,
                    },
                )
            )
        if self._steps % self._poll_every == 0:
            events.extend(self._poll_messages())
        return events

    def _measure(self, ended: str | None) -> WorldSnapshot:
        """Read ego and its leader from SUMO.

        Accelerations are SUMO's own definition, ``(v − v_prev)/dt`` (what
        ``vehicle.getAcceleration`` returns), computed from the speeds of the last
        step when the vehicle is the same, to spare two libsumo calls per step.
        """
        ego = self.ego_id
        t = self._sim_time()
        get_speed = self._get_speed
        prev = self._snap
        try:
            v = get_speed(ego)
            x = self._x0 + self._get_distance(ego)
            leader = self._get_leader(ego, self.leader_range)
            if leader is not None and not leader[0]:  # None or ("", -1.0), by a legacy flag
                leader = None
        except Exception:  # noqa: BLE001 - ego is gone (arrived, removed, teleported)
            if prev is None:
                raise WorldError(f"ego {ego!r} left the simulation at t={t:.2f} s") from None
            return WorldSnapshot(
                t, prev.ego_x, prev.ego_v, prev.ego_a, None, None, ended or "ego_left"
            )
        if prev is None:
            a = self._get_accel(ego)
        else:
            a = (v - prev.ego_v) / self.dt
        if leader is None:
            return WorldSnapshot(t, x, v, a, None, None, ended)
        lid, gap = leader
        D = gap + self.ego_min_gap
        lv = get_speed(lid)
        old = prev.lead if prev is not None else None
        la = (lv - old.v) / self.dt if old is not None and old.id == lid else self._get_accel(lid)
        return WorldSnapshot(t, x, v, a, LeadSnapshot(lid, x + D, lv, la), D, ended)

    def _collisions(self, events: list[WorldEvent]) -> str | None:
        ended = None
        t = self._sim_time()
        for c in self._ls.simulation.getCollisions():
            key = (c.collider, c.victim)
            if key in self._seen_collisions:
                continue
            self._seen_collisions.add(key)
            events.append(
                WorldEvent(
                    t,
                    "collision",
                    {
                        "collider": c.collider,
                        "victim": c.victim,
                        "type": c.type,
                        "lane": c.lane,
                        "pos": c.pos,
                        "collider_speed": c.colliderSpeed,
                        "victim_speed": c.victimSpeed,
                    },
                )
            )
            if self.collision_ends and self.ego_id in key:
                ended = "collision"
        return ended

    def _poll_messages(self) -> list[WorldEvent]:
        """SUMO's warnings and errors written since the last poll, as one-line events.

        SUMO buffers its ``--error-log``; messages may arrive late, so each event
        carries the ``time=`` SUMO wrote into it when there is one.
        """
        if self._log is None:
            return []
        text = self._log.read()
        if not text:
            return []
        out: list[WorldEvent] = []
        now = self._snap.t if self._snap is not None else self.begin
        for line in text.splitlines():
            m = _MSG_RE.match(line.strip())
            if m is None:
                continue
            kind, msg = m.group(1).lower(), m.group(2)
            if "; collision with " in msg:
                continue  # reported as a collision event from simulation.getCollisions
            tm = _TIME_RE.search(msg)
            t = float(tm.group(1)) if tm else now
            if kind == "warning":
                self.warning_count += 1
            ev = WorldEvent(t, kind, {"message": msg, "source": "sumo"})
            self.messages.append(ev)
            out.append(ev)
        return out


def _number_text(name: str, text: str) -> object:
    """A number written as text (``--penetration 0.5``), else the text (refused by the Option)."""
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            continue
    return text


def vehicle_controllers(cfg: RunConfig, vehicles: Sequence[str]) -> list[str]:
    """The controller of each controlled vehicle, by ``controller_by_vtype``, else ``controller``.

    A vehicle whose vType is in the table gets that controller; the others ``controller``
    (one name for all, or a list by position).
    """
    names = cfg.controllers
    by_vtype = cfg.world_option("controller_by_vtype") or {}
    vtype_of = _routes(str(_sumocfg_of(cfg.world_options))).vtype_of
    out = []
    for i, vid in enumerate(vehicles):
        chosen = by_vtype.get(vtype_of.get(vid))
        out.append(chosen or (names[i] if len(names) == len(vehicles) else names[0]))
    return out


def _check_by_vtype(cls: Any, table: Any, routes: _Routes, path: Path) -> dict[str, str]:
    """``controller_by_vtype``: vTypes of the routes → registered controllers SUMO can host."""
    from bas_acc.config import _controller_name
    from bas_acc.controllers import CONTROLLERS

    if isinstance(table, str):  # the command line's form: vtype=controller,vtype=controller
        pairs = [p.partition("=") for p in table.split(",")]
        if not all(k.strip() and eq and v.strip() for k, eq, v in pairs):
            raise ConfigError(
                "controller_by_vtype must be VTYPE=CONTROLLER,... (or a TOML table), "
                f"got controller_by_vtype={table!r}"
            )
        table = {k.strip(): v.strip() for k, _, v in pairs}
    if not isinstance(table, Mapping) or not table:
        raise ConfigError(
            "controller_by_vtype must be a table vType = controller, got "
            f"controller_by_vtype={table!r}"
        )
    out = {}
    for vtype, name in table.items():
        if vtype not in routes.vtypes:
            raise ConfigError(
                f"controller_by_vtype names vType {vtype!r}, not a vType of {path.name} "
                f"(vTypes: {', '.join(sorted(routes.vtypes))})"
            )
        if not isinstance(name, str) or "," in name:
            raise ConfigError(
                f"controller_by_vtype must map each vType to one controller, got {vtype}={name!r}"
            )
        name = _controller_name(name)
        model = getattr(CONTROLLERS.load(name), "simulator_model", "") or ""
        vtype_needed = SUMO_MODEL_VTYPES.get(model)
        if model and (model not in cls.simulator_models or vtype_needed not in routes.vtypes):
            raise ConfigError(
                f"controller_by_vtype {vtype}={name}: SUMO's model {model} needs vType "
                f"{vtype_needed!r} in {path.name}"
            )
        out[vtype] = name
    return out
