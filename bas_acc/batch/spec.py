"""A batch spec: a base run and what to vary, expanded into checked runs before any starts.

The spec is TOML (see ``bas_acc/batch/example.toml``)::

    [batch]                 # optional
    name = "acc-grid"       # default: the spec file's stem
    timeout_s = 60          # wall-clock limit per run [s] (default: none)

    [base]                  # any key of `bas-acc run --config`
    world = "analytic"
    duration = 10.0

    [axes]                  # a grid: every combination, the last axis fastest
    scenario = ["paper", "emergency_brake"]
    controller = ["pidb", "pid", "cbf-qp"]
    seed = { range = [0, 10] }          # 0..9; also [start, stop, step]
    tau_d = { linspace = [1.5, 2.5, 5] }

    [sample]                # optional: N random draws (crossed with the grid)
    n = 200
    seed = 1

    [ranges]                # what each draw varies
    tau_d = [1.5, 2.5]      # two numbers: uniform on [1.5, 2.5] (integers for `seed`)
    gains = ["K1", "K2"]    # any other list: one of these
    gamma = { choices = [0.5, 2.0] }    # explicit forms: choices / uniform

Every run is resolved and checked with :func:`bas_acc.config.resolve_run_config`
(types, domains, lead profile, disturbances, initial state, contradictions), so a
bad value anywhere fails with one line naming the key or the run before the
first simulation; an option a run's controller does not take is left out of that
run and reported once in :attr:`BatchSpec.warnings`. A run's id is the sha256
(16 hex digits) of its resolved configuration as canonical JSON; two points
resolving to the same configuration are one run.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import tomllib
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bas_acc.config import FIELDS, RunConfig, normalize_keys
from bas_acc.errors import BasAccError, ConfigError, ConfigWarning

__all__ = ["PlannedRun", "BatchSpec", "load_batch_spec", "parse_batch_spec", "run_id"]

_TABLES = ("batch", "base", "axes", "sample", "ranges")
_BATCH_KEYS = ("name", "timeout_s")
_SAMPLE_KEYS = ("n", "seed")
_SET_BY_BATCH = ("out", "record")  # the batch decides where logs go, and always records


def _options() -> list[str]:
    """What a spec may set or vary: the run fields and every registered controller's options."""
    from bas_acc.controllers import declared_options

    return sorted((set(FIELDS) - set(_SET_BY_BATCH)) | set(declared_options()))


_MAX_RUNS = 1_000_000


def run_id(cfg: RunConfig) -> str:
    """The id of a run: sha256[:16] of its resolved configuration (without ``out``)."""
    d = cfg.to_dict()
    d.pop("out", None)
    text = json.dumps(d, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class PlannedRun:
    """One run of a batch: its number (1-based), id, varied values and resolved configuration."""

    number: int
    id: str
    params: dict[str, Any]
    config: RunConfig

    def label(self) -> str:
        """``run 17 (controller='pidb', tau_d=-1)``."""
        inner = ", ".join(f"{k}={v!r}" for k, v in self.params.items())
        return f"run {self.number}" + (f" ({inner})" if inner else "")


@dataclass(frozen=True)
class BatchSpec:
    """A parsed, expanded and checked batch."""

    name: str
    source: str  # the spec's file name, for messages
    text: str  # the spec as written
    timeout_s: float | None
    axes: tuple[str, ...]  # varied keys, grid axes first, then sampled ranges
    runs: tuple[PlannedRun, ...]
    merged: int = 0  # points that resolved to an already-planned configuration
    warnings: tuple[str, ...] = ()  # options left out of runs whose controller does not take them


def load_batch_spec(path: str | Path) -> BatchSpec:
    """Read, expand and check the spec at ``path``."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"spec must be an existing TOML file, got spec='{p}'")
    return parse_batch_spec(p.read_text(), source=p.name, name=p.stem)


def parse_batch_spec(text: str, *, source: str = "batch.toml", name: str = "batch") -> BatchSpec:
    """Expand and check a spec given as TOML text; errors start with ``source``."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{source}: not valid TOML: {exc}") from None
    try:
        return _parse(data, text, source, name)
    except _SpecError as exc:
        raise ConfigError(f"{source}: {exc}") from None


class _SpecError(Exception):
    pass


def _table(data: dict[str, Any], name: str) -> dict[str, Any]:
    value = data.get(name, {})
    if not isinstance(value, dict):
        raise _SpecError(f"{name} must be a table ([{name}]), got {name}={value!r}")
    try:
        return normalize_keys(value, f"[{name}]")
    except ConfigError as exc:
        raise _SpecError(str(exc)) from None


def _check_keys(table: dict[str, Any], where: str, allowed: tuple[str, ...] | list[str]) -> None:
    for key in table:
        if key not in allowed:
            what = "a run option" if where in ("base", "axes", "ranges") else "a key"
            raise _SpecError(f"{where}.{key} is not {what} (allowed: {', '.join(allowed)})")


def _is_number(x: object) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _parse(data: dict[str, Any], text: str, source: str, name: str) -> BatchSpec:
    for key in data:
        if key not in _TABLES:
            raise _SpecError(f"unknown table [{key}] (allowed: {', '.join(_TABLES)})")
    batch = _table(data, "batch")
    _check_keys(batch, "batch", _BATCH_KEYS)
    base = _table(data, "base")
    for key in base:
        if key in _SET_BY_BATCH:
            raise _SpecError(f"base.{key} is set by the batch (logs go to DIR/runs/<id>.mcap)")
    options = _options()
    _check_keys(base, "base", options)
    axes = {k: _axis_values(k, v) for k, v in _table(data, "axes").items()}
    ranges = _table(data, "ranges")
    sample = _table(data, "sample")
    _check_keys(sample, "sample", _SAMPLE_KEYS)
    for where, table in (("axes", axes), ("ranges", ranges)):
        for key in table:
            if key in _SET_BY_BATCH:
                raise _SpecError(f"{where}.{key} is set by the batch, not a run option to vary")
        _check_keys(table, where, options)
    both = sorted(set(axes) & set(ranges))
    if both:
        raise _SpecError(f"{both[0]} is both in [axes] and [ranges]; vary it in one place")
    if ranges and not sample:
        raise _SpecError("[ranges] needs [sample] with n (how many draws) and seed")
    draws = _draws(sample, ranges) if sample else [{}]

    run_name = batch.get("name", name)
    if not isinstance(run_name, str) or not run_name.strip():
        raise _SpecError(f"batch.name must be a non-empty string, got batch.name={run_name!r}")
    timeout = batch.get("timeout_s")
    if timeout is not None and (not _is_number(timeout) or not 0 < timeout < math.inf):
        raise _SpecError(f"batch.timeout_s must be > 0, got batch.timeout_s={timeout!r}")

    n_points = math.prod(len(v) for v in axes.values()) * len(draws)
    if n_points > _MAX_RUNS:
        raise _SpecError(f"the spec expands to {n_points} runs; at most {_MAX_RUNS} allowed")
    runs: list[PlannedRun] = []
    seen: set[str] = set()
    merged = 0
    checker = _RunChecker()
    names = list(axes)
    for combo in itertools.product(*axes.values()):
        for draw in draws:
            params = dict(zip(names, combo, strict=True)) | draw
            number = len(runs) + merged + 1
            cfg = checker.resolve(base, params, number)
            rid = run_id(cfg)
            if rid in seen:
                merged += 1
                continue
            seen.add(rid)
            runs.append(PlannedRun(number - merged, rid, params, cfg))
    return BatchSpec(
        name=run_name.strip(),
        source=source,
        text=text,
        timeout_s=float(timeout) if timeout is not None else None,
        axes=tuple(names) + tuple(ranges),
        runs=tuple(runs),
        merged=merged,
        warnings=tuple(
            f"{what}; left out of {n} of {len(runs) + merged} runs"
            for what, n in checker.dropped.items()
        ),
    )


def _axis_values(key: str, value: Any) -> list[Any]:
    where = f"axes.{key}"
    if isinstance(value, list):
        if not value:
            raise _SpecError(f"{where} must list at least one value, got {where}=[]")
        return value
    if isinstance(value, dict):
        if set(value) == {"range"}:
            r = value["range"]
            if (
                not isinstance(r, list)
                or not 2 <= len(r) <= 3
                or not all(isinstance(x, int) and not isinstance(x, bool) for x in r)
            ):
                raise _SpecError(
                    f"{where}.range must be [start, stop] or [start, stop, step] integers, "
                    f"got {r!r}"
                )
            if len(r) == 3 and r[2] == 0:
                raise _SpecError(f"{where}.range step must not be 0, got {r!r}")
            values = list(range(*r))
            if not values:
                raise _SpecError(f"{where}.range {r!r} is empty")
            return values
        if set(value) == {"linspace"}:
            r = value["linspace"]
            ok = isinstance(r, list) and len(r) == 3 and all(_is_number(x) for x in r)
            if not ok or not isinstance(r[2], int) or r[2] < 1:
                raise _SpecError(f"{where}.linspace must be [first, last, count >= 1], got {r!r}")
            a, b, n = float(r[0]), float(r[1]), int(r[2])
            return [a + (b - a) * i / (n - 1) if n > 1 else a for i in range(n)]
        raise _SpecError(
            f"{where} must be a list of values, {{range = [start, stop]}} or "
            f"{{linspace = [first, last, count]}}, got {where}={value!r}"
        )
    raise _SpecError(f"{where} must be a list of values, got {where}={value!r}")


def _draws(sample: dict[str, Any], ranges: dict[str, Any]) -> list[dict[str, Any]]:
    """``n`` reproducible draws from ``ranges`` (one numpy Generator seeded by sample.seed)."""
    import numpy as np

    n = sample.get("n")
    if not isinstance(n, int) or isinstance(n, bool) or not 1 <= n <= _MAX_RUNS:
        raise _SpecError(f"sample.n must be an integer in [1, {_MAX_RUNS}], got sample.n={n!r}")
    seed = sample.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise _SpecError(f"sample.seed must be an integer >= 0, got sample.seed={seed!r}")
    if not ranges:
        raise _SpecError("[sample] needs [ranges]: the keys each draw varies")
    rng = np.random.default_rng(seed)
    columns: dict[str, list[Any]] = {}
    for key, spec in ranges.items():  # file order: adding a key later keeps earlier draws
        where = f"ranges.{key}"
        kind, values = _range_kind(where, spec)
        integer = key == "seed"
        if kind == "uniform":
            lo, hi = values
            if integer:
                if not all(isinstance(x, int) for x in (lo, hi)) or lo < 0:
                    raise _SpecError(f"{where} must be two integers >= 0 for seed, got {spec!r}")
                columns[key] = [int(x) for x in rng.integers(lo, hi, size=n, endpoint=True)]
            else:
                columns[key] = [float(x) for x in rng.uniform(float(lo), float(hi), size=n)]
        else:
            picks = rng.integers(0, len(values), size=n)
            columns[key] = [values[int(i)] for i in picks]
    return [{k: columns[k][i] for k in columns} for i in range(n)]


def _range_kind(where: str, spec: Any) -> tuple[str, list[Any]]:
    if isinstance(spec, dict) and set(spec) == {"choices"} and isinstance(spec["choices"], list):
        if not spec["choices"]:
            raise _SpecError(f"{where}.choices must list at least one value")
        return "choices", spec["choices"]
    if isinstance(spec, dict) and set(spec) == {"uniform"}:
        spec = spec["uniform"]
        if not (isinstance(spec, list) and len(spec) == 2 and all(map(_is_number, spec))):
            raise _SpecError(f"{where}.uniform must be [low, high] numbers, got {spec!r}")
    if isinstance(spec, list) and len(spec) == 2 and all(map(_is_number, spec)):
        lo, hi = spec
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise _SpecError(f"{where} must be [low, high] with low < high, got {where}={spec!r}")
        return "uniform", spec
    if isinstance(spec, list) and spec:
        return "choices", spec
    raise _SpecError(
        f"{where} must be [low, high] (uniform), a list of choices, {{choices = [...]}} or "
        f"{{uniform = [low, high]}}, got {where}={spec!r}"
    )


class _RunChecker:
    """Resolve and check each run with :func:`bas_acc.config.resolve_run_config`.

    The options a run's controller does not take are left out of it (a
    :class:`ConfigWarning`); the checker counts them so the batch reports each
    such warning once, with how many runs it concerns.
    """

    def __init__(self) -> None:
        self.dropped: dict[str, int] = {}

    def resolve(self, base: dict[str, Any], params: dict[str, Any], number: int) -> RunConfig:
        from bas_acc.config import resolve_run_config

        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", ConfigWarning)
                cfg = resolve_run_config(**(base | params))
        except BasAccError as exc:
            label = PlannedRun(number, "", params, RunConfig()).label()
            first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise _SpecError(f"{label}: {first}") from None
        for w in caught:
            if issubclass(w.category, ConfigWarning):
                key = str(w.message).split(" (", 1)[0]
                self.dropped[key] = self.dropped.get(key, 0) + 1
            else:  # pragma: no cover - not ours: pass it on
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        return cfg
