"""Disturbance signals ``d(t)`` on one channel, each with its sup-norm, and their sum.

Every shape knows its sup-norm ‖d‖∞ exactly from its parameters, so a test can state
the disturbance bound it applies. Random shapes hold one draw per block
``k = floor((t + EPS_T)/hold)``, taken from NumPy's PCG64 seeded with (seed, stream key,
``k // CHUNK``): a function of those only, never of how often or in which order ``d`` is
evaluated, so every world, time step and machine sees the same realization (same NumPy).
:class:`Params` (range checks, sup-norm, canonical text) is shared with the lead events.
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
from bas_acc.lead.scripted import check_period, number_text

__all__ = [
    "EPS_T", "CHUNK",  # time tolerance and draw chunks
    "Params", "Shape", "Uniform", "Decaying", "Sine", "Step", "Pulse", "Gauss", "Bias",
    "ChannelDisturbance",
]  # fmt: skip

EPS_T = 1e-9  # [s] a time within EPS_T before a block edge or event counts as past it
CHUNK = 4096  # draws generated at once, by chunk index = block // CHUNK
_CHUNK_BITS = 12


class Params:
    """Frozen-dataclass mixin: range checks from ``_rules``, sup-norm, canonical text.

    The base of the shapes and of the lead events; a subclass sets ``name`` and the
    hooks ``_rules``, ``_sup`` and ``_prefix``.
    """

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

    def check_dt(self, dt: float, where: str = "") -> None:
        """Refuse a ``period`` shorter than two control periods ``dt`` [s] (it would alias).

        The rule of the lead's sinusoid (:func:`bas_acc.lead.scripted.check_period`);
        a term without a period passes.
        """
        period = getattr(self, "period", None)
        if period is not None:
            check_period(f"disturbance {self.label()}", period, dt, where)

    @classmethod
    def label(cls) -> str:
        """The name in messages: ``uniform``, or ``lead brake`` for a lead event."""
        return cls._prefix + cls.name


class Shape(Params):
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

    def check_dt(self, dt: float, where: str = "") -> None:
        """Check every term against the control period ``dt`` [s] (:meth:`Params.check_dt`)."""
        for term in self.terms:
            term.check_dt(dt, where)
