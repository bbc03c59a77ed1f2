"""The text form of a disturbance: ``CHANNEL:SHAPE(NAME=VALUE, ...)[+SHAPE(...)]``.

:func:`parse_disturbance` reads one spec into a
:class:`~bas_acc.disturbances.shapes.ChannelDisturbance`. Values are numbers or
products/quotients of numbers and the constants ``M`` = 1650 [kg] and ``g`` = 9.81
[m/s²] (:data:`CONSTANTS`), read by a small grammar, never ``eval``; each error names
the parameter, the value and the spec. The one place that knows the syntax, so the
command line, config files and :func:`~bas_acc.disturbances.injector.perturb_lead` agree.
"""

from __future__ import annotations

import dataclasses
import math
import re

from bas_acc.disturbances.channels import Channel
from bas_acc.disturbances.lead import LeadBrake, LeadStopGo
from bas_acc.disturbances.shapes import (
    Bias,
    ChannelDisturbance,
    Decaying,
    Gauss,
    Pulse,
    Sine,
    Step,
    Uniform,
)
from bas_acc.errors import ConfigError
from bas_acc.vehicle import PAPER_VEHICLE

__all__ = ["CONSTANTS", "DEFAULT_DT", "parse_disturbance"]

CONSTANTS: dict[str, float] = {"M": PAPER_VEHICLE.M, "g": PAPER_VEHICLE.g}  # [kg], [m/s²]
DEFAULT_DT = 0.01  # [s] control period assumed for hold=0 when make_disturbance gets no dt

_SHAPES: dict[str, type] = {c.name: c for c in (Uniform, Decaying, Sine, Step, Pulse, Gauss, Bias)}
_LEAD_EVENTS: dict[str, type] = {c.name: c for c in (LeadBrake, LeadStopGo)}
_CHANNEL_LIST = ", ".join(c.value for c in Channel)
_NUM = r"(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"
_SPEC = re.compile(r"\s*([A-Za-z_]\w*)\s*:")
_TERM = re.compile(r"\s*([A-Za-z_]\w*)\s*\(([^()]*)\)\s*(\+?)")
_PARAM = re.compile(r"\s*([A-Za-z_]\w*)\s*=(.*)", re.S)
_EXPR = re.compile(rf"\s*(-?)\s*((?:{_NUM}|M|g)(?:\s*[*/]\s*(?:{_NUM}|M|g))*)\s*")
_SYNTAX = "CHANNEL:SHAPE(NAME=VALUE, ...)[+SHAPE(...)]"


def _value(text: str, label: str, pname: str, spec: str) -> float:
    """``[-] FACTOR (('*'|'/') FACTOR)*`` with ``FACTOR := number | M | g``; no eval."""
    m = _EXPR.fullmatch(text)
    if not m:
        raise ConfigError(
            f"disturbance {label} {pname} must be a number or a product/quotient of numbers, "
            f"M and g, got {pname}={text.strip()!r} in {spec!r}"
        )
    parts = re.split(r"\s*([*/])\s*", m.group(2))
    x = CONSTANTS[parts[0]] if parts[0] in CONSTANTS else float(parts[0])
    for op, f in zip(parts[1::2], parts[2::2], strict=True):
        y = CONSTANTS[f] if f in CONSTANTS else float(f)
        if op == "/" and y == 0.0:
            raise ConfigError(f"disturbance {label} {pname} divides by zero in {spec!r}")
        x = x * y if op == "*" else x / y
    if not math.isfinite(x):
        raise ConfigError(
            f"disturbance {label} {pname} must be finite, got {pname}={x} in {spec!r}"
        )
    return -x if m.group(1) else x


def parse_disturbance(spec: str, *, dt: float | None = None) -> ChannelDisturbance:
    """Parse one text spec; ``hold=0`` or no hold means one draw per control step.

    That step is ``dt`` [s], or :data:`DEFAULT_DT` without it (recorded by
    :meth:`DisturbanceSet.describe`). Lead specs give :class:`LeadEvent` terms.
    """
    if not isinstance(spec, str):
        raise ConfigError(f"disturbance spec must be a string {_SYNTAX}, got {spec!r}")
    m = _SPEC.match(spec)
    if not m:
        raise ConfigError(f"disturbance spec must be {_SYNTAX}, got {spec!r}")
    name = m.group(1)
    if name == "sensor_vl":
        raise ConfigError(
            "disturbance channel sensor_vl (measured lead speed) is not supported yet: the "
            f"loop's Disturbance.sample returns (actuator, sensor_D, sensor_v), got {spec!r}"
        )
    if name not in Channel._value2member_map_:
        raise ConfigError(
            f"disturbance channel must be one of {_CHANNEL_LIST}, got {name!r} in {spec!r}"
        )
    channel = Channel(name)
    table = _LEAD_EVENTS if channel is Channel.LEAD else _SHAPES
    what = "lead behaviour" if channel is Channel.LEAD else f"disturbance shape on {name}"
    terms, pos, more = [], m.end(), True
    while more:
        t = _TERM.match(spec, pos)
        if t is None:
            raise _syntax_error(spec, pos)
        if t.group(1) not in table:
            raise ConfigError(
                f"{what} must be one of {', '.join(table)}, got {t.group(1)!r} in {spec!r}"
            )
        terms.append(_term(table[t.group(1)], t.group(2), spec, dt))
        pos, more = t.end(), bool(t.group(3))
    if pos != len(spec):
        raise _syntax_error(spec, pos)
    return ChannelDisturbance(channel, tuple(terms))


def _syntax_error(spec: str, pos: int) -> ConfigError:
    rest = spec[pos:].strip()
    got = f"{rest!r} at column {pos + 1}" if rest else "end of text"
    return ConfigError(f"disturbance spec must be {_SYNTAX}, got {got} in {spec!r}")


def _term(cls: type, body: str, spec: str, dt: float | None) -> object:
    label = cls.label()  # type: ignore[attr-defined]
    held = getattr(cls, "random", False)
    fields = dataclasses.fields(cls)
    allowed = [f.name for f in fields]
    required = [f.name for f in fields
                if f.default is dataclasses.MISSING and (f.name != "hold" or not held)]  # fmt: skip
    kw: dict[str, float] = {}
    for part in body.split(",") if body.strip() else ():
        pm = _PARAM.fullmatch(part)
        if pm is None:
            raise ConfigError(
                f"disturbance {label} parameters must be NAME=VALUE, got {part.strip()!r} "
                f"in {spec!r}"
            )
        pname = pm.group(1)
        if pname not in allowed:
            raise ConfigError(
                f"disturbance {label} takes {', '.join(allowed)}, got parameter {pname!r} "
                f"in {spec!r}"
            )
        if pname in kw:
            raise ConfigError(f"disturbance {label} {pname} given twice in {spec!r}")
        kw[pname] = _value(pm.group(2), label, pname, spec)
    missing = [r for r in required if r not in kw]
    if missing:
        optional = [a for a in allowed if a not in required]
        raise ConfigError(
            f"disturbance {label} is missing {', '.join(missing)} (required: "
            f"{', '.join(required)}; optional: {', '.join(optional) or 'none'}) in {spec!r}"
        )
    if held:
        hold = kw.get("hold", 0.0)
        if hold < 0:
            raise ConfigError(
                f"disturbance {label} hold must be a finite number >= 0, got hold={hold!r} "
                f"in {spec!r}"
            )
        kw["hold"] = hold if hold > 0 else (DEFAULT_DT if dt is None else dt)
    try:
        return cls(**kw)
    except ConfigError as exc:
        raise ConfigError(f"{exc} in {spec!r}") from None
