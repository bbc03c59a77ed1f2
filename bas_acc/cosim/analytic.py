"""The paper's plant with no simulator: a scripted lead and the follower model.

The lead moves along a speed profile (its position integrated with Simpson's
rule, which is RK4 for ``ẋ = v(t)``); the follower is whatever state the loop
applies. The gap is ``D = x_lead − x_follower`` (bumper to bumper); ``D ≤ 0``
is a collision and ends the run.

Its run options are ``initial`` (``V_LEAD,V_EGO,GAP``), ``lead`` (a lead profile),
``scenario`` (a bundled scenario whose initial state and scripted lead it takes) and
``platoon`` (N controlled followers, each starting at ``V_LEAD`` and ``GAP`` behind
its predecessor: :func:`bas_acc.cosim.loop.simulate_platoon`).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from bas_acc.config import MAX_SPEED, RunConfig
from bas_acc.cosim.world import BaseWorld, LeadSnapshot, TrafficSnapshot, WorldEvent, WorldSnapshot
from bas_acc.errors import ConfigError, UnsafeInitialStateError, WorldError, check_positive
from bas_acc.lead.scripted import Constant, LeadProfile, Recorded, number_text
from bas_acc.plugins import Option
from bas_acc.vehicle import PAPER_VEHICLE, FollowerState, VehicleParams, acceleration

__all__ = [
    "AnalyticWorld",
    "AnalyticPlatoon",
    "parse_initial",
    "DEFAULT_INITIAL",
    "MAX_GAP",
    "MAX_PLATOON",
]

DEFAULT_INITIAL = (10.0, 18.0, 150.0)  # [m/s, m/s, m] the paper's initial state
MAX_GAP = 1.0e6  # [m]


def parse_initial(text: str) -> tuple[float, float, float]:
    """Parse ``V_LEAD,V_EGO,GAP`` (its domain is checked by :class:`AnalyticWorld`)."""
    parts = text.split(",")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) != 3:
        raise ConfigError(f"initial must be three numbers V_LEAD,V_EGO,GAP, got initial='{text}'")
    return values  # type: ignore[return-value]


def _initial(value: object) -> tuple[float, float, float]:
    """``initial`` as ``(v_lead, v_ego, gap)``: speeds in [0, MAX_SPEED], gap in (0, MAX_GAP]."""
    init = parse_initial(value) if isinstance(value, str) else value
    if not isinstance(init, (tuple, list)) or len(init) != 3:
        raise ConfigError(f"initial must be three numbers V_LEAD,V_EGO,GAP, got initial={value!r}")
    if any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in init):
        raise ConfigError(f"initial must be three numbers V_LEAD,V_EGO,GAP, got initial={value!r}")
    v_l, v_f, gap = (float(x) for x in init)
    for label, v in (("V_LEAD", v_l), ("V_EGO", v_f)):
        if not (math.isfinite(v) and 0.0 <= v <= MAX_SPEED):
            raise ConfigError(
                f"initial {label} must be a speed in [0, {MAX_SPEED:g}] m/s, got initial={value!r}"
            )
    if not (math.isfinite(gap) and 0.0 < gap <= MAX_GAP):
        raise ConfigError(
            f"initial GAP must be a distance in (0, {MAX_GAP:g}] m, got initial={value!r}"
        )
    return (v_l, v_f, gap)


@functools.lru_cache(maxsize=256)
def _lead_profile(spec: str, default_v: float, dt: float) -> Any:
    """The parsed lead profile (cached: a batch checks the same spec for many runs)."""
    from bas_acc.lead.parse import parse_lead_profile
    from bas_acc.lead.scripted import Sinusoid, check_period

    profile = parse_lead_profile(spec, default_v=default_v)
    if isinstance(profile, Sinusoid):
        check_period("lead sinusoid", profile.period, dt, f" in lead='{spec}'")
    return profile


def _scenario_defaults(given: Mapping[str, Any]) -> dict[str, Any]:
    """A bundled scenario's run fields, initial state and scripted lead (paper: none)."""
    from bas_acc.cosim.scenarios import named_scenario, scenario_run_fields

    name = given.get("scenario", "paper")
    if name == "paper":
        return {}  # this world's defaults are the paper's scenario
    scenario = named_scenario(name)
    values: dict[str, Any] = scenario_run_fields(scenario)
    if scenario.initial is not None:
        values["initial"] = tuple(scenario.initial)
    if len(scenario.lead_profile) > 1:  # the scenario's scripted lead, as SUMO is given
        from bas_acc.lead.scripted import Piecewise

        values["lead"] = Piecewise(
            times=tuple(t for t, _ in scenario.lead_profile),
            speeds=tuple(v for _, v in scenario.lead_profile),
        ).spec
        if "initial" in given and "lead" not in given:
            values.pop("lead")  # the user's own initial state: a constant lead
    if "lead" in given and "initial" not in given and "initial" in values:
        v0 = _lead_profile(str(given["lead"]), values["initial"][0],
                           given.get("dt", values["dt"])).v0()  # fmt: skip
        values["initial"] = (v0, *values["initial"][1:])
    return values


def _recorded_defaults(given: Mapping[str, Any], values: Mapping[str, Any]) -> dict[str, Any]:
    """What a replayed lead supplies (its span, the recorded follower, ...), not given ones.

    A recorded initial state that is unsafe for the run's τ_d is refused here, naming
    where it came from (a commercial ACC may have kept a shorter gap than τ_d·v_f).
    """
    dt = given.get("dt", values.get("dt", RunConfig.dt))
    profile = _lead_profile(str(given["lead"]), DEFAULT_INITIAL[0], dt)
    out = {k: v for k, v in profile.run_defaults().items() if k not in given}
    if "initial" in out:
        v_l, v_f, D = out["initial"]
        tau = given.get("tau_d", out.get("tau_d", values.get("tau_d", RunConfig.tau_d)))
        if isinstance(tau, (int, float)) and D - tau * v_f <= 0:
            raise UnsafeInitialStateError(
                f"initial state recorded in lead {profile.spec} must be safe for tau_d={tau:g} s "
                f"(h = D - tau_d*v_f > 0), got h={D - tau * v_f:.3f} m with D={D:g} m, "
                f"v_f={v_f:g} m/s; give initial or a smaller tau_d"
            )
    return out


def _number(value: object) -> object:
    """A number written as text (``--platoon 5``) as a number; integral floats as ints."""
    if isinstance(value, str):
        try:
            value = int(value)
        except ValueError:
            try:
                value = float(value)
            except ValueError:
                return value
    if isinstance(value, float) and value.is_integer():
        return int(value)
    return value


_SCENARIO = Option("scenario", str, "paper", help="a bundled scenario: its initial state and lead")
_INITIAL = Option("initial", str, "10,18,150", unit="m/s,m/s,m",
                  help="V_LEAD,V_EGO,GAP (or a list of three numbers); h(x0) > 0")  # fmt: skip
_LEAD = Option("lead", str, None, help="a lead profile, e.g. brake(v=30, decel=8, at=10)")
MAX_PLATOON = 1000  # followers; more is a typo (and hours of logging)
_PLATOON = Option("platoon", int, None, minimum=1, maximum=MAX_PLATOON,
                  help="N controlled followers behind the lead, each at V_LEAD, GAP")  # fmt: skip


class AnalyticWorld(BaseWorld):
    """A single lead on a scripted profile ahead of the follower, on an endless road."""

    options = (_SCENARIO, _INITIAL, _LEAD, _PLATOON)
    scripted_lead = True

    @classmethod
    def run_defaults(cls, given: Mapping[str, Any]) -> dict[str, Any]:
        """A scenario's duration, dt, v_d, τ_d, initial state and scripted lead (paper: none).

        An ``initial`` given without ``lead`` keeps the lead constant; a ``lead``
        given without ``initial`` starts the scenario's lead at the profile's speed.
        A replayed lead (``mcap``, ``openacc``) then supplies what it recorded (its
        span as the duration, the recorded follower as ``initial``, ...): see
        :meth:`bas_acc.lead.scripted.LeadProfile.run_defaults`.
        """
        values = _scenario_defaults(given)
        if isinstance(given.get("lead"), str):
            values.update(_recorded_defaults(given, values))
        return values

    @classmethod
    def resolve_options(cls, options: dict[str, Any], run: RunConfig) -> dict[str, Any]:
        """``initial`` checked (default the paper's) and safe, ``lead`` parsed and agreeing."""
        scenario = options.get("scenario")
        scenario = "paper" if scenario is None else _SCENARIO.parse(scenario)
        given_initial = options.get("initial")
        initial = _initial(DEFAULT_INITIAL if given_initial is None else given_initial)
        lead = options.get("lead")
        if lead is not None:
            profile = _lead_profile(_LEAD.parse(lead), initial[0], run.dt)
            lead = profile.spec
            profile.check_duration(run.duration)  # a replayed lead: at most its span
            v0 = profile.v0()
            if v0 != initial[0]:
                if given_initial is not None:
                    raise ConfigError(
                        f"initial V_LEAD={number_text(initial[0])} m/s contradicts lead "
                        f"{profile.spec}, which starts at {number_text(v0)} m/s; give one of them"
                    )
                initial = (v0, initial[1], initial[2])
        platoon = options.get("platoon")
        if platoon is not None:
            platoon = _PLATOON.parse(_number(platoon))
            if run.disturbances:
                raise ConfigError(
                    f"disturbances are not yet supported with platoon, got platoon={platoon} "
                    f"and disturbances={list(run.disturbances)}"
                )
        v_f0 = initial[1] if platoon is None else initial[0]  # a platoon starts at V_LEAD
        h0 = initial[2] - run.tau_d * v_f0
        if h0 <= 0:
            raise UnsafeInitialStateError(
                f"initial state must be safe (h = D - tau_d*v_f > 0), got h={h0:.3f} m "
                f"with D={initial[2]:g} m, v_f={v_f0:g} m/s, tau_d={run.tau_d:g} s"
            )
        return {"scenario": scenario, "initial": initial, "lead": lead, "platoon": platoon}

    @classmethod
    def controlled_count(cls, options: Mapping[str, Any]) -> int | None:
        """``platoon`` (None: the single-follower layout)."""
        return options.get("platoon")

    @classmethod
    def from_config(cls, cfg: RunConfig, disturbance: Any = None) -> AnalyticWorld:
        """The run's initial state and lead profile, with its ``lead:`` disturbances on top."""
        from bas_acc.lead.parse import parse_lead_profile

        v_l0 = cfg.initial[0]
        lead = parse_lead_profile(cfg.lead, default_v=v_l0) if cfg.lead else None
        if disturbance is not None and disturbance.lead_specs:
            from bas_acc.disturbances import perturb_lead

            base = lead if lead is not None else Constant(v=v_l0)
            lead = perturb_lead(base, disturbance.lead_specs, seed=cfg.seed)
        initial = cfg.initial
        if cfg.world_option("platoon") is not None:  # every follower starts at the lead's speed
            initial = (initial[0], initial[0], initial[2])
        return cls(initial=initial, lead=lead, dt=cfg.dt)

    def __init__(
        self,
        *,
        initial: tuple[float, float, float] = (10.0, 18.0, 150.0),
        lead: LeadProfile | None = None,
        dt: float = 0.01,
        params: VehicleParams = PAPER_VEHICLE,
        lead_id: str = "lead",
    ) -> None:
        self.dt = check_positive("dt", dt)
        v_l0, v_f0, gap0 = initial
        if gap0 <= 0:
            raise ConfigError(f"initial gap must be > 0, got gap={gap0}")
        self.lead = lead if lead is not None else Constant(v=v_l0)
        self.initial = (self.lead.v0(), float(v_f0), float(gap0))
        self.params = params
        self.lead_id = lead_id
        self._closed = False
        self.reset()

    def reset(self, *, seed: int | None = None) -> WorldSnapshot:
        """Put the follower at x = 0 and the lead ``gap`` ahead; the seed is unused."""
        _, v_f0, gap0 = self.initial
        self._t = 0.0
        self._step = 0
        self._x_l = gap0
        self._v_l, self._a_l = self.lead.speed_accel(0.0)
        self._x_f, self._v_f = 0.0, v_f0
        self._a_f = 0.0
        self._ended: str | None = None
        return self.observe()

    def observe(self) -> WorldSnapshot:
        """Current state; the gap is exact."""
        D = self._x_l - self._x_f
        lead = LeadSnapshot(self.lead_id, self._x_l, self._v_l, self._a_l)
        return WorldSnapshot(self._t, self._x_f, self._v_f, self._a_f, lead, D, self._ended)

    def apply(self, follower: FollowerState | None) -> None:
        """Take the follower state the loop integrated for the end of this step."""
        if follower is None:
            raise ConfigError("the analytic world has no follower model of its own; give a state")
        self._next = follower

    def step(self) -> list[WorldEvent]:
        """Advance the lead by one ``dt`` and move the follower to the applied state."""
        if self._ended is not None:
            raise WorldError(f"the world has ended ({self._ended}); reset() to run again")
        dt = self.dt
        t0 = self._t
        v_mid = self.lead.speed_accel(t0 + 0.5 * dt)[0]
        self._step += 1
        t1 = self._step * dt
        v1, a1 = self.lead.speed_accel(t1)
        self._x_l += dt / 6.0 * (self._v_l + 4.0 * v_mid + v1)
        self._v_l, self._a_l = v1, a1
        nxt = self._next
        self._x_f, self._v_f = nxt.x, nxt.v
        self._a_f = acceleration(nxt.v, nxt.F, self.params)
        self._t = t1
        events: list[WorldEvent] = []
        if self._x_l - self._x_f <= 0.0 and self._ended is None:
            self._ended = "collision"
            events.append(WorldEvent(t1, "collision", {"collider": "ego", "victim": self.lead_id}))
        return events

    def traffic(self) -> TrafficSnapshot:
        """The whole traffic: the lead and the follower (``ego``), speeds [m/s]."""
        return TrafficSnapshot((self.lead_id, "ego"), (self._v_l, self._v_f))

    def attachments(self) -> list[Path]:
        """A recorded lead's file (a cycle CSV, a replayed log or OpenACC file), else nothing."""
        lead: Any = self.lead
        while not isinstance(lead, Recorded) and getattr(lead, "base", None) is not None:
            lead = lead.base  # a lead disturbance wraps the profile it perturbs
        return [Path(lead.path)] if isinstance(lead, Recorded) else []

    def close(self) -> None:
        """Nothing to release."""
        self._closed = True

    def __enter__(self) -> AnalyticWorld:
        return self


class AnalyticPlatoon:
    """A single-follower world as a :class:`~bas_acc.cosim.world.ManyWorld` of ``n`` followers.

    ``f1`` is the world's own follower; ``f{i}`` starts at ``f1``'s initial speed,
    ``vehicle_length`` + ``f1``'s initial gap behind the rear bumper of ``f{i-1}``, and
    is exactly where the loop integrated it (as the analytic world's follower is). Its
    gap is ``x_{i−1} − vehicle_length − x_i``; a gap ≤ 0 is a collision (``collider``
    ``f{i}``, ``victim`` ``f{i-1}``) and ends the run, as the world's own collision does.
    """

    def __init__(
        self,
        world: Any,
        n: int,
        *,
        vehicle_length: float = 4.5,
        params: VehicleParams = PAPER_VEHICLE,
    ) -> None:
        self.world = world
        self.dt = world.dt
        self.vehicles = tuple(f"f{i}" for i in range(1, n + 1))
        self.vehicle_length = vehicle_length
        self.params = params
        self._top: WorldSnapshot | None = None
        self._snaps: tuple[WorldSnapshot, ...] = ()

    def reset(self, *, seed: int | None = None) -> WorldSnapshot:
        """Reset the world and line the followers up behind ``f1``."""
        from bas_acc.vehicle import resistance

        snap = self.world.reset(seed=seed)
        if snap.lead is None or snap.D is None:
            raise ConfigError("a platoon needs a world with a lead ahead of the first follower")
        gap0, v0 = snap.D, snap.ego_v
        a0 = acceleration(v0, resistance(v0, self.params), self.params)
        x = snap.ego_x
        followers = []
        for _ in range(1, len(self.vehicles)):
            x -= self.vehicle_length + gap0
            followers.append((x, v0, a0))
        self._followers = followers
        self._a1 = a0  # f1's acceleration as the loop computes it (its lead's for f2)
        self._top = snap
        self._snaps = self._measure(snap)
        return snap

    def _measure(self, snap: WorldSnapshot) -> tuple[WorldSnapshot, ...]:
        if not self.vehicles:
            return ()
        out = [snap if snap.ended is None else snap._replace(ended=None)]  # the run's end
        L = self.vehicle_length
        names = self.vehicles
        t = snap.t
        ahead_x, ahead_v, ahead_a = snap.ego_x, snap.ego_v, self._a1
        new = tuple.__new__  # the named tuples built without their Python-level __new__
        for i, (x, v, a) in enumerate(self._followers, start=1):
            rear = ahead_x - L
            lead = new(LeadSnapshot, (names[i - 1], rear, ahead_v, ahead_a))
            out.append(new(WorldSnapshot, (t, x, v, a, lead, rear - x, None)))
            ahead_x, ahead_v, ahead_a = x, v, a
        return tuple(out)

    def observe(self) -> WorldSnapshot:
        """The world's snapshot (``f1``'s), ``ended`` set by any follower's collision."""
        return self._top  # type: ignore[return-value]

    def observe_vehicles(self) -> tuple[WorldSnapshot, ...]:
        """One snapshot per follower, ``f1`` first."""
        return self._snaps

    def apply_vehicles(self, states: list[FollowerState | None]) -> None:
        """``f1``'s state to the world; the others are where they were integrated to."""
        self.world.apply(states[0])
        if len(states) == 1:  # f1 alone: nothing follows it
            return
        params = self.params
        s1 = states[0]
        self._a1 = acceleration(s1.v, s1.F, params)  # type: ignore[union-attr]
        self._followers = [
            (s.x, s.v, acceleration(s.v, s.F, params))  # type: ignore[union-attr]
            for s in states[1:]
        ]

    def step(self) -> list[WorldEvent]:
        """Step the world; the first follower gap ≤ 0 is a collision that ends the run."""
        events = []
        for ev in self.world.step():
            if ev.kind == "collision":
                ev = ev._replace(detail={**(ev.detail or {}), "vehicle": self.vehicles[0]})
            events.append(ev)
        snap = self.world.observe()
        snaps = self._measure(snap)
        if snap.ended is None:
            for i in range(1, len(snaps)):
                if snaps[i].D <= 0.0:  # type: ignore[operator]
                    name = self.vehicles[i]
                    detail = {"collider": name, "victim": self.vehicles[i - 1], "vehicle": name}
                    events.append(WorldEvent(snap.t, "collision", detail))
                    snap = snap._replace(ended="collision")
                    break
        self._top = snap
        self._snaps = snaps
        return events

    def close(self) -> None:
        """Close the world."""
        self.world.close()

    def __enter__(self) -> AnalyticPlatoon:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
