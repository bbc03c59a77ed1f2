"""Scripted lead speed profiles: constant, steps, sinusoid, hard braking, drive cycle.

A profile is a pure function of time giving the lead's speed [m/s] and
acceleration [m/s²]. Their text form (``constant(v=10)``, ...) is read by
:func:`bas_acc.lead.parse.parse_lead_profile`, which also builds the replays of
recorded leads (:mod:`bas_acc.lead.replay`).
"""

from __future__ import annotations

import bisect
import csv
import math
from dataclasses import dataclass
from pathlib import Path

from bas_acc.errors import ConfigError

__all__ = [
    "LeadProfile",
    "Constant",
    "Steps",
    "Sinusoid",
    "Brake",
    "Piecewise",
    "Recorded",
    "Cycle",
    "check_period",
]


def number_text(x: float) -> str:
    """``x`` in a text form (``%g`` where that is exact, else repr): parses back to ``x``."""
    return f"{x:g}" if float(f"{x:g}") == x else repr(x)


def check_period(what: str, period: float, dt: float, where: str = "") -> None:
    """Refuse a periodic signal faster than the loop can follow: ``period`` >= 2·``dt``.

    The control loop samples every ``dt`` [s]; a shorter period is aliased into
    a different signal (the lead's sinusoid, a disturbance's sine, pulse or
    wave). ``what`` names the signal, ``where`` ends the message (`` in '...'``).
    """
    if period < 2 * dt:
        raise ConfigError(
            f"{what} period must be at least 2*dt={2 * dt:g} s (the control period cannot "
            f"follow a faster signal), got period={period:g}{where}"
        )


def _nums(xs: tuple[float, ...]) -> str:
    """A list field of the text form: numbers joined by ";"."""
    return ";".join(number_text(x) for x in xs)


MAX_SPEED = 100.0  # [m/s] as bas_acc.config.MAX_SPEED (not imported: config imports this lazily)
MAX_ACCEL = 100.0  # [m/s²] about 10 g: beyond any road vehicle


def _check(kind: str, name: str, x: float, *, low: float = 0.0, strict: bool = False,
           high: float = math.inf) -> None:  # fmt: skip
    """Raise unless ``x`` is finite and in ``[low, high]`` (``(low, high]`` if ``strict``)."""
    ok = isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
    if not (ok and (x > low if strict else x >= low) and x <= high):
        rng = "" if low == -math.inf else f" {'>' if strict else '>='} {low:g}"
        rng += f" and <= {high:g}" if high < math.inf else ""
        raise ConfigError(f"lead {kind} {name} must be a finite number{rng}, got {name}={x!r}")


def _check_speeds(kind: str, name: str, xs: tuple[float, ...]) -> None:
    for x in xs:
        _check(kind, name, x, high=MAX_SPEED)


def _check_times(kind: str, name: str, ts: tuple[float, ...]) -> None:
    for x in ts:
        _check(kind, name, x, low=-math.inf)
    if any(b <= a for a, b in zip(ts, ts[1:], strict=False)):
        raise ConfigError(f"lead {kind} times must increase, got {name}={ts}")


class LeadProfile:
    """Base class: ``speed_accel(t) -> (v, a)`` and a text ``spec`` for logging."""

    spec: str = ""

    def speed_accel(self, t: float) -> tuple[float, float]:
        """Lead speed [m/s] and acceleration [m/s²] at time ``t`` [s]."""
        raise NotImplementedError

    def v0(self) -> float:
        """Lead speed [m/s] at t = 0."""
        return self.speed_accel(0.0)[0]

    def run_defaults(self) -> dict[str, object]:
        """Run fields a recording supplies when not given (a replay: its span, ...); else none."""
        return {}

    def check_duration(self, duration: float) -> None:
        """Raise :class:`ConfigError` if a run of ``duration`` [s] outlasts what is defined."""


@dataclass(frozen=True)
class Constant(LeadProfile):
    """Constant lead speed."""

    v: float = 10.0

    def __post_init__(self) -> None:
        _check("constant", "v", self.v, high=MAX_SPEED)

    @property
    def spec(self) -> str:  # type: ignore[override]  # noqa: D102
        return f"constant(v={number_text(self.v)})"

    def speed_accel(self, t: float) -> tuple[float, float]:
        """Constant speed, zero acceleration."""
        return self.v, 0.0


@dataclass(frozen=True)
class Steps(LeadProfile):
    """Speed steps at given times, reached with a bounded acceleration ``accel`` [m/s²]."""

    t: tuple[float, ...]
    v: tuple[float, ...]
    accel: float = 2.0

    def __post_init__(self) -> None:
        if len(self.v) != len(self.t) + 1:
            raise ConfigError(
                "lead steps need one more speed than times, "
                f"got {len(self.t)} times and {len(self.v)} speeds"
            )
        _check_times("steps", "t", self.t)
        _check_speeds("steps", "v", self.v)
        _check("steps", "accel", self.accel, strict=True, high=MAX_ACCEL)

    @property
    def spec(self) -> str:  # type: ignore[override]  # noqa: D102
        return f"steps(t={_nums(self.t)}, v={_nums(self.v)}, accel={number_text(self.accel)})"

    def speed_accel(self, t: float) -> tuple[float, float]:
        """Ramp from one speed to the next at ``accel`` after each step time."""
        v = self.v[0]
        for ti, vi in zip(self.t, self.v[1:], strict=True):
            if t < ti:
                break
            ramp = (vi - v) / self.accel if vi != v else 0.0
            dt = t - ti
            if dt < abs(ramp):
                sign = 1.0 if vi > v else -1.0
                return v + sign * self.accel * dt, sign * self.accel
            v = vi
        return v, 0.0


@dataclass(frozen=True)
class Sinusoid(LeadProfile):
    """``v = mean + amp·sin(2πt/period)``."""

    mean: float = 15.0
    amp: float = 5.0
    period: float = 20.0

    def __post_init__(self) -> None:
        _check("sinusoid", "mean", self.mean, high=MAX_SPEED)
        _check("sinusoid", "amp", self.amp, high=MAX_SPEED)
        _check("sinusoid", "period", self.period, strict=True)
        if self.mean + self.amp > MAX_SPEED:
            raise ConfigError(
                f"lead sinusoid mean + amp must be <= {MAX_SPEED:g} m/s, got "
                f"mean={self.mean}, amp={self.amp}"
            )
        if self.amp > self.mean:
            raise ConfigError(
                f"lead sinusoid amp must be <= mean (no reversing), got amp={self.amp}, "
                f"mean={self.mean}"
            )

    @property
    def spec(self) -> str:  # type: ignore[override]  # noqa: D102
        mean, amp, period = (number_text(x) for x in (self.mean, self.amp, self.period))
        return f"sinusoid(mean={mean}, amp={amp}, period={period})"

    def speed_accel(self, t: float) -> tuple[float, float]:
        """Sinusoidal speed and its derivative."""
        w = 2.0 * math.pi / self.period
        return self.mean + self.amp * math.sin(w * t), self.amp * w * math.cos(w * t)


@dataclass(frozen=True)
class Brake(LeadProfile):
    """Cruise at ``v``, brake at ``decel`` from time ``at`` to a stop, wait ``hold``, go again."""

    v: float = 30.0
    decel: float = 8.0
    at: float = 10.0
    hold: float = 5.0
    accel: float = 2.0

    def __post_init__(self) -> None:
        _check("brake", "v", self.v, high=MAX_SPEED)
        for name in ("decel", "accel"):
            _check("brake", name, getattr(self, name), strict=True, high=MAX_ACCEL)
        for name in ("at", "hold"):
            _check("brake", name, getattr(self, name))

    @property
    def spec(self) -> str:  # type: ignore[override]  # noqa: D102
        v, decel, at, hold, accel = (
            number_text(x) for x in (self.v, self.decel, self.at, self.hold, self.accel)
        )
        return f"brake(v={v}, decel={decel}, at={at}, hold={hold}, accel={accel})"

    def speed_accel(self, t: float) -> tuple[float, float]:
        """Piecewise-linear speed: cruise, brake, stand still, accelerate back to ``v``."""
        if t < self.at:
            return self.v, 0.0
        t_stop = self.at + self.v / self.decel
        if t < t_stop:
            return self.v - self.decel * (t - self.at), -self.decel
        t_go = t_stop + self.hold
        if t < t_go:
            return 0.0, 0.0
        t_back = t_go + self.v / self.accel
        if t < t_back:
            return self.accel * (t - t_go), self.accel
        return self.v, 0.0


@dataclass(frozen=True)
class Piecewise(LeadProfile):
    """Speed linearly interpolated between (time [s], speed [m/s]) breakpoints."""

    times: tuple[float, ...]
    speeds: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.times) != len(self.speeds) or len(self.times) < 2:
            raise ConfigError(
                "lead piecewise needs as many times as speeds, at least two, got "
                f"{len(self.times)} times and {len(self.speeds)} speeds"
            )
        _check_times("piecewise", "t", self.times)
        _check_speeds("piecewise", "v", self.speeds)

    @property
    def spec(self) -> str:  # type: ignore[override]  # noqa: D102
        return f"piecewise(t={_nums(self.times)}, v={_nums(self.speeds)})"

    def speed_accel(self, t: float) -> tuple[float, float]:
        """Linear interpolation; constant before the first and after the last breakpoint."""
        ts, vs = self.times, self.speeds
        if t <= ts[0]:
            return vs[0], 0.0
        if t >= ts[-1]:
            return vs[-1], 0.0
        i = bisect.bisect_right(ts, t) - 1
        a = (vs[i + 1] - vs[i]) / (ts[i + 1] - ts[i])
        return vs[i] + a * (t - ts[i]), a


@dataclass(frozen=True)
class Recorded(Piecewise):
    """A :class:`Piecewise` profile read from the file ``path``, which a run's log attaches."""

    path: Path = Path()


@dataclass(frozen=True)
class Cycle(Recorded):
    """A drive cycle: a :class:`Piecewise` profile read from a CSV of time [s], speed [m/s]."""

    @classmethod
    def from_csv(cls, path: str | Path) -> Cycle:
        """Read a two-column CSV (a header row is allowed)."""
        p = Path(path)
        if not p.is_file():
            raise ConfigError(f"lead cycle path must be an existing CSV file, got path='{p}'")
        times: list[float] = []
        speeds: list[float] = []
        try:
            rows = list(csv.reader(p.read_text(encoding="utf-8").splitlines()))
        except (OSError, UnicodeDecodeError, csv.Error) as exc:
            raise ConfigError(f"{p}: cannot read a time,speed CSV: {exc}") from None
        for i, row in enumerate(rows):
            if not row or row[0].strip().startswith("#"):
                continue
            try:
                t, v = float(row[0]), float(row[1])
            except (ValueError, IndexError):
                if i == 0:
                    continue  # header
                raise ConfigError(
                    f"{p}: line {i + 1} must be 'time,speed' numbers, got {row!r}"
                ) from None
            if not (math.isfinite(t) and math.isfinite(v)):
                raise ConfigError(f"{p}: line {i + 1} must be finite numbers, got {row!r}")
            if times and t <= times[-1]:
                raise ConfigError(f"{p}: times must increase, got {t} after {times[-1]}")
            if not 0 <= v <= MAX_SPEED:
                raise ConfigError(f"{p}: speed must be in [0, {MAX_SPEED:g}] m/s, got {v} at t={t}")
            times.append(t)
            speeds.append(v)
        if len(times) < 2:
            raise ConfigError(f"{p}: a drive cycle needs at least two rows of time,speed")
        return cls(times=tuple(times), speeds=tuple(speeds), path=p)

    @property
    def spec(self) -> str:  # type: ignore[override]  # noqa: D102
        return f"cycle(path={self.path})"
