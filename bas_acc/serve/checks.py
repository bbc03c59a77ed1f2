"""What a client may ask of the server: no server paths, no plugin code, within the limits.

A client never names a file on the server: ``out``, ``sumo_config``, a lead
that reads a file (``cycle(path=…)``, ``mcap(path=…)``, ``openacc(path=…)``),
a scenario given as a folder, a world or controller given as
``package.module:Class`` are refused with one line naming the field, before
anything is resolved (resolving would open the file). Bundled scenarios are
named (``GET /scenarios``). The rest is checked by the same code as ``bas-acc
run`` (:func:`bas_acc.config.resolve_run_config`), so a bad value is the same
one-line message the command line prints.
"""

from __future__ import annotations

import re
import tomllib
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from bas_acc.config import RunConfig, normalize_keys
from bas_acc.errors import ConfigError, ConfigWarning

__all__ = ["Limits", "check_client_keys", "resolve_client_run", "check_batch_text"]

_LEAD_PATH = re.compile(r"[(,]\s*path\s*=")
_NAMED = ("world", "controller")
_SERVER_DECIDES = {
    "out": "out is a path on the server: the server keeps the log (GET /runs/ID/log)",
    "record": None,  # record=true is allowed (the default): a run's log is its result
    "sumo_config": "sumo_config names a file on the server: refused; name a bundled scenario "
    "instead (GET /scenarios)",
}


@dataclass(frozen=True)
class Limits:
    """Per-job limits of one server: simulated duration [s] and steps (duration/dt)."""

    max_duration: float = 3600.0
    max_steps: int = 1_000_000

    def check(self, cfg: RunConfig, where: str = "") -> None:
        """Refuse a resolved run past the limits (one line naming the field)."""
        if cfg.duration > self.max_duration:
            raise ConfigError(
                f"{where}duration must be at most {self.max_duration:g} s on this server, "
                f"got duration={cfg.duration:g}"
            )
        steps = cfg.duration / cfg.dt
        if steps > self.max_steps + 1e-9:
            raise ConfigError(
                f"{where}duration/dt must be at most {self.max_steps} steps on this server, "
                f"got {steps:.0f} (duration={cfg.duration:g} s, dt={cfg.dt:g} s)"
            )


def _check_value(key: str, value: Any) -> None:
    if key in _SERVER_DECIDES:
        if key == "record":
            if value is not True:
                raise ConfigError(
                    f"record must be true on the server (the log is the result), got "
                    f"record={value!r}"
                )
            return
        raise ConfigError(f"{_SERVER_DECIDES[key]}, got {key}={value!r}")
    if key == "lead" and isinstance(value, str) and _LEAD_PATH.search(value):
        raise ConfigError(
            f"lead reads a file on the server: refused (a scripted profile such as "
            f"brake(v=30, decel=8) is fine), got lead={value!r}"
        )
    if (
        key == "scenario"
        and isinstance(value, str)
        and ("/" in value or "\\" in value or value.startswith(".") or value.endswith(".toml"))
    ):
        raise ConfigError(
            f"scenario must be the name of a bundled scenario (GET /scenarios), got "
            f"scenario={value!r}"
        )
    if key in _NAMED and isinstance(value, str) and ":" in value:
        raise ConfigError(
            f"{key} must be a registered name (GET /{key}s), not module:Class, got {key}={value!r}"
        )
    if key == "controller_by_vtype" and isinstance(value, Mapping):
        for vtype, name in value.items():
            if isinstance(name, str) and ":" in name:
                raise ConfigError(
                    f"controller_by_vtype.{vtype} must be a registered controller "
                    f"(GET /controllers), not module:Class, got {name!r}"
                )
    if key in ("world_options", "controller_options") and isinstance(value, Mapping):
        for sub, v in value.items():
            _check_value(str(sub), v)


def check_client_keys(keys: Mapping[str, Any], where: str = "run") -> dict[str, Any]:
    """The keys of a run as a client sent them, with ``snake_case`` keys; refused as above."""
    out = normalize_keys(keys, where)
    for key, value in out.items():
        _check_value(key, value)
    return out


def resolve_client_run(keys: Mapping[str, Any], limits: Limits) -> tuple[RunConfig, list[str]]:
    """A client's run resolved as ``bas-acc run --config`` does; with its warnings."""
    from bas_acc.config import resolve_run_config

    given = check_client_keys(keys)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ConfigWarning)
        cfg = resolve_run_config(**given)
    limits.check(cfg)
    return cfg, [str(w.message) for w in caught if issubclass(w.category, ConfigWarning)]


def _candidates(spec: Any) -> list[Any]:
    """The values an axis or a range may take that could be text (lists, choices)."""
    if isinstance(spec, list):
        return spec
    if isinstance(spec, dict) and isinstance(spec.get("choices"), list):
        return spec["choices"]
    return []


def check_batch_text(text: str, limits: Limits, source: str = "batch.toml") -> Any:
    """A client's batch spec (TOML text), refused as above, expanded and checked.

    Returns the :class:`~bas_acc.batch.spec.BatchSpec`; every run is within ``limits``.
    """
    from bas_acc.batch.spec import parse_batch_spec

    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{source}: not valid TOML: {str(exc).splitlines()[0]}") from None
    for table in ("base", "axes", "ranges"):
        section = data.get(table)
        if not isinstance(section, dict):
            continue
        for key, value in normalize_keys(section, f"{source} [{table}]").items():
            values = [value] if table == "base" else _candidates(value)
            try:
                for v in values:
                    _check_value(key, v)
            except ConfigError as exc:
                raise ConfigError(f"{source} [{table}]: {exc}") from None
    name = data.get("batch", {}).get("name") if isinstance(data.get("batch"), dict) else None
    spec = parse_batch_spec(text, source=source, name=name if isinstance(name, str) else "batch")
    for run in spec.runs:
        limits.check(run.config, f"{source}: {run.label()}: ")
    return spec
