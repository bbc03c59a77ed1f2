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

The libsumo session and the per-vehicle reads and writes are in
:mod:`bas_acc.cosim.sumo.binding` (the only module that imports libsumo), the run
options in :mod:`bas_acc.cosim.sumo.options`, the checks of a config before SUMO starts
in :mod:`bas_acc.cosim.sumo.checks`. Collisions come from ``simulation.getCollisions``
(``--collision.action warn``, ``--collision.mingap-factor 0``: only bumpers touching
count, not a gap below minGap, which is SUMO's default). libsumo holds one simulation
per process: a second world started while one is open raises :class:`WorldFatalError`;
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
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from bas_acc.cosim.scenarios import (
    Scenario,
    load_scenario,
    read_routes,
    scenario_for_config,
    sumocfg_begin,
    sumocfg_inputs,
)
from bas_acc.cosim.sumo.binding import SumoBinding
from bas_acc.cosim.sumo.checks import (
    _one_line,
    _precheck,
    _routes,
    check_depart,
    check_inputs,
    sumocfg_end,
)
from bas_acc.cosim.sumo.options import (
    OPTIONS,
    SUMO_MODEL_VTYPES,
    EgoModel,
    _ids,
    controlled_vehicles,
    natural_key,
    vehicle_controllers,
)
from bas_acc.cosim.sumo.options import controlled_count as _controlled_count
from bas_acc.cosim.sumo.options import resolve_options as _resolve_options
from bas_acc.cosim.sumo.options import run_defaults as _run_defaults
from bas_acc.cosim.world import BaseWorld, WorldEvent, WorldSnapshot
from bas_acc.errors import ConfigError, WorldError, check_positive
from bas_acc.interrupt import PENDING, Interrupted

if TYPE_CHECKING:
    from bas_acc.config import RunConfig

__all__ = ["SumoWorld"]

_NAN = math.nan


class SumoWorld(SumoBinding, BaseWorld):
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

    options = OPTIONS
    simulator_models = frozenset(SUMO_MODEL_VTYPES)

    @classmethod
    def run_defaults(cls, given: Mapping[str, Any]) -> dict[str, Any]:
        """The scenario's duration, dt, v_d, τ_d and ego (nothing for a ``sumo_config``)."""
        return _run_defaults(given)

    @classmethod
    def resolve_options(cls, options: dict[str, Any], run: RunConfig) -> dict[str, Any]:
        """A scenario (default ``paper``) or an existing ``.sumocfg``, not both; ego's id(s).

        See :func:`bas_acc.cosim.sumo.options.resolve_options`.
        """
        return _resolve_options(cls, options, run)

    @classmethod
    def controlled_count(cls, options: Mapping[str, Any]) -> int | None:
        """The length of an ``ego`` list, or the penetration's count (None: one ego)."""
        return _controlled_count(options)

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

        check_inputs(self.config_path)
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
            check_depart(self.config_path.name, self.begin, self.end, self.ego_id,
                         self.ego_depart, max_depart_wait)  # fmt: skip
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
            check_depart(name, self.begin, self.end, vid,
                         depart if depart is not None else self.begin, max_depart_wait)  # fmt: skip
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

    def _advance(self) -> list[WorldEvent] | None:
        """SUMO's step of :meth:`step` (one or several egos): checks, the lead, ``simulationStep``.

        Returns the ``error`` event if SUMO failed (the world then ends, ``sumo_error``),
        else None.
        """
        prev = self._snap
        if prev is None or SumoBinding._open is not self:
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
