"""Disturbance injectors for IS³ tests: actuator, sensor and lead behaviour, seeded.

A disturbance is one text spec per channel, a sum of shapes::

    actuator:uniform(amp=10*M*g, hold=0.1)
    sensor_D:gauss(sigma=0.5, clip=1.5)+bias(value=0.2)
    lead:brake(at=30, decel=6, hold=3)

Channels: ``actuator`` adds to ``u = Ḟ`` [N/s] (the paper's disturbance);
``actuator_force`` is an offset ``d_F`` [N] on the wheel force ``F``, fed to the
loop as the force rate ``(d_F(t+dt) − d_F(t))/dt`` so that the integrated ``F``
carries ``d_F(t_k)`` at every step time ``t_k > 0`` (``d_F(0) = 0``: the offset
enters during the first step); ``sensor_D`` [m] and ``sensor_v`` [m/s] add to the
measured gap and follower speed; ``lead`` perturbs a scripted lead profile
(:func:`perturb_lead`). Parameter values are numbers or products/quotients of
numbers and the constants ``M`` = 1650 [kg] and ``g`` = 9.81 [m/s²].

Every shape knows its sup-norm ‖d‖∞ from its parameters. Random shapes hold one
draw per block ``k = floor((t + 1e-9)/hold)``; the draw is a function of (seed,
channel, term, k) only, never of how often :meth:`DisturbanceSet.sample` ran, so
every world, time step and machine sees the same realization (same NumPy).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from bas_acc.disturbances.channels import Channel
from bas_acc.errors import ConfigError
from bas_acc.lead.scripted import LeadProfile, number_text

__all__ = [
    "EPS_T", "CHUNK",  # time tolerance and draw chunks
    "Shape", "Uniform", "Decaying", "Sine", "Step", "Pulse", "Gauss", "Bias",  # signal shapes
    "ChannelDisturbance",
    "LeadEvent", "LeadBrake", "LeadStopGo", "PerturbedLead", "perturb_lead",  # lead behaviour
]  # fmt: skip

EPS_T = 1e-9  # [s] a time within EPS_T before a block edge or event counts as past it
CHUNK = 4096  # draws generated at once, by chunk index = block // CHUNK
_CHUNK_BITS = 12


# ---------------------------------------------------------------------------- shapes


class _Params:
    """Frozen-dataclass mixin: range checks from ``_rules``, sup-norm, canonical text."""

    name: ClassVar[str] = ""
    _prefix: ClassVar[str] = ""  # "lead " for lead events, in messages
    _rules: ClassVar[dict[str, str]] = {}  # field -> ">= 0" | "> 0" | "any"
    _sup: ClassVar[str] = "amp"  # the field whose absolute value is the sup-norm
    random: ClassVar[bool] = False  # draws from the seeded stream

    def __post_init__(self) -> None:
        for field, rule in self._rules.items():
            v = getattr(self, field)
            ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            if not (ok and (rule == "any" or (v >= 0 if rule == ">= 0" else v > 0))):
                rng = "" if rule == "any" else f" {rule}"
                raise ConfigError(
                    f"disturbance {self.label()} {field} must be a finite "
                    f"number{rng}, got {field}={v!r}"
                )
            object.__setattr__(self, field, float(v))

    @property
    def sup_norm(self) -> float | None:
        """‖d‖∞ over t ≥ 0 [channel unit], exact from the parameters."""
        return abs(getattr(self, self._sup))  # type: ignore[no-any-return]

    def params(self) -> dict[str, float]:
        """The numeric parameters."""
        return asdict(self)  # type: ignore[call-overload, no-any-return]

    @property
    def spec(self) -> str:
        """Canonical text form (parses back to an equal object)."""
        args = ", ".join(f"{k}={number_text(v)}" for k, v in self.params().items())
        return f"{self.name}({args})"

    @classmethod
    def label(cls) -> str:
        """The name in messages: ``uniform``, or ``lead brake`` for a lead event."""
        return cls._prefix + cls.name


class Shape(_Params):
    """A disturbance signal ``d(t)`` on one channel, in that channel's unit."""

    def evaluator(self, seed: int, key: tuple[int, int]) -> Callable[[float], float]:
        """A fast scalar ``d(t)`` of ``t`` [s] for one seed and stream key (plain floats)."""
        raise NotImplementedError

    def realize(
        self, t: NDArray[np.float64], seeds: Sequence[int], key: tuple[int, int]
    ) -> NDArray[np.float64]:
        """``d(t)`` per seed, shape (n_seeds, n_t), equal to :meth:`evaluator`'s values."""
        f = self.evaluator(0, key)  # deterministic shapes: the same scalar code, per t
        return np.tile(np.array([f(x) for x in t.tolist()], dtype=np.float64), (len(seeds), 1))


def _draws(kind: str, seed: int, key: tuple[int, int], chunk: int) -> NDArray[np.float64]:
    """Standard draws of one chunk: uniform in [−1, 1) or standard normal."""
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([seed, *key, chunk])))
    return rng.uniform(-1.0, 1.0, CHUNK) if kind == "uniform" else rng.standard_normal(CHUNK)


class _Held(Shape):
    """A random shape: one draw per block ``floor((t + EPS_T)/hold)``, zero for t < 0."""

    random = True
    hold: float

    def _chunk(self, seed: int, key: tuple[int, int], c: int) -> NDArray[np.float64]:
        return self.amp * _draws("uniform", seed, key, c)  # type: ignore[attr-defined, no-any-return]

    def evaluator(self, seed: int, key: tuple[int, int]) -> Callable[[float], float]:  # noqa: D102
        hold, chunk_of, mask = self.hold, self._chunk, CHUNK - 1
        cache: list = [-1, []]

        def d(t: float) -> float:
            if t < 0.0:
                return 0.0
            b = int((t + EPS_T) / hold)
            if b >> _CHUNK_BITS != cache[0]:
                cache[0] = b >> _CHUNK_BITS
                cache[1] = chunk_of(seed, key, cache[0]).tolist()
            return cache[1][b & mask]  # type: ignore[no-any-return]

        return d

    def realize(  # noqa: D102
        self, t: NDArray[np.float64], seeds: Sequence[int], key: tuple[int, int]
    ) -> NDArray[np.float64]:
        valid = t >= 0.0
        blocks = np.zeros(t.shape, np.int64)
        blocks[valid] = np.floor((t[valid] + EPS_T) / self.hold).astype(np.int64)
        chunks, idx = blocks >> _CHUNK_BITS, blocks & (CHUNK - 1)
        out = np.zeros((len(seeds), t.size))
        for c in np.unique(chunks[valid]).tolist():
            m = valid & (chunks == c)
            for i, s in enumerate(seeds):
                out[i, m] = self._chunk(s, key, c)[idx[m]]
        return out


@dataclass(frozen=True)
class Uniform(_Held):
    """Uniform in [−amp, amp], redrawn every ``hold`` [s]; ‖d‖∞ = amp."""

    amp: float
    hold: float
    name: ClassVar[str] = "uniform"
    _rules: ClassVar[dict[str, str]] = {"amp": ">= 0", "hold": "> 0"}


@dataclass(frozen=True)
class Decaying(Uniform):
    """:class:`Uniform` times exp(−rate·t), rate [1/s]; ‖d‖∞ = amp (approached as t → 0)."""

    rate: float
    name: ClassVar[str] = "decaying"
    _rules: ClassVar[dict[str, str]] = {"amp": ">= 0", "hold": "> 0", "rate": ">= 0"}

    def evaluator(self, seed: int, key: tuple[int, int]) -> Callable[[float], float]:  # noqa: D102
        held, nr, exp = super().evaluator(seed, key), -self.rate, math.exp
        return lambda t: held(t) * exp(nr * t)

    def realize(  # noqa: D102
        self, t: NDArray[np.float64], seeds: Sequence[int], key: tuple[int, int]
    ) -> NDArray[np.float64]:
        nr = -self.rate
        decay = np.array([math.exp(nr * x) for x in t.tolist()], dtype=np.float64)
        return super().realize(t, seeds, key) * decay


@dataclass(frozen=True)
class Gauss(_Held):
    """N(0, sigma²) clipped to [−clip, clip], redrawn every ``hold`` [s]; ‖d‖∞ = clip."""

    sigma: float
    clip: float
    hold: float
    name: ClassVar[str] = "gauss"
    _rules: ClassVar[dict[str, str]] = {"sigma": ">= 0", "clip": ">= 0", "hold": "> 0"}

    @property
    def sup_norm(self) -> float:  # type: ignore[override]  # noqa: D102
        return self.clip if self.sigma > 0 else 0.0

    def _chunk(self, seed: int, key: tuple[int, int], c: int) -> NDArray[np.float64]:
        return np.clip(self.sigma * _draws("normal", seed, key, c), -self.clip, self.clip)


@dataclass(frozen=True)
class Sine(Shape):
    """``amp·sin(2π·t/period + phase)``, period [s], phase [rad]; ‖d‖∞ = amp."""

    amp: float
    period: float
    phase: float = 0.0
    name: ClassVar[str] = "sine"
    _rules: ClassVar[dict[str, str]] = {"amp": ">= 0", "period": "> 0", "phase": "any"}

    def evaluator(self, seed: int, key: tuple[int, int]) -> Callable[[float], float]:  # noqa: D102
        amp, w, ph, sin = self.amp, 2.0 * math.pi / self.period, self.phase, math.sin
        return lambda t: amp * sin(w * t + ph)


@dataclass(frozen=True)
class Step(Shape):
    """0 before ``at`` [s], ``amp`` from then on; ‖d‖∞ = amp."""

    amp: float
    at: float
    name: ClassVar[str] = "step"
    _rules: ClassVar[dict[str, str]] = {"amp": ">= 0", "at": ">= 0"}

    def evaluator(self, seed: int, key: tuple[int, int]) -> Callable[[float], float]:  # noqa: D102
        amp, at = self.amp, self.at
        return lambda t: amp if t + EPS_T >= at else 0.0


@dataclass(frozen=True)
class Pulse(Shape):
    """Pulse train: ``amp`` during the first ``width`` [s] of every ``period`` [s] from ``at``.

    0 before ``at`` and between pulses; ‖d‖∞ = amp.
    """

    amp: float
    period: float
    width: float
    at: float = 0.0
    name: ClassVar[str] = "pulse"
    _rules: ClassVar[dict[str, str]] = {"amp": ">= 0", "period": "> 0", "width": "> 0",
                                        "at": ">= 0"}  # fmt: skip

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.width > self.period:
            raise ConfigError(
                f"disturbance pulse width must be in (0, period={number_text(self.period)}], "
                f"got width={self.width!r}"
            )

    def evaluator(self, seed: int, key: tuple[int, int]) -> Callable[[float], float]:  # noqa: D102
        amp, period, width, at0, fmod = self.amp, self.period, self.width, self.at - EPS_T, math.fmod  # noqa: E501  # fmt: skip
        return lambda t: amp if t >= at0 and fmod(t - at0, period) < width else 0.0


@dataclass(frozen=True)
class Bias(Shape):
    """A constant ``value`` (signed); ‖d‖∞ = |value|."""

    value: float
    name: ClassVar[str] = "bias"
    _rules: ClassVar[dict[str, str]] = {"value": "any"}
    _sup: ClassVar[str] = "value"

    def evaluator(self, seed: int, key: tuple[int, int]) -> Callable[[float], float]:  # noqa: D102
        value = self.value
        return lambda t: value


@dataclass(frozen=True)
class ChannelDisturbance:
    """A sum of shapes (or, on ``lead``, of lead events) on one channel.

    ``sup_norm`` is Σ‖term‖∞ with the biases merged first (|Σ bias| + Σ others):
    an upper bound, exact when the terms can peak together with one sign (e.g. one
    random or sine term plus biases).
    """

    channel: Channel
    terms: tuple[Shape, ...]

    @property
    def sup_norm(self) -> float:  # noqa: D102
        bias = sum(s.value for s in self.terms if isinstance(s, Bias))
        return abs(bias) + sum(s.sup_norm for s in self.terms if not isinstance(s, Bias))

    @property
    def spec(self) -> str:
        """Canonical text form."""
        return f"{self.channel.value}:" + "+".join(s.spec for s in self.terms)


# ---------------------------------------------------------------------------- lead


class LeadEvent(_Params):
    """A lead behaviour applied on top of a :class:`LeadProfile` (speed kept ≥ 0)."""

    _prefix: ClassVar[str] = "lead "

    def modify(self, base: LeadProfile, t: float) -> tuple[float, float]:
        """Perturbed speed [m/s] and acceleration [m/s²] at ``t`` [s]."""
        raise NotImplementedError


@dataclass(frozen=True)
class LeadBrake(LeadEvent):
    """From ``at`` [s] brake at ``decel`` [m/s²] to a stop and stand ``hold`` [s].

    Then accelerate at ``accel`` [m/s²] until back on the base profile: the speed
    is min(base, braking envelope), so the lead never goes faster than its profile.
    """

    at: float
    decel: float
    hold: float
    accel: float = 2.0
    name: ClassVar[str] = "brake"
    _rules: ClassVar[dict[str, str]] = {"at": ">= 0", "decel": "> 0", "hold": ">= 0",
                                        "accel": "> 0"}  # fmt: skip

    @property
    def sup_norm(self) -> float | None:  # noqa: D102
        return None  # down to a standstill: the base profile's speed

    def modify(self, base: LeadProfile, t: float) -> tuple[float, float]:  # noqa: D102
        vb, ab = base.speed_accel(t)
        if t < self.at:
            return vb, ab
        v_at = base.speed_accel(self.at)[0]
        t_stop = self.at + v_at / self.decel
        t_go = t_stop + self.hold
        if t < t_stop:
            env, ea = v_at - self.decel * (t - self.at), -self.decel
        elif t < t_go:
            env, ea = 0.0, 0.0
        else:
            env, ea = self.accel * (t - t_go), self.accel
        return (max(vb, 0.0), ab) if vb <= env else (max(env, 0.0), ea)


@dataclass(frozen=True)
class LeadStopGo(LeadEvent):
    """Stop-and-go wave from ``at`` [s]: speed lowered by amp·(1 − cos(2π(t − at)/period))/2.

    Floored at 0, so amp [m/s] ≥ the base speed means a full stop every ``period`` [s].
    """

    period: float
    amp: float
    at: float = 0.0
    name: ClassVar[str] = "stopgo"
    _rules: ClassVar[dict[str, str]] = {"period": "> 0", "amp": ">= 0", "at": ">= 0"}

    def modify(self, base: LeadProfile, t: float) -> tuple[float, float]:  # noqa: D102
        vb, ab = base.speed_accel(t)
        if t < self.at:
            return vb, ab
        w = 2.0 * math.pi / self.period
        ph = w * (t - self.at)
        v = vb - 0.5 * self.amp * (1.0 - math.cos(ph))
        return (0.0, 0.0) if v <= 0.0 else (v, ab - 0.5 * self.amp * w * math.sin(ph))


@dataclass(frozen=True)
class PerturbedLead(LeadProfile):
    """A lead profile with one :class:`LeadEvent` on top."""

    base: LeadProfile
    event: LeadEvent

    @property
    def spec(self) -> str:  # type: ignore[override]  # noqa: D102
        return f"{self.base.spec} + lead:{self.event.spec}"

    def speed_accel(self, t: float) -> tuple[float, float]:
        """Lead speed [m/s] and acceleration [m/s²] at ``t`` [s]."""
        return self.event.modify(self.base, t)


def perturb_lead(
    profile: LeadProfile, specs: Sequence[str | LeadEvent], seed: int | None = None
) -> LeadProfile:
    """Apply lead events (``"lead:brake(...)"`` texts or parsed events) in order.

    ``seed`` is reserved for random lead events; brake and stopgo are deterministic.
    """
    from bas_acc.disturbances.parse import parse_disturbance  # parse.py imports this module

    for s in specs:
        if isinstance(s, LeadEvent):
            events: tuple[object, ...] = (s,)
        else:
            parsed = parse_disturbance(s if ":" in s else f"lead:{s}")
            if parsed.channel is not Channel.LEAD:
                raise ConfigError(f"perturb_lead takes lead specs only, got {s!r}")
            events = parsed.terms
        for ev in events:
            profile = PerturbedLead(profile, ev)  # type: ignore[arg-type]
    return profile
