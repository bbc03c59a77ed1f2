"""The configuration of one run: typed, checked in one place, written whole into the log.

A :class:`RunConfig` is the single description of a run. Every field is checked
in ``__post_init__`` for its type and domain (finite numbers, ranges), the
disturbance specs are parsed there, the world's options go to the world class
(:meth:`~bas_acc.cosim.world.BaseWorld.resolve_options`) and the controller's
to the options it declares, and an option that does not apply to the run's
world or controller is refused, so the logged ``config`` is exactly what ran.
:func:`resolve_run_config` is how ``run``, every run of ``batch`` and
``robustness`` get one: the world's defaults first (a scenario's), then what was
given, with contradictions between given options refused before anything starts
(options a controller does not take are dropped with a :class:`ConfigWarning`).

Worlds and controllers are plugins (:data:`bas_acc.cosim.world.WORLDS`,
:data:`bas_acc.controllers.CONTROLLERS`): this module names neither a world nor a
controller; it reads their registries.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import tomllib
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bas_acc.errors import ConfigError, ConfigWarning

__all__ = [
    "RunConfig",
    "make_run_config",
    "resolve_run_config",
    "load_run_toml",
    "check_log_rate",
    "log_stride",
    "normalize_keys",
    "FIELDS",
    "MAX_SPEED",
    "MAX_STEPS",
    "MAX_DT",
    "MAX_SEED",
    "MAX_WORKERS",
]

MAX_SPEED = 100.0  # [m/s] 360 km/h: any speed above is a typo, not a road vehicle
MAX_TAU_D = 60.0  # [s] a time headway longer than a minute is a unit error
MAX_STEPS = 100_000_000  # duration/dt: about half an hour of loop and 2.5 GB of log at 100 Hz
MAX_DT = 1.0  # [s] the longest control period
MAX_SEED = 2**31 - 1  # SUMO's --seed is a C int
MAX_WORKERS = 256  # worker processes on one machine: past this a typo, not a machine


def _number(
    name: str, value: object, *, low: float = 0.0, high: float = math.inf, unit: str = ""
) -> float:
    """``value`` as a float in ``(low, high]``; one line naming ``name`` otherwise."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{name} must be a number, got {name}={value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise ConfigError(f"{name} must be a finite number, got {name}={value!r}")
    if not low < x <= high:
        where = f"> {low:g}" if high == math.inf else f"in ({low:g}, {high:g}]"
        raise ConfigError(f"{name} must be {where}{unit}, got {name}={value!r}")
    return x


def _text(name: str, value: object, *, optional: bool = True) -> str | None:
    if value is None and optional:
        return None
    if isinstance(value, Path):
        value = str(value)
    if not isinstance(value, str) or not value.strip():
        raise ConfigError(f"{name} must be a non-empty string, got {name}={value!r}")
    return value.strip()


def _seed(value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not (0 <= value <= MAX_SEED):
        raise ConfigError(f"seed must be an integer in [0, {MAX_SEED}], got seed={value!r}")
    return value


def _record(value: object) -> bool:
    if not isinstance(value, bool):
        raise ConfigError(f"record must be true or false, got record={value!r}")
    return value


def _specs(value: object) -> tuple[str, ...]:
    """``disturbances``: a list of spec strings (one string: a list of one)."""
    specs = (value,) if isinstance(value, str) else value
    if not isinstance(specs, (tuple, list)) or not all(isinstance(s, str) for s in specs):
        raise ConfigError(
            f"disturbances must be a list of disturbance specs, got disturbances={value!r}"
        )
    return tuple(specs)


def _table(name: str) -> Any:
    def check(value: object) -> object:
        if not isinstance(value, Mapping):
            raise ConfigError(f"{name} must be a table of options, got {name}={value!r}")
        return value

    return check


#: Each run field's own check (type and domain), whatever the other fields say:
#: :class:`RunConfig` runs them, and :func:`load_run_toml` runs them on a file's
#: values before anything is merged (a bad file stays bad when the command line
#: overrides its value). Which world or controller a name means, whether
#: ``log_rate`` divides ``1/dt`` and what the specs parse to need the whole run.
_FIELD_CHECKS: dict[str, Any] = {
    "world": lambda v: _text("world", v, optional=False),
    "world_options": _table("world_options"),
    "controller": lambda v: _text("controller", v, optional=False),
    "controller_options": _table("controller_options"),
    "v_desired": lambda v: _number("v_desired", v, high=MAX_SPEED, unit=" m/s"),
    "tau_d": lambda v: _number("tau_d", v, high=MAX_TAU_D, unit=" s"),
    "disturbances": _specs,
    "duration": lambda v: _number("duration", v),
    "dt": lambda v: _number("dt", v, high=MAX_DT, unit=" s"),
    "seed": _seed,
    "out": lambda v: _text("out", v),
    "record": _record,
    "log_rate": lambda v: _number("log_rate", v, unit=" Hz"),
}


@functools.lru_cache(maxsize=256)
def _disturbance_channels(specs: tuple[str, ...], dt: float) -> tuple[Any, ...]:
    """The parsed disturbance specs (seed-free, so one check serves every seed).

    Each is checked against the control period ``dt`` too: no period below 2·dt,
    the rule of the lead's sinusoid.
    """
    from bas_acc.disturbances import parse_disturbance

    channels = tuple(parse_disturbance(s, dt=dt) for s in specs)
    for spec, channel in zip(specs, channels, strict=True):
        channel.check_dt(dt, f" in {spec!r}")
    return channels


def check_log_rate(rate: object, dt: float) -> float:
    """``log_rate`` [Hz]: finite, > 0, at most the control rate 1/dt, and dividing it.

    A log rate is written as every k-th step, k = 1/(dt·rate) a whole number (so the
    logged steps are evenly spaced); a rate that does not divide 1/dt is refused,
    naming the nearest ones that do.
    """
    hz = 1.0 / dt
    x = _number("log_rate", rate, high=hz * (1 + 1e-9), unit=f" Hz (1/dt = {hz:g} Hz)")
    k = hz / x
    if abs(k - round(k)) > 1e-9 * k:
        lo, hi = hz / math.ceil(k), hz / math.floor(k)
        raise ConfigError(
            f"log_rate must divide the control rate 1/dt = {hz:g} Hz (every k-th step is "
            f"written), got log_rate={rate!r}; the nearest are {hi:g} and {lo:g} Hz"
        )
    return x


def log_stride(cfg: RunConfig) -> int:
    """Every how many steps the per-step topics are written (1: every step)."""
    return 1 if cfg.log_rate is None else round(1.0 / (cfg.dt * cfg.log_rate))


@dataclass(frozen=True)
class RunConfig:
    """Everything that determines a run. Units SI; times in seconds.

    ``world`` is a name in :data:`bas_acc.cosim.world.WORLDS` (or
    ``package.module:Class``); ``world_options`` are the options that world
    declares (analytic: ``scenario``, ``initial``, ``lead``; sumo: ``scenario``,
    ``sumo_config``, ``ego``; highway: the ``highway`` table), resolved by the
    world class. ``controller`` is a name in
    :data:`bas_acc.controllers.CONTROLLERS` (or ``package.module:Class``);
    ``controller_options`` are the options that controller declares (PIDB:
    ``gains``, ``gamma``, ``barrier_mode``), defaults filled in. In files, on the
    command line and in :meth:`to_dict` both are top-level keys, and the built-in
    worlds' options read as attributes (``cfg.initial``: ``None`` where the run's
    world has no such option). An option set where it does not apply raises
    :class:`ConfigError`.
    """

    world: str = "sumo"
    world_options: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    controller: str = "pidb"
    controller_options: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    v_desired: float = 22.0
    tau_d: float = 1.8
    disturbances: tuple[str, ...] = ()
    duration: float = 100.0
    dt: float = 0.01
    seed: int = 0
    out: str | None = None
    record: bool = True
    log_rate: float | None = None  # [Hz] per-step topics written at this rate (None: every step)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        world = _world_name(self.world)
        set_(self, "world", world)
        controller = _controller_name(self.controller)
        set_(self, "controller", controller)
        for name in ("v_desired", "tau_d", "dt", "duration"):
            set_(self, name, _FIELD_CHECKS[name](getattr(self, name)))
        if self.duration < self.dt:
            raise ConfigError(
                f"duration must be at least dt={self.dt:g} s, got duration={self.duration!r}"
            )
        steps = self.duration / self.dt
        if steps > MAX_STEPS:
            raise ConfigError(
                f"duration/dt must be at most {MAX_STEPS:.0e} steps, got {steps:.3g} "
                f"(duration={self.duration:g} s, dt={self.dt:g} s)"
            )
        _seed(self.seed)
        _record(self.record)
        if self.log_rate is not None:
            set_(self, "log_rate", check_log_rate(self.log_rate, self.dt))
        set_(self, "out", _text("out", self.out))
        self._check_world(set_, world)
        self._check_controller(set_, world, controller)
        self._check_disturbances(set_, world, controller)

    def _check_world(self, set_: Any, world: str) -> None:
        """The world's options: only the ones it declares, resolved by the world class."""
        from bas_acc.cosim.world import declared_world_options, world_class

        cls = world_class(world)
        given = self.world_options
        if not isinstance(given, Mapping):
            raise ConfigError(f"world_options must be a table, got world_options={given!r}")
        declared = _declared_by(cls, world)
        options: dict[str, Any] = {}
        for key, value in given.items():
            if value is None:
                continue
            if key not in declared:
                option, owners = declared_world_options().get(key, (None, ()))
                if option is not None and option.kind is dict and value == {}:
                    continue  # an empty table of another world's options sets nothing
                where = _world_list(owners, "and") if owners else "no registered world"
                raise ConfigError(
                    f"{key} applies only to {where}, got {key}={value!r} with world='{world}'; "
                    f"world {world} takes {', '.join(declared) or 'no options'}"
                )
            options[key] = os.fspath(value) if isinstance(value, os.PathLike) else value
        resolved = cls.resolve_options(options, self)
        extra = sorted(set(resolved) - set(declared))
        if extra:
            raise ConfigError(f"world {world} resolved option {extra[0]!r}, not one it declares")
        set_(self, "world_options", {k: v for k, v in resolved.items() if v is not None})

    def world_option(self, name: str) -> Any:
        """The world option ``name`` (None where the world has no such option or it is unset)."""
        return self.world_options.get(name)

    @property
    def scenario(self) -> str | None:
        """The bundled scenario (worlds analytic and sumo)."""
        return self.world_options.get("scenario")

    @property
    def sumo_config(self) -> str | None:
        """The ``.sumocfg`` run instead of a scenario (world sumo)."""
        return self.world_options.get("sumo_config")

    @property
    def ego(self) -> str | tuple[str, ...] | None:
        """The follower's id in the routes, or the controlled ids of a list (world sumo)."""
        return self.world_options.get("ego")

    @property
    def initial(self) -> tuple[float, float, float] | None:
        """``(v_lead, v_ego, gap)`` [m/s, m/s, m] (world analytic)."""
        return self.world_options.get("initial")

    @property
    def lead(self) -> str | None:
        """The lead profile (world analytic)."""
        return self.world_options.get("lead")

    @property
    def highway(self) -> Mapping[str, Any] | None:
        """The ``[highway]`` table (world highway)."""
        return self.world_options.get("highway")

    @property
    def controlled_count(self) -> int | None:
        """How many followers the run controls (``platoon``, a list of ``ego``, a penetration).

        None: one, the single-follower layout. The world class says
        (:meth:`~bas_acc.cosim.world.BaseWorld.controlled_count`).
        """
        from bas_acc.cosim.world import world_class

        count = getattr(world_class(self.world), "controlled_count", None)
        return None if count is None else count(self.world_options)

    @property
    def controllers(self) -> tuple[str, ...]:
        """The controller of each platoon position (``controller = "a,b,c"``); one name: all."""
        return tuple(self.controller.split(","))

    def _check_controller_list(self, set_: Any, world: str, names: list[str]) -> None:
        """A list of controllers, one per platoon position: each checked, the options shared."""
        from bas_acc.controllers import CONTROLLERS
        from bas_acc.plugins import check_options

        n = self.controlled_count
        listed = ",".join(names)
        if n is None:
            raise ConfigError(
                f"a list of controllers needs a platoon or a list of ego (one per position), got "
                f"controller='{listed}' without platoon"
            )
        if len(names) != n:
            raise ConfigError(
                f"controller must name one controller per platoon position ({n}) or one for "
                f"all, got {len(names)}: controller='{listed}'"
            )
        given = self.controller_options
        if not isinstance(given, Mapping):
            raise ConfigError(
                f"controller_options must be a table, got controller_options={given!r}"
            )
        declared_by = {name: CONTROLLERS.options(name) for name in dict.fromkeys(names)}
        for name in declared_by:
            self._check_controller(set_, world, name, options={})
        known = {o.name for options in declared_by.values() for o in options}
        unknown = sorted(set(given) - known)
        if unknown:
            raise ConfigError(
                f"{unknown[0]} applies to no controller of controller='{listed}', "
                f"got {unknown[0]}={given[unknown[0]]!r}"
            )
        checked: dict[str, Any] = {}
        for name, options in declared_by.items():
            mine = {o.name for o in options}
            checked.update(
                {k: v for k, v in check_options(f"controller {name}", options,
                 {k: v for k, v in given.items() if k in mine}).items() if k in given}
            )  # fmt: skip
        set_(self, "controller_options", checked)

    def controller_options_of(self, name: str) -> dict[str, Any]:
        """The run's controller options that controller ``name`` declares (a list's or table's)."""
        from bas_acc.controllers import CONTROLLERS

        if name == self.controller:
            return dict(self.controller_options)
        mine = {o.name for o in CONTROLLERS.options(name)}
        return {k: v for k, v in self.controller_options.items() if k in mine}

    def _check_controller(
        self, set_: Any, world: str, controller: str, options: Mapping[str, Any] | None = None
    ) -> None:
        from bas_acc.controllers import CONTROLLERS
        from bas_acc.cosim.world import declared_world_options, world_class
        from bas_acc.plugins import check_options

        if "," in controller and options is None:
            self._check_controller_list(set_, world, controller.split(","))
            return
        cls = CONTROLLERS.load(controller)
        model = getattr(cls, "simulator_model", "") or ""
        if model and model not in world_class(world).simulator_models:
            hosts = _worlds_where(lambda w: model in w.simulator_models)
            raise ConfigError(
                f"controller {controller} is SUMO's own model and needs "
                f"{_world_list(hosts, 'or') if hosts else 'a world that hosts it'}, "
                f"got world='{world}'"
            )
        given = self.controller_options if options is None else options
        if not isinstance(given, Mapping):
            raise ConfigError(
                f"controller_options must be a table, got controller_options={given!r}"
            )
        declared = CONTROLLERS.options(controller)
        clash = sorted({o.name for o in declared} & (_DATA_SET | set(declared_world_options())))
        if clash:
            raise ConfigError(
                f"controller {controller} declares option {clash[0]!r}, a run field's name"
            )
        unknown = sorted(set(given) - {o.name for o in declared})
        if unknown:
            takes = _owners(unknown[0])
            where = f"controller {', '.join(takes)}" if takes else "no registered controller"
            raise ConfigError(
                f"{unknown[0]} applies only to {where}, got {unknown[0]}={given[unknown[0]]!r} "
                f"with controller='{controller}'"
            )
        if options is not None:  # a member of a list: checked by _check_controller_list
            return
        resolved = check_options(f"controller {controller}", declared, dict(given))
        set_(self, "controller_options", resolved)

    def option(self, name: str) -> Any:
        """The controller option ``name`` (None where the controller has no such option)."""
        return self.controller_options.get(name)

    @property
    def simulator_model(self) -> str:
        """The world's own car-following model that drives the follower ("" for ours)."""
        from bas_acc.controllers import CONTROLLERS

        models = (getattr(CONTROLLERS.load(c), "simulator_model", "") for c in self.controllers)
        return next((str(m) for m in models if m), "")

    def _check_disturbances(self, set_: Any, world: str, controller: str) -> None:
        specs = _specs(self.disturbances)
        set_(self, "disturbances", specs)
        if not specs:
            return
        from bas_acc.cosim.world import world_class
        from bas_acc.disturbances import Channel

        channels = _disturbance_channels(specs, self.dt)
        if not world_class(world).scripted_lead and any(
            c.channel is Channel.LEAD for c in channels
        ):
            hosts = _worlds_where(lambda w: w.scripted_lead)
            raise ConfigError(
                f"lead disturbances need {_world_list(hosts, 'or') if hosts else 'a scripted lead'}"
                f", got world='{world}'"
            )
        if self.simulator_model:
            raise ConfigError(
                f"disturbances need a controller of bas_acc: with controller {controller} "
                f"in world {world} SUMO's own model drives the follower, got "
                f"disturbances={list(specs)!r}"
            )

    def to_dict(self) -> dict[str, Any]:
        """A JSON-able dict of what applies, flat: the world's and controller's options as keys.

        Tuples become lists and tables dicts; what is ``None`` (does not apply) is left out.
        """
        out: dict[str, Any] = {"world": self.world}
        out.update(_plain(self.world_options))
        for f in dataclasses.fields(self):
            if f.name in ("world", "world_options"):
                continue
            v = getattr(self, f.name)
            if v is None:
                continue
            if f.name == "controller_options":
                out.update(v)
                continue
            out[f.name] = _plain({f.name: v})[f.name]
        return out


def _plain(values: Mapping[str, Any]) -> dict[str, Any]:
    """``values`` without ``None``s, tuples as lists and tables as dicts (JSON-able)."""
    out: dict[str, Any] = {}
    for k, v in values.items():
        if v is None:
            continue
        if isinstance(v, tuple):
            v = list(v)
        elif isinstance(v, Mapping):
            v = dict(v)
        out[k] = v
    return out


_DECLARED_BY: dict[type, tuple[str, ...]] = {}


def _declared_by(cls: type, world: str) -> tuple[str, ...]:
    """The option names world class ``cls`` declares (none may be a run field's name)."""
    names = _DECLARED_BY.get(cls)
    if names is None:
        names = tuple(o.name for o in cls.options)  # type: ignore[attr-defined]
        clash = sorted(set(names) & _DATA_SET)
        if clash:
            raise ConfigError(f"world {world} declares option {clash[0]!r}, a run field's name")
        _DECLARED_BY[cls] = names
    return names


def _world_name(value: object) -> str:
    """A world name as registered (registered names are case-insensitive), or a reference."""
    from bas_acc.cosim.world import WORLDS

    names = WORLDS.names()
    if isinstance(value, str):
        name = value.strip()
        if name.lower() in names:
            return name.lower()
        if name in WORLDS:  # package.module:Class, loaded (and checked) by RunConfig
            return name
    raise ConfigError(
        f"world must be one of {', '.join(names)} or package.module:Class, got world={value!r}"
    )


def _world_list(names: tuple[str, ...] | list[str], joiner: str) -> str:
    """``world sumo``, ``worlds analytic and sumo``, ``world highway or sumo``."""
    if len(names) == 1:
        return f"world {names[0]}"
    head = ", ".join(names[:-1])
    return f"{'worlds' if joiner == 'and' else 'world'} {head} {joiner} {names[-1]}"


def _worlds_where(test: Any) -> list[str]:
    """The registered worlds whose class passes ``test`` (those that cannot load left out)."""
    from bas_acc.cosim.world import WORLDS, world_class

    out = []
    for name in WORLDS.names():
        try:
            if test(world_class(name)):
                out.append(name)
        except ConfigError:
            continue
    return out


def _controller_name(value: object) -> str:
    """A controller name as registered (registered names are case-insensitive)."""
    from bas_acc.controllers import CONTROLLERS

    name = str(_text("controller", value, optional=False))
    if "," in name:  # one per platoon position (checked against platoon by RunConfig)
        parts = [p.strip() for p in name.split(",")]
        if not all(parts):
            raise ConfigError(f"controller list must name a controller in every place, got "
                              f"controller={value!r}")  # fmt: skip
        return ",".join(_controller_name(p) for p in parts)
    return name.lower() if name.lower() in CONTROLLERS.names() else name


def _owners(option: str) -> tuple[str, ...]:
    """The registered controllers that declare ``option``."""
    from bas_acc.controllers import declared_options

    return declared_options().get(option, (None, ()))[1]


_DATA_FIELDS = tuple(f.name for f in dataclasses.fields(RunConfig))
_DATA_SET = frozenset(_DATA_FIELDS)
_CONTAINERS = ("world_options", "controller_options")

#: Every top-level key of a run but the controllers' options: the fields of
#: :class:`RunConfig` and the options of every registered world (read from the
#: registry on first use, so ``import bas_acc.config`` stays light).
FIELDS: tuple[str, ...]


def _run_fields() -> tuple[str, ...]:
    from bas_acc.cosim.world import declared_world_options

    return (*_DATA_FIELDS, *(n for n in declared_world_options() if n not in _DATA_SET))


def __getattr__(name: str) -> Any:
    if name == "FIELDS":
        return _run_fields()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _split(
    controller: object, world: str, given: Mapping[str, Any], *, lenient: bool
) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any]]:
    """``given`` as (run fields, world options, options of ``controller``).

    A world option is any registered world's (RunConfig refuses one its world does
    not take). A key that is none of these is another controller's option
    (refused, or with ``lenient`` dropped with a :class:`ConfigWarning`) or
    unknown (refused).
    """
    from bas_acc.cosim.world import declared_world_options, world_class

    world_keys = set(declared_world_options()) | {o.name for o in world_class(world).options}
    fields: dict[str, Any] = {}
    world_options: dict[str, Any] = {}
    rest: dict[str, Any] = {}
    for key, value in given.items():
        if key in _DATA_SET:
            fields[key] = value
        elif key in world_keys:
            world_options[key] = value
        elif value is not None:
            rest[key] = value
    if not rest:
        return fields, world_options, {}
    from bas_acc.controllers import CONTROLLERS

    name = _controller_name(controller)
    declared = {o.name for n in name.split(",") for o in CONTROLLERS.options(n)}  # type: ignore[arg-type]
    options: dict[str, Any] = {}
    for key, value in rest.items():
        if key in declared:
            options[key] = value
            continue
        takes = _owners(key)
        if not takes:
            allowed = sorted((set(_run_fields()) - set(_CONTAINERS)) | declared | world_keys)
            raise ConfigError(f"unknown run option {key!r}; allowed: {', '.join(allowed)}")
        if not lenient:
            raise ConfigError(
                f"{key} applies only to controller {', '.join(takes)}, got {key}={value!r} "
                f"with controller='{name}'"
            )
        warnings.warn(
            ConfigWarning(f"{key} is not used by controller {name}; left out ({key}={value!r})"),
            stacklevel=3,
        )
    return fields, world_options, options


def make_run_config(base: RunConfig | None = None, **overrides: Any) -> RunConfig:
    """Return ``base`` (default: defaults) with ``overrides`` applied; unknown keys fail.

    ``overrides`` may name the world's and the controller's options (``initial=...``,
    ``gains=...``) as keys (``None``: unset); a new world or controller starts from
    its own option defaults, not ``base``'s options.
    """
    values: dict[str, Any] = {} if base is None else {f: getattr(base, f) for f in _DATA_FIELDS}
    world = _world_name(overrides.get("world", values.get("world", RunConfig.world)))
    if base is not None and world != base.world:
        values["world_options"] = {}
    if base is not None and overrides.get("controller", base.controller) != base.controller:
        values["controller_options"] = {}
    controller = overrides.get("controller", values.get("controller", RunConfig.controller))
    fields, world_options, options = _split(controller, world, overrides, lenient=False)
    values.update(fields)
    if world_options:
        merged = {**values.get("world_options", {}), **world_options}
        values["world_options"] = {k: v for k, v in merged.items() if v is not None}
    if options:
        values["controller_options"] = {**values.get("controller_options", {}), **options}
    return RunConfig(**values)


def resolve_run_config(**given: Any) -> RunConfig:
    """Resolve a run: the world's defaults first (its scenario's), then what was given.

    Keys are the fields of :class:`RunConfig`, the world's options and the chosen
    controller's options (``None``: not given). Refuses contradictions between
    given options (see :class:`RunConfig`); an option of another controller is
    dropped with a :class:`ConfigWarning` naming it, so the logged configuration
    is what ran.
    """
    from bas_acc.cosim.world import world_class

    given = {k: v for k, v in given.items() if v is not None}
    world = _world_name(given.get("world", RunConfig.world))
    fields, world_options, options = _split(
        given.get("controller", RunConfig.controller), world, given, lenient=True
    )
    if isinstance(fields.get("world_options"), Mapping):
        world_options = {**fields.pop("world_options"), **world_options}
    if options:
        fields["controller_options"] = {**fields.get("controller_options", {}), **options}
    defaults = world_class(world).run_defaults({**fields, **world_options})
    values = {k: v for k, v in defaults.items() if k in _DATA_SET}
    values.update(fields)
    if "world_options" not in values:
        values["world_options"] = {
            **{k: v for k, v in defaults.items() if k not in _DATA_SET},
            **world_options,
        }
    return RunConfig(**values)


def load_run_toml(path: str | Path) -> dict[str, Any]:
    """Read a run file (the keys of a run, flat) into a dict; unknown keys and bad values fail.

    Each value is checked on its own (its type and domain, :data:`_FIELD_CHECKS`;
    a world's or controller's number, flag or table option by its declared
    kind) before the command line is merged, so ``out = 9`` is refused even
    under ``--out``. The keys are :data:`FIELDS` (the run's fields and every registered world's
    options) and every registered controller's options; whether they apply to
    the run's world and controller is :class:`RunConfig`'s to say.
    """
    from bas_acc.controllers import declared_options

    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"config must be an existing TOML file, got config='{p}'")
    try:
        data = tomllib.loads(p.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{p}: not valid TOML: {str(exc).splitlines()[0]}") from None
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read: {exc.strerror or exc}") from None
    out = normalize_keys(data, str(p))
    options = {**declared_options(), **_world_options()}
    allowed = set(_run_fields()) | set(options)
    unknown = sorted(set(out) - allowed)
    if unknown:
        listed = sorted(allowed - set(_CONTAINERS))
        raise ConfigError(f"{p}: unknown key {unknown[0]!r}; allowed: {', '.join(listed)}")
    for key, value in out.items():
        try:
            if key in _FIELD_CHECKS:
                _FIELD_CHECKS[key](value)
            elif options[key][0].kind is not str and options[key][0].check is None:
                options[key][0].parse(value)  # a number, a flag, a table: its type
        except ConfigError as exc:
            raise ConfigError(f"{p}: {exc}") from None
    return out


def _world_options() -> dict[str, Any]:
    from bas_acc.cosim.world import declared_world_options

    return declared_world_options()


def normalize_keys(table: Mapping[str, Any], where: str) -> dict[str, Any]:
    """``kebab-case`` keys as ``snake_case``; a key given in both spellings is refused."""
    out: dict[str, Any] = {}
    spelled: dict[str, str] = {}
    for key, value in table.items():
        name = key.replace("-", "_")
        if name in out:
            raise ConfigError(
                f"{where}: {name} given twice (as {spelled[name]!r} and {key!r}); give one"
            )
        out[name] = value
        spelled[name] = key
    return out
