"""The text form of a lead profile, read into a scripted or a replayed profile.

One ``NAME(KEY=VALUE, ...)`` a profile, as on the command line and in run files:

    constant(v=10)
    steps(t=20;40, v=10;15;5, accel=2)
    sinusoid(mean=15, amp=5, period=20)
    brake(v=30, decel=8, at=10, hold=5, accel=2)
    piecewise(t=0;5;8.75, v=30;30;0)   # speed linear between breakpoints
    cycle(path=drive.csv)        # CSV with columns time [s], speed [m/s]
    mcap(path=run.mcap)          # the lead of a logged run (any world)
    openacc(path=platoon.csv, vehicle=1)  # a car of a JRC OpenACC platoon file

The parser sits above what it builds: the scripted profiles
(:mod:`bas_acc.lead.scripted`) and the recorded leads (:mod:`bas_acc.lead.replay`).
"""

from __future__ import annotations

import re

from bas_acc.errors import ConfigError
from bas_acc.lead.replay import replay_mcap, replay_openacc
from bas_acc.lead.scripted import (
    Brake,
    Constant,
    Cycle,
    LeadProfile,
    Piecewise,
    Sinusoid,
    Steps,
)

__all__ = ["parse_lead_profile"]

_SPEC = re.compile(r"^\s*([a-z_]+)\s*(?:\((.*)\))?\s*$")
_KINDS: dict[str, tuple[str, ...]] = {
    "constant": ("v",),
    "steps": ("t", "v", "accel"),
    "sinusoid": ("mean", "amp", "period"),
    "brake": ("v", "decel", "at", "hold", "accel"),
    "piecewise": ("t", "v"),
    "cycle": ("path",),
    "mcap": ("path",),
    "openacc": ("path", "vehicle"),
}


def parse_lead_profile(spec: str, default_v: float = 10.0) -> LeadProfile:
    """Parse the text form of a lead profile (see the module docstring)."""
    m = _SPEC.match(spec)
    if not m or m.group(1) not in _KINDS:
        raise ConfigError(
            f"lead must be one of {', '.join(_KINDS)} with (key=value, ...), got lead='{spec}'"
        )
    kind, body = m.group(1), m.group(2) or ""
    kw: dict[str, str] = {}
    for part in filter(None, (p.strip() for p in body.split(","))):
        key, sep, value = part.partition("=")
        key = key.strip()
        if not sep or key not in _KINDS[kind]:
            raise ConfigError(
                f"lead {kind} takes {', '.join(_KINDS[kind])}, got '{part}' in lead='{spec}'"
            )
        if key in kw:
            raise ConfigError(f"lead {kind} {key} given twice in lead='{spec}'")
        kw[key] = value.strip()
    try:
        if kind == "cycle":
            if "path" not in kw:
                raise ConfigError(f"lead cycle needs path=FILE.csv, got lead='{spec}'")
            return Cycle.from_csv(kw["path"])
        if kind in ("mcap", "openacc"):
            if "path" not in kw:
                suffix = "mcap" if kind == "mcap" else "csv"
                raise ConfigError(f"lead {kind} needs path=FILE.{suffix}, got lead='{spec}'")
            if kind == "mcap":
                return replay_mcap(kw["path"])
            return replay_openacc(kw["path"], kw.get("vehicle", "1"))
        if kind == "piecewise":
            if "t" not in kw or "v" not in kw:
                raise ConfigError(
                    f"lead piecewise needs t=T0;T1.. and v=V0;V1.., got lead='{spec}'"
                )
            return Piecewise(
                times=tuple(float(x) for x in kw["t"].split(";")),
                speeds=tuple(float(x) for x in kw["v"].split(";")),
            )
        if kind == "steps":
            if "t" not in kw or "v" not in kw:
                raise ConfigError(f"lead steps needs t=T1;T2.. and v=V0;V1;.., got lead='{spec}'")
            return Steps(
                t=tuple(float(x) for x in kw["t"].split(";")),
                v=tuple(float(x) for x in kw["v"].split(";")),
                accel=float(kw.get("accel", 2.0)),
            )
        values = {k: float(v) for k, v in kw.items()}
        if kind == "constant":
            return Constant(v=values.get("v", default_v))
        if kind == "sinusoid":
            return Sinusoid(**values)
        return Brake(**values)
    except ValueError as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(f"lead values must be numbers, got lead='{spec}'") from None
