"""Disturbances bound to a seed: what the co-simulation loop samples each step.

:func:`make_disturbance` parses specs into a :class:`DisturbanceSet`, whose ``sample(t)``
is the loop's (actuator, sensor_D, sensor_v) at one step time; :func:`realize` gives the
same values for many seeds at once, as arrays (the vectorized kernel's input). One
binding of terms to stream keys and loop slots serves both, so they agree elementwise.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bas_acc.disturbances.channels import CHANNEL_CODE, Channel
from bas_acc.disturbances.lead import LeadEvent, PerturbedLead
from bas_acc.disturbances.parse import parse_disturbance
from bas_acc.disturbances.shapes import EPS_T, Shape
from bas_acc.errors import ConfigError
from bas_acc.lead.scripted import LeadProfile

__all__ = ["DisturbanceSet", "make_disturbance", "realize", "perturb_lead"]

_SLOTS = ("actuator", "sensor_D", "sensor_v")  # the loop's sample() tuple
_SLOT_OF = {Channel.ACTUATOR: 0, Channel.ACTUATOR_FORCE: 0, Channel.SENSOR_D: 1,
            Channel.SENSOR_V: 2}  # fmt: skip
_Bound = tuple[Shape, tuple[int, int]]  # a shape and its stream key (channel code, index)
_Item = tuple[tuple[_Bound, ...], float | None]  # summand of a slot; force dt or None


def _item_evaluator(item: _Item, seed: int) -> Callable[[float], float]:
    terms, dt = item
    fs = [s.evaluator(seed, k) for s, k in terms]
    if dt is None:
        return fs[0]

    def offset(t: float) -> float:  # d_F(t), zero at t = 0
        x = 0.0
        if t > EPS_T:
            for f in fs:
                x += f(t)
        return x

    return lambda t: (offset(t + dt) - offset(t)) / dt  # type: ignore[operator]


def _offset_realize(
    terms: tuple[_Bound, ...], t: NDArray[np.float64], seeds: list[int]
) -> NDArray[np.float64]:
    x = np.zeros((len(seeds), t.size))
    for s, k in terms:
        x += s.realize(t, seeds, k)
    x[:, t <= EPS_T] = 0.0
    return x


def _item_realize(item: _Item, t: NDArray[np.float64], seeds: list[int]) -> NDArray[np.float64]:
    terms, dt = item
    if dt is None:
        return terms[0][0].realize(t, seeds, terms[0][1])
    return (_offset_realize(terms, t + dt, seeds) - _offset_realize(terms, t, seeds)) / dt


class DisturbanceSet:
    """Parsed specs bound to a seed: what the co-simulation loop samples each step.

    Random terms get the stream key (channel code, running index of random terms on
    that channel), so adding a disturbance on another channel, or a bias, leaves a
    realization unchanged; amplitude sweeps with one seed scale one realization.
    """

    def __init__(self, specs: Sequence[str], *, seed: int, dt: float | None = None) -> None:
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ConfigError(f"seed must be an integer >= 0, got seed={seed!r}")
        if dt is not None and (isinstance(dt, bool) or not isinstance(dt, (int, float))
                               or not 0 < dt < math.inf):  # fmt: skip
            raise ConfigError(f"dt must be a finite number > 0 [s], got dt={dt!r}")
        self.seed = int(seed)
        self.dt = None if dt is None else float(dt)
        self.specs: tuple[str, ...] = (specs,) if isinstance(specs, str) else tuple(specs)
        self.channels = tuple(parse_disturbance(s, dt=self.dt) for s in self.specs)
        self.lead_specs: tuple[LeadEvent, ...] = tuple(
            ev for c in self.channels if c.channel is Channel.LEAD for ev in c.terms  # type: ignore[misc]
        )  # fmt: skip
        count: dict[Channel, int] = {}
        self._keys: list[list[tuple[int, int] | None]] = []
        self._slots: tuple[list[_Item], ...] = ([], [], [])
        for text, cd in zip(self.specs, self.channels, strict=True):
            code, keys = CHANNEL_CODE[cd.channel], []
            for term in cd.terms:
                keys.append((code, count.get(cd.channel, 0)) if term.random else None)  # type: ignore[attr-defined]
                count[cd.channel] = count.get(cd.channel, 0) + bool(keys[-1])
            self._keys.append(keys)
            bound = tuple((s, k or (code, 0)) for s, k in zip(cd.terms, keys, strict=True))
            if cd.channel is Channel.ACTUATOR_FORCE:
                if self.dt is None:
                    raise ConfigError(
                        "disturbance channel actuator_force needs the control period: pass dt "
                        f"to make_disturbance, got dt=None for {text!r}"
                    )
                self._slots[0].append((bound, self.dt))
            elif cd.channel is not Channel.LEAD:
                self._slots[_SLOT_OF[cd.channel]].extend(((b,), None) for b in bound)
        fa, fD, fv = ([_item_evaluator(it, self.seed) for it in items] for items in self._slots)
        if max(len(fa), len(fD), len(fv)) <= 1:  # the common case: one term per slot

            def zero(t: float) -> float:
                return 0.0

            a, D, v = (f[0] if f else zero for f in (fa, fD, fv))
            self.sample = lambda t: (a(t), D(t), v(t))  # type: ignore[method-assign]
        else:
            self.sample = lambda t: (  # type: ignore[method-assign]
                _sum(fa, t), _sum(fD, t), _sum(fv, t))  # fmt: skip

    def sample(self, t: float) -> tuple[float, float, float]:
        """Actuator [N/s], sensor gap [m] and sensor speed [m/s] disturbances at ``t`` [s]."""
        raise NotImplementedError  # replaced per instance by a specialized closure

    def __reduce__(self) -> tuple[object, ...]:  # picklable for process pools: rebuilt
        return (_rebuild, (self.specs, self.seed, self.dt))

    def __repr__(self) -> str:
        return f"DisturbanceSet({list(self.specs)!r}, seed={self.seed}, dt={self.dt})"

    def sup_norms(self) -> dict[str, float]:
        """‖d‖∞ per signal channel in its unit (lead excluded; sums are upper bounds)."""
        out: dict[str, float] = {}
        for cd in self.channels:
            if cd.channel is not Channel.LEAD:
                out[cd.channel.value] = out.get(cd.channel.value, 0.0) + cd.sup_norm
        return out

    def describe(self) -> list[dict[str, object]]:
        """The resolved specs, JSON-able: channel, spec, terms (shape, parameters, sup_norm)."""
        out: list[dict[str, object]] = []
        for text, cd, keys in zip(self.specs, self.channels, self._keys, strict=True):
            terms: list[dict[str, object]] = []
            for term, key in zip(cd.terms, keys, strict=True):
                d = {"shape": term.name, **term.params(), "sup_norm": term.sup_norm}  # type: ignore[attr-defined]
                terms.append(d if key is None else {**d, "stream": [self.seed, *key]})
            entry = {"channel": cd.channel.value, "spec": text, "resolved": cd.spec,
                     "terms": terms}  # fmt: skip
            if cd.channel is Channel.LEAD:
                norms = [t["sup_norm"] for t in terms]
                entry["sup_norm"] = None if None in norms else sum(norms)  # type: ignore[arg-type]
                entry["sup_norm_of"] = "lead speed reduction [m/s]"
            else:
                entry["sup_norm"] = cd.sup_norm
            if cd.channel is Channel.ACTUATOR_FORCE:
                entry["dt"] = self.dt
                entry["u_sup_norm_bound"] = 2.0 * cd.sup_norm / self.dt  # type: ignore[operator]
            out.append(entry)
        return out


def _rebuild(specs: tuple[str, ...], seed: int, dt: float | None) -> DisturbanceSet:
    return DisturbanceSet(specs, seed=seed, dt=dt)


def _sum(fs: list[Callable[[float], float]], t: float) -> float:
    x = 0.0
    for f in fs:
        x += f(t)
    return x


def make_disturbance(specs: Sequence[str], *, seed: int, dt: float | None = None) -> DisturbanceSet:
    """Parse ``specs`` and bind them to ``seed``; ``dt`` [s] is the loop's control period.

    ``dt`` is needed by ``actuator_force`` and sets what ``hold=0`` means (one draw
    per step); without it ``hold=0`` resolves to :data:`DEFAULT_DT`.
    """
    return DisturbanceSet(specs, seed=seed, dt=dt)


def realize(
    spec_or_set: str | Sequence[str] | DisturbanceSet,
    t: ArrayLike,
    seeds: Sequence[int],
    *,
    dt: float | None = None,
) -> dict[str, NDArray[np.float64]]:
    """Vectorized realization for many seeds: an (n_seeds, n_t) array per loop slot.

    Keys ``actuator`` [N/s] (``actuator_force`` converted, as in ``sample``),
    ``sensor_D`` [m], ``sensor_v`` [m/s], equal elementwise to
    :meth:`DisturbanceSet.sample` for the same seed; plus ``actuator_force`` [N], the
    offset the integrated F carries, when present. A set's own seed is ignored.
    """
    ds = spec_or_set if isinstance(spec_or_set, DisturbanceSet) else DisturbanceSet(
        spec_or_set, seed=0, dt=dt)  # fmt: skip
    tt = np.asarray(t, dtype=np.float64)
    if tt.ndim != 1:
        raise ConfigError(f"realize needs a 1-D time array [s], got shape {tt.shape}")
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, (int, np.integer)) or s < 0:
            raise ConfigError(f"seeds must be integers >= 0, got seed={s!r}")
    ss = [int(s) for s in seeds]
    out: dict[str, NDArray[np.float64]] = {}
    for name, items in zip(_SLOTS, ds._slots, strict=True):
        out[name] = np.zeros((len(ss), tt.size))
        for it in items:
            out[name] += _item_realize(it, tt, ss)
    force = [terms for terms, dt_ in ds._slots[0] if dt_ is not None]
    if force:
        out["actuator_force"] = np.zeros((len(ss), tt.size))
        for terms in force:
            out["actuator_force"] += _offset_realize(terms, tt, ss)
    return out


def perturb_lead(
    profile: LeadProfile, specs: Sequence[str | LeadEvent], seed: int | None = None
) -> LeadProfile:
    """Apply lead events (``"lead:brake(...)"`` texts or parsed events) in order.

    ``seed`` is reserved for random lead events; brake and stopgo are deterministic.
    """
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
