"""The resolved configuration of one run: data, checked once, written whole into the log.

A :class:`RunConfig` comes from keyword arguments, a ``run.toml`` file, or the
command line; all three go through :func:`make_run_config`, which rejects
unknown keys and out-of-range values with one line naming the field before
any simulation starts.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from enum import Enum, StrEnum
from pathlib import Path
from typing import Any

from bas_acc.errors import ConfigError

__all__ = [
    "WorldKind",
    "ControllerKind",
    "RunConfig",
    "make_run_config",
    "load_run_toml",
    "parse_initial",
]


class WorldKind(StrEnum):
    """Where the lead comes from."""

    ANALYTIC = "analytic"
    SUMO = "sumo"
    HIGHWAY = "highway"


class ControllerKind(StrEnum):
    """Which controller drives the follower."""

    PIDB = "pidb"
    PID = "pid"
    CBF_QP = "cbf-qp"
    IDM = "idm"
    SUMO_ACC = "sumo-acc"


def _enum(cls: type[Enum], name: str, value: object) -> Any:
    if isinstance(value, cls):
        return value
    try:
        return cls(str(value).lower())
    except ValueError:
        allowed = ", ".join(m.value for m in cls)  # type: ignore[attr-defined]
        raise ConfigError(f"{name} must be one of {allowed}, got {name}={value!r}") from None


@dataclass(frozen=True)
class RunConfig:
    """Everything that determines a run. Units SI; times in seconds.

    ``initial`` is ``(v_lead, v_ego, gap)`` [m/s, m/s, m] for the analytic world;
    SUMO scenarios take their initial state from their routes.
    """

    world: WorldKind = WorldKind.SUMO
    scenario: str = "paper"
    sumo_config: str | None = None
    ego: str = "ego"
    controller: ControllerKind = ControllerKind.PIDB
    gains: str = "K2"
    initial: tuple[float, float, float] = (10.0, 18.0, 150.0)
    lead: str | None = None
    v_desired: float = 22.0
    tau_d: float = 1.8
    gamma: float = 1.0
    barrier_mode: str = "integrated"
    disturbances: tuple[str, ...] = ()
    duration: float = 100.0
    dt: float = 0.01
    seed: int = 0
    out: str | None = None
    record: bool = True
    highway: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "world", _enum(WorldKind, "world", self.world))
        set_(self, "controller", _enum(ControllerKind, "controller", self.controller))
        for name in ("v_desired", "tau_d", "gamma", "duration", "dt"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(f"{name} must be a number, got {name}={value!r}")
            if not (value > 0 and math.isfinite(value)):
                raise ConfigError(f"{name} must be > 0, got {name}={value!r}")
            set_(self, name, float(value))
        if self.dt > 1.0:
            raise ConfigError(f"dt must be in (0, 1] s, got dt={self.dt!r}")
        if self.duration < self.dt:
            raise ConfigError(
                f"duration must be at least dt={self.dt}, got duration={self.duration!r}"
            )
        if self.barrier_mode not in ("integrated", "computed"):
            raise ConfigError(
                "barrier_mode must be integrated or computed, "
                f"got barrier_mode={self.barrier_mode!r}"
            )
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ConfigError(f"seed must be an integer >= 0, got seed={self.seed!r}")
        init = self.initial
        if isinstance(init, str):
            init = parse_initial(init)
        try:
            init = tuple(float(x) for x in init)
        except (TypeError, ValueError):
            raise ConfigError(
                f"initial must be three numbers V_LEAD,V_EGO,GAP, got initial={self.initial!r}"
            ) from None
        if len(init) != 3:
            raise ConfigError(
                f"initial must be three numbers V_LEAD,V_EGO,GAP, got initial={self.initial!r}"
            )
        if init[0] < 0 or init[1] < 0:
            raise ConfigError(f"initial speeds must be >= 0, got initial={init}")
        set_(self, "initial", init)
        if isinstance(self.disturbances, str):
            set_(self, "disturbances", (self.disturbances,))
        set_(self, "disturbances", tuple(str(d) for d in self.disturbances))
        if self.highway:
            if self.world is not WorldKind.HIGHWAY:
                raise ConfigError(
                    f"highway options need world highway, got world='{self.world.value}'"
                )
            from bas_acc.cosim.highway import HighwayConfig  # light: no highway_env import

            HighwayConfig.from_mapping(self.highway)
        if self.controller is ControllerKind.SUMO_ACC and self.world is WorldKind.ANALYTIC:
            raise ConfigError(
                "controller sumo-acc needs world sumo or highway, got world='analytic'"
            )

    def to_dict(self) -> dict[str, Any]:
        """A JSON-able dict of every field (enums as their values)."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            out[f.name] = (
                v.value if isinstance(v, Enum) else (list(v) if isinstance(v, tuple) else v)
            )
        return out


_FIELDS = {f.name for f in dataclasses.fields(RunConfig)}


def parse_initial(text: str) -> tuple[float, float, float]:
    """Parse ``V_LEAD,V_EGO,GAP``."""
    parts = text.split(",")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) != 3:
        raise ConfigError(f"initial must be three numbers V_LEAD,V_EGO,GAP, got initial='{text}'")
    return values  # type: ignore[return-value]


def make_run_config(base: RunConfig | None = None, **overrides: Any) -> RunConfig:
    """Return ``base`` (default: defaults) with ``overrides`` applied; unknown keys fail."""
    unknown = sorted(set(overrides) - _FIELDS)
    if unknown:
        raise ConfigError(
            f"unknown run option {unknown[0]!r}; allowed: {', '.join(sorted(_FIELDS))}"
        )
    values = {} if base is None else {f: getattr(base, f) for f in _FIELDS}
    values.update({k: v for k, v in overrides.items()})
    return RunConfig(**values)


def load_run_toml(path: str | Path) -> dict[str, Any]:
    """Read a run file (the keys of :class:`RunConfig`, flat) into a dict; unknown keys fail."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"config must be an existing TOML file, got config='{p}'")
    try:
        data = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: not valid TOML: {exc}") from None
    data = {k.replace("-", "_"): v for k, v in data.items()}
    unknown = sorted(set(data) - _FIELDS)
    if unknown:
        raise ConfigError(f"{p}: unknown key {unknown[0]!r}; allowed: {', '.join(sorted(_FIELDS))}")
    return data
