"""The co-simulation step loop shared by every world.

Each step: observe the world, apply sensor disturbances, compute the command,
add the actuator disturbance to ``u = Ḟ``, integrate the follower, hand the
follower to the world, step the world, record. Safety is judged on the
world's own gap, never on the controller's estimate.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from types import FrameType
from typing import Any, Protocol

from bas_acc.controllers.base import Command, Controller, Observation
from bas_acc.cosim.world import STREAM_END_REASONS, ManyWorld, World, WorldSnapshot
from bas_acc.errors import BasAccError, ConfigError
from bas_acc.interrupt import PENDING, Interrupted, signal_name
from bas_acc.log.topics import EVENT_KINDS, TRAFFIC_HZ
from bas_acc.plugins import PluginError, failure, plugin_name
from bas_acc.vehicle import (
    PAPER_VEHICLE,
    FollowerState,
    VehicleParams,
    acceleration,
    force_for_acceleration,
    resistance,
    step_follower,
)

__all__ = ["Disturbance", "RunResult", "simulate", "simulate_platoon", "stuck_at"]


class Disturbance(Protocol):
    """What the loop asks of a disturbance injector at each step."""

    def sample(self, t: float) -> tuple[float, float, float]:
        """Actuator [N/s], sensor gap [m] and sensor speed [m/s] disturbances at ``t``."""


class _Recorder(Protocol):
    def record(self, step: tuple[Any, ...]) -> None: ...

    def event(self, t: float, kind: str, detail: dict) -> None: ...


@dataclass
class RunResult:
    """How a run ended."""

    reason: str  # "duration", "collision", "ego_arrived", "barrier_state_diverged", ...
    steps: int
    t_end: float
    wall_s: float
    events: list[dict] = field(default_factory=list)


_CLOCK_TOL = 1e-6  # a world's step may differ from dt by this fraction of dt (rounding)


def _real(x: object) -> bool:
    """A finite real number (an int or float, not a bool)."""
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _what(value: object) -> str:
    """``None``, ``str 'fast'``: a returned value, short, for a message."""
    if value is None:
        return "None"
    text = repr(value)
    text = text if len(text) <= 60 else text[:57] + "..."
    return f"{type(value).__name__} {text}"


def _world_dt(world: object) -> float:
    dt = getattr(world, "dt", None)
    if not _real(dt) or not dt > 0:  # type: ignore[operator]
        raise failure(world, "dt", f"is {dt!r}, expected a finite number > 0 [s]")
    return float(dt)  # type: ignore[arg-type]


def _bad_snapshot(snap: object, clock: bool = False) -> str | None:
    """Why ``snap`` is not a usable :class:`WorldSnapshot` (None: it is).

    ``clock``: a many-vehicle world's own snapshot, of which only ``t`` and ``ended`` count.
    """
    if not isinstance(snap, WorldSnapshot):
        return f"{_what(snap)}, expected a WorldSnapshot"
    if snap.ended is not None and not isinstance(snap.ended, str):
        return f"a WorldSnapshot with ended={snap.ended!r}, expected a reason string or None"
    for name in ("t",) if clock else ("t", "ego_x", "ego_v", "ego_a"):
        value = getattr(snap, name)
        if not _real(value):
            return f"a WorldSnapshot with {name}={value!r}, expected a finite number"
    if clock:
        return None
    if snap.D is not None and not _real(snap.D):
        return f"a WorldSnapshot with D={snap.D!r}, expected a finite number or None"
    lead = snap.lead
    if lead is not None:
        if not isinstance(lead, tuple) or len(lead) != 4:
            return f"a WorldSnapshot with lead={_what(lead)}, expected a LeadSnapshot or None"
        for name, value in zip(("x", "v", "a"), lead[1:], strict=True):
            if not _real(value):
                return f"a WorldSnapshot whose lead has {name}={value!r}, expected a finite number"
    return None


def _snapshot(
    world: object, call: str, snap: Any, t: float | None, clock: bool = False
) -> WorldSnapshot:
    """``snap`` if it is a usable snapshot, else the world's :class:`PluginError`."""
    why = _bad_snapshot(snap, clock)
    if why is not None:
        raise failure(world, call, f"returned {why}", t)
    return snap  # type: ignore[no-any-return]


def _bad_command(cmd: object) -> str | None:
    """Why ``cmd`` is not a usable :class:`Command` (None: it is)."""
    if not isinstance(cmd, Command):
        return f"{_what(cmd)}, expected a Command"
    for name in ("u", "F", "a_cmd"):
        value = getattr(cmd, name)
        if not _real(value):
            return f"a Command with {name}={value!r}, expected a finite number"
    return None


def _bad_events(evs: object) -> str | None:
    """Why ``evs`` is not a list of :class:`~bas_acc.cosim.world.WorldEvent` (None: it is)."""
    if not isinstance(evs, (list, tuple)):
        return f"{_what(evs)}, expected a list of WorldEvent"
    for ev in evs:
        t, kind, detail = (getattr(ev, k, None) for k in ("t", "kind", "detail"))
        if not _real(t) or kind not in EVENT_KINDS or not isinstance(detail, (dict, type(None))):
            kinds = ", ".join(sorted(EVENT_KINDS))
            return f"the event {_what(ev)}, expected a WorldEvent(t, kind in {kinds}, detail)"
    return None


def _bad_values(
    controller: object,
    world: object,
    cmd: object,
    snap: object,
    t: float | None,
    evs: object = None,
) -> PluginError | None:
    """The plugin that handed the loop a value it cannot use (a NaN, a wrong type), if any."""
    why = _bad_snapshot(snap)
    if why is not None:
        return failure(world, "observe", f"returned {why}", t)
    if cmd is not None and (why := _bad_command(cmd)) is not None:
        return failure(controller, "step", f"returned {why}", t)
    if evs is not None and (why := _bad_events(evs)) is not None:
        return failure(world, "step", f"returned {why}", t)
    return None


def _bad_platoon(world: object, top: object, snaps: object, n: int, t: float | None
                 ) -> PluginError | None:  # fmt: skip
    """:func:`_bad_values` of a platoon's world: its clock snapshot and one snapshot a vehicle."""
    why = _bad_snapshot(top, clock=True)
    if why is not None:
        return failure(world, "observe", f"returned {why}", t)
    if not isinstance(snaps, (list, tuple)) or len(snaps) != n:
        got = _what(snaps) if not isinstance(snaps, (list, tuple)) else f"{len(snaps)} snapshots"
        return failure(world, "observe_vehicles", f"returned {got}, expected {n} snapshots", t)
    for snap in snaps:  # a vehicle that has left may report NaN: its stream has ended
        ended = getattr(snap, "ended", None)
        if (why := _bad_snapshot(snap, clock=ended is not None)) is not None:
            return failure(world, "observe_vehicles", f"returned {why}", t)
    return None


def _clock_error(world: object, t: float, t_new: float, dt: float) -> PluginError:
    return failure(
        world,
        "step",
        f"moved its clock from t={t:.3f} s to t={t_new:.3f} s, expected t={t + dt:.3f} s "
        f"(one step of dt={dt:g} s)",
    )


def _ended_by(
    exc: BaseException,
    doing: tuple[object, str] | None,
    t: float | None,
    end: dict,
    emit: Callable[[float, str, dict], None],
    diagnose: Callable[[], PluginError | None],
) -> BaseException:
    """What a run that stopped by ``exc`` raises, once its ``error``/``end`` events are out.

    A signal (``KeyboardInterrupt``) ends it ``interrupted``; anything else ``error``,
    as a :class:`PluginError` when a plugin raised (``doing``: the call) or handed over
    a value the loop could not use (``diagnose``), else ``exc`` itself.
    """
    at = 0.0 if t is None else t

    def quietly(kind: str, detail: dict) -> None:
        try:
            emit(at, kind, detail)
        except Exception:  # noqa: BLE001 - the log may be what failed; exc says why
            pass

    if isinstance(exc, KeyboardInterrupt):
        signum = getattr(exc, "signum", None) or (PENDING[0] if PENDING else 2)
        if isinstance(exc, Interrupted) and not exc.detail:  # a step that did not return
            inside = f", in {plugin_name(doing[0])} {doing[1]}" if doing is not None else ""
            exc.detail = f"at t={at:.2f} s{inside}"
        quietly("end", {"reason": "interrupted", **end, "signal": signal_name(signum)})
        return exc
    out: BaseException = exc
    if isinstance(exc, PluginError):
        pass
    elif doing is not None and (isinstance(exc, SystemExit) or not isinstance(exc, BasAccError)):
        out = failure(doing[0], doing[1], exc, t)
    elif doing is None and isinstance(exc, Exception) and not isinstance(exc, BasAccError):
        out = diagnose() or exc
    text = str(out).strip()
    detail = {"message": text.splitlines()[0] if text else type(out).__name__}
    if doing is not None:
        detail["source"] = plugin_name(doing[0])
    quietly("error", detail)
    quietly("end", {"reason": "error", **end})
    return out


def stuck_at(frame: FrameType | None) -> tuple[float | None, int, tuple[object, str] | None] | None:
    """Where a run's loop is in the stack of ``frame``: (t [s], step, the plugin call), or None.

    For :mod:`bas_acc.interrupt`'s watchdog, from another thread, when the main thread's
    step did not return: it reads the loop's own locals, which cost the loop nothing.
    """
    while frame is not None:
        if frame.f_code in _LOOPS:
            values = frame.f_locals
            return values.get("t"), values.get("step", 0), values.get("doing")
        frame = frame.f_back
    return None


def simulate(
    world: World,
    controller: Controller,
    *,
    duration: float,
    tau_d: float,
    recorder: _Recorder | None = None,
    disturbance: Disturbance | None = None,
    params: VehicleParams = PAPER_VEHICLE,
    seed: int | None = None,
    initial: WorldSnapshot | None = None,
    follower_driven_by_world: bool = False,
    progress: Callable[[float], None] | None = None,
) -> RunResult:
    """Run ``controller`` in ``world`` for ``duration`` [s] and record every step.

    The run also ends on a collision, when the world ends (ego or lead left),
    on a non-finite follower state, when the controller's barrier state
    diverges (``controller.diverged``), and after the step during which SIGINT
    or SIGTERM arrived under :func:`bas_acc.interrupt.signals_deferred`
    (``interrupted``, with the signal's name); each reason is recorded as an
    ``end`` event. ``follower_driven_by_world`` lets the simulator's own model drive the
    follower (SUMO baselines); the controller is then only observed, not applied.

    A plugin that fails (raises, calls ``sys.exit``, returns a value of the wrong
    kind, a world whose clock does not advance by ``dt``) ends the run with an
    ``error`` event and an ``end`` event ``reason="error"``, then raises
    :class:`~bas_acc.plugins.PluginError` naming it; an :class:`~bas_acc.interrupt.Interrupted`
    raised out of a step that did not return (see :mod:`bas_acc.interrupt`) ends it
    ``interrupted``.
    """
    wall0 = time.perf_counter()
    dt = _world_dt(world)
    n_steps = int(round(duration / dt))
    lo, hi = dt * (1.0 - _CLOCK_TOL), dt * (1.0 + _CLOCK_TOL)  # one step of the world's clock
    events: list[dict] = []
    in_violation = False
    violation_start = 0.0
    reason = "duration"
    zero = (0.0, 0.0, 0.0)
    sample = disturbance.sample if disturbance is not None else None
    record = recorder.record if recorder is not None else None
    stopping = PENDING  # non-empty once SIGINT/SIGTERM arrived under signals_deferred()

    def emit(t: float, kind: str, detail: dict) -> None:
        events.append({"t": t, "kind": kind, "detail": detail})
        if recorder is not None:
            recorder.event(t, kind, detail)

    # what the loop is calling now (the watchdog of bas_acc.interrupt and the error read it)
    C_STEP = (controller, "step")
    C_STATE = (controller, "barrier_state" if hasattr(controller, "barrier_state") else
               "internal_state")  # fmt: skip
    W_APPLY, W_STEP, W_OBSERVE = (world, "apply"), (world, "step"), (world, "observe")
    W_TRAFFIC = (world, "traffic")
    doing: tuple[object, str] | None = (world, "reset")
    t: float | None = None  # [s] the step's time, once the world has one
    step = 0
    cmd = evs = None
    snap = initial
    try:
        if snap is None:
            snap = world.reset(seed=seed)
        doing = None
        snap = _snapshot(world, "reset", snap, None)
        fs = FollowerState(snap.ego_x, snap.ego_v, resistance(snap.ego_v, params))
        # log, events, disturbances and the controller use time from the run start (SUMO's
        # clock starts when ego is inserted, one step in)
        t0 = snap.t

        def observation(
            s: WorldSnapshot, F: float, a: float, d: tuple[float, float, float]
        ) -> Observation:
            lead = s.lead
            if lead is None or s.D is None:
                return Observation(s.t - t0, s.ego_v + d[2], a, F)
            # positional, in field order: t, v_f, a_f, F, D, v_l, a_l, lead_id (built every step)
            return Observation(s.t - t0, s.ego_v + d[2], a, F, s.D + d[1], lead.v, lead.a, lead.id)

        d = sample(0.0) if sample else zero
        a_f = snap.ego_a if follower_driven_by_world else acceleration(snap.ego_v, fs.F, params)
        obs = observation(snap, fs.F, a_f, d)
        doing = (controller, "reset")
        controller.reset(obs)
        doing = None
        barrier_of = getattr(controller, "barrier_state", None)
        if barrier_of is None:  # a controller with internal_state() only

            def barrier_of() -> tuple[float | None, float | None]:
                s = controller.internal_state()
                return s.get("z"), s.get("beta")

        prev_lead_id = snap.lead.id if snap.lead is not None else None
        # a world that drives the follower itself for a while (an OpenSCENARIO ego before the
        # storyboard activates its controller): the controller is only observed, then reset at
        # the takeover with what it observes
        drives = getattr(world, "drives_follower", None)
        driven = follower_driven_by_world or (drives is not None and drives())
        traffic_of = getattr(world, "traffic", None)  # every vehicle, for /traffic (optional)
        log_traffic = getattr(recorder, "traffic", None) if traffic_of is not None else None
        doing = W_TRAFFIC
        if log_traffic is not None and traffic_of() is None:  # type: ignore[misc]
            log_traffic = None
        doing = None
        traffic_every = max(1, round(1.0 / (TRAFFIC_HZ * dt)))
        t = snap.t - t0
        while True:
            doing = C_STEP
            cmd = controller.step(obs, dt)
            doing = None
            if cmd.__class__ is not Command:
                if not isinstance(cmd, Command):
                    raise failure(
                        controller, "step", f"returned {_what(cmd)}, expected a Command", t
                    )
                cmd = Command._make(tuple.__iter__(cmd))  # its values, not a subclass's code
            u = cmd.u + d[0]
            lead = snap.lead
            D = snap.D
            v = snap.ego_v
            if D is not None:
                h = D - tau_d * v
                th = D / v if v > 1e-9 else None
                if h <= 0.0 and not in_violation:
                    in_violation, violation_start = True, t
                    detail = {"state": "start", "h": h, "D": D, "v": v}
                    if lead is not None and lead.id != prev_lead_id and step > 0:
                        detail["cause"] = "cut_in"  # the new lead appeared inside the unsafe set
                    emit(t, "violation", detail)
                elif h > 0.0 and in_violation:
                    in_violation = False
                    emit(t, "violation", {"state": "end", "duration": t - violation_start})
            else:
                h = th = None
            if record is not None:
                doing = C_STATE
                z, beta = barrier_of()
                doing = None
                if lead is not None:
                    lead_id, lead_x, lead_v, lead_a = lead
                else:
                    lead_id = lead_x = lead_v = lead_a = None
                # one record: bas_acc.log.topics.StepRecord's fields, in its order, as a plain
                # tuple (a StepRecord(...) costs 6.5 k instructions more a step, +4 % of a logged
                # analytic run; a plain tuple 1.3 k more than the 21 arguments it replaces)
                record((
                    t, snap.ego_x, v, a_f, fs.F, lead_id, lead_x, lead_v, lead_a, D, th, h,
                    z, beta, u, cmd.F, cmd.a_cmd, cmd.saturated, d[0], d[1], d[2],
                ))  # fmt: skip
            if log_traffic is not None and step % traffic_every == 0:
                doing = W_TRAFFIC
                traffic = traffic_of()  # type: ignore[misc]
                doing = None
                log_traffic(t, *traffic)
            if snap.ended is not None:
                reason = snap.ended
                break
            if getattr(controller, "diverged", False):
                reason = "barrier_state_diverged"
                break
            if step >= n_steps:
                break
            if stopping:  # a signal: end here, after a whole step on every topic
                reason = "interrupted"
                break
            nxt = step_follower(fs, u, dt, params)
            if not (math.isfinite(nxt.v) and math.isfinite(nxt.x) and math.isfinite(nxt.F)):
                bad = _bad_values(controller, world, cmd, snap, t)
                if bad is not None:  # a NaN the world or the controller handed over
                    raise bad
                reason = "non_finite_state"
                break
            doing = W_APPLY
            world.apply(None if driven else nxt)
            doing = W_STEP
            evs = world.step()
            doing = None
            for ev in evs:
                emit(ev.t - t0, ev.kind, ev.detail or {})
            step += 1
            prev_lead_id = lead.id if lead is not None else None
            doing = W_OBSERVE
            snap = world.observe()
            doing = None
            if snap.__class__ is not WorldSnapshot:
                snap = _snapshot(world, "observe", snap, t)
            if not lo < snap.t - t0 - t < hi:  # also NaN
                raise _clock_error(world, t, snap.t - t0, dt)
            t = snap.t - t0
            if driven:  # the force that SUMO's own model implies
                a_f = snap.ego_a
                F = force_for_acceleration(snap.ego_v, a_f, params)
            else:  # the follower model's acceleration, not the simulator's finite difference
                F = nxt.F
                a_f = acceleration(snap.ego_v, F, params)
            fs = FollowerState(snap.ego_x, snap.ego_v, F)
            d = sample(t) if sample else zero
            obs = observation(snap, fs.F, a_f, d)
            if drives is not None and driven and not follower_driven_by_world and not drives():
                driven = False  # the controller under test takes over from here
                doing = (controller, "reset")
                controller.reset(obs)
                doing = None
            if progress is not None and step % 500 == 0:
                progress(t)
    except BaseException as exc:  # noqa: BLE001 - the log ends with it, then it goes on
        end = {"steps": step}
        raise _ended_by(exc, doing, t, end, emit, lambda: _bad_values(
            controller, world, cmd, snap, t, evs)) from None  # fmt: skip
    if in_violation:
        emit(t, "violation", {"state": "open", "duration": t - violation_start})
    end: dict = {"reason": reason, "steps": step}
    if reason == "interrupted":
        end["signal"] = signal_name(stopping[0])
    emit(t, "end", end)
    return RunResult(
        reason=reason,
        steps=step,
        t_end=t,
        wall_s=time.perf_counter() - wall0,
        events=events,
    )


class _PlatoonRecorder(Protocol):
    def vehicle(self, name: str) -> _Recorder: ...

    def platoon_tick(
        self, t: float, vehicles: list[tuple[float, float, float | None]], lead_x: float | None
    ) -> int: ...

    def event(self, t: float, kind: str, detail: dict) -> None: ...


_GONE = (math.nan, math.nan, None)  # a vehicle that left: not drawn in /scene


def _barrier_of(c: Controller) -> Callable[[], tuple[float | None, float | None]]:
    got = getattr(c, "barrier_state", None)
    if got is not None:
        return got

    def of() -> tuple[float | None, float | None]:
        s = c.internal_state()
        return s.get("z"), s.get("beta")

    return of


def simulate_platoon(
    world: World | ManyWorld,
    controllers: list[Controller],
    *,
    duration: float,
    tau_d: float,
    recorder: _PlatoonRecorder | None = None,
    params: VehicleParams = PAPER_VEHICLE,
    vehicle_length: float = 4.5,
    seed: int | None = None,
    driven_by_world: Sequence[bool] = (),
    progress: Callable[[float], None] | None = None,
) -> RunResult:
    """Run several controlled followers: ``controllers[i]`` drives ``world.vehicles[i]``.

    ``world`` is a :class:`~bas_acc.cosim.world.ManyWorld` (SUMO with a list of egos),
    or a single-follower world, which becomes an analytic platoon of
    ``len(controllers)`` (:class:`~bas_acc.cosim.analytic.AnalyticPlatoon`: ``f1`` the
    world's follower, ``f{i}`` ``vehicle_length`` + the initial gap behind ``f{i-1}``).
    The step of :func:`simulate`, once per vehicle in order: each controller sees its own
    vehicle's measured gap and lead, each follower is integrated by
    :func:`~bas_acc.vehicle.step_follower`; ``driven_by_world[i]`` leaves vehicle ``i``
    to the world's own model (SUMO's ACC, IDM: only observed). Events carry ``vehicle``.
    A collision or a world error ends the run; a vehicle that arrives or leaves ends
    only its own stream (a ``warning`` event with ``vehicle`` and ``reason``), and the
    run ends with ``ego_arrived`` once no controlled vehicle is left. With no
    controllers the world is stepped for ``duration`` and only its events are logged.
    """
    wall0 = time.perf_counter()
    if not hasattr(world, "observe_vehicles"):
        from bas_acc.cosim.analytic import AnalyticPlatoon

        world = AnalyticPlatoon(world, len(controllers), vehicle_length=vehicle_length,
                                params=params)  # fmt: skip
    dt = _world_dt(world)
    names = list(world.vehicles)
    n = len(names)
    if len(controllers) != n:
        raise ConfigError(
            f"need one controller per controlled vehicle ({n}: {', '.join(names)}), "
            f"got {len(controllers)}"
        )
    driven = list(driven_by_world) if driven_by_world else [False] * n
    n_steps = int(round(duration / dt))
    events: list[dict] = []

    def emit(t: float, kind: str, detail: dict) -> None:
        events.append({"t": t, "kind": kind, "detail": detail})
        if recorder is not None:
            recorder.event(t, kind, detail)

    c_steps = [(c, "step") for c in controllers]  # what the loop calls now: see simulate()
    W_APPLY, W_STEP, W_OBSERVE = (world, "apply_vehicles"), (world, "step"), (world, "observe")
    doing: tuple[object, str] | None = (world, "reset")
    t: float | None = None
    step = 0
    top = snaps = None
    lo, hi = dt * (1.0 - _CLOCK_TOL), dt * (1.0 + _CLOCK_TOL)
    try:
        top = _snapshot(world, "reset", world.reset(seed=seed), None, clock=True)
        t0 = top.t
        doing = (world, "observe_vehicles")
        snaps = world.observe_vehicles()
        doing = None
        Fs = [resistance(s.ego_v, params) for s in snaps]
        accs = [s.ego_a if driven[i] else acceleration(s.ego_v, Fs[i], params)
                for i, s in enumerate(snaps)]  # fmt: skip
        active = [True] * n
        in_violation = [False] * n
        violation_start = [0.0] * n
        prev_lead = [s.lead.id if s.lead is not None else None for s in snaps]
        reason = "duration"
        stopping = PENDING
        records = (
            [recorder.vehicle(name).record for name in names] if recorder is not None else None
        )
        barriers = [_barrier_of(c) for c in controllers]
        for i, c in enumerate(controllers):
            s = snaps[i]
            doing = (c, "reset")
            lead = s.lead
            if lead is None or s.D is None:
                c.reset(Observation(0.0, s.ego_v, accs[i], Fs[i]))
            else:
                c.reset(Observation(0.0, s.ego_v, accs[i], Fs[i], s.D, lead.v, lead.a, lead.id))
        doing = None
        watched = [(names[i], c) for i, c in enumerate(controllers) if hasattr(c, "diverged")]
        diverged: list[str] = []
        next_tick = -1  # [ns] when the recorder's /scene or flush is next due
        isfinite = math.isfinite
        # FollowerState(...) runs the named tuple's Python-level __new__; tuple.__new__ is C
        # (per vehicle-step: the generalised loop's cost over the dedicated platoon loop)
        new = tuple.__new__
        stream_end = STREAM_END_REASONS
        # every vehicle's speed for /traffic, where the world reports it and the recorder writes it
        traffic_of = getattr(world, "traffic", None)
        log_traffic = getattr(recorder, "traffic", None) if traffic_of is not None else None
        if log_traffic is not None and traffic_of() is None:  # type: ignore[misc]
            log_traffic = None
        traffic_every = max(1, round(1.0 / (TRAFFIC_HZ * dt)))
        step = 0
        left = n
        t = top.t - t0
        while True:
            commands: list[FollowerState | None] = [None] * n
            scene: list[tuple[float, float, float | None]] | None = None
            if records is not None and n and t * 1e9 >= next_tick - 1:
                scene = []
            finite = True
            for i in range(n):
                if not active[i]:
                    if scene is not None:
                        scene.append(_GONE)
                    continue
                s = snaps[i]
                if s.ended is not None and s.ended in stream_end:
                    active[i] = False
                    left -= 1
                    message = f"{names[i]} left the road ({s.ended}): its stream ends"
                    emit(t, "warning", {"vehicle": names[i], "reason": s.ended, "message": message})
                    if scene is not None:
                        scene.append(_GONE)
                    continue
                lead = s.lead
                D = s.D
                v = s.ego_v
                F = Fs[i]
                c = controllers[i]
                if lead is not None and D is not None:
                    lead_id, lead_x, lead_v, lead_a = lead
                    obs = Observation(t, v, accs[i], F, D, lead_v, lead_a, lead_id)
                    doing = c_steps[i]
                    cmd: Command = c.step(obs, dt)
                    doing = None
                    h = D - tau_d * v
                    th = D / v if v > 1e-9 else None
                    if h <= 0.0 and not in_violation[i]:
                        in_violation[i], violation_start[i] = True, t
                        detail = {"vehicle": names[i], "state": "start", "h": h, "D": D, "v": v}
                        if lead_id != prev_lead[i] and step > 0:
                            detail["cause"] = "cut_in"
                        emit(t, "violation", detail)
                    elif h > 0.0 and in_violation[i]:
                        in_violation[i] = False
                        emit(t, "violation", {"vehicle": names[i], "state": "end",
                                              "duration": t - violation_start[i]})  # fmt: skip
                    prev_lead[i] = lead_id
                else:
                    doing = c_steps[i]
                    cmd = c.step(Observation(t, v, accs[i], F), dt)
                    doing = None
                    lead_id = lead_x = lead_v = lead_a = th = h = None
                    prev_lead[i] = None
                if cmd.__class__ is not Command and (why := _bad_command(cmd)) is not None:
                    raise failure(c, "step", f"returned {why} ({names[i]})", t)
                u = cmd.u
                if records is not None:
                    z, beta = barriers[i]()
                    records[i]((
                        t, s.ego_x, v, accs[i], F, lead_id, lead_x, lead_v, lead_a, D, th, h,
                        z, beta, u, cmd.F, cmd.a_cmd, cmd.saturated, 0.0, 0.0, 0.0,
                    ))  # fmt: skip
                    if scene is not None:
                        scene.append((s.ego_x, v, h))
                if not driven[i]:
                    nx = step_follower(new(FollowerState, (s.ego_x, v, F)), u, dt, params)
                    if not (isfinite(nx.v) and isfinite(nx.x) and isfinite(nx.F)):
                        finite = False
                    commands[i] = nx
            if log_traffic is not None and step % traffic_every == 0:
                log_traffic(t, *traffic_of())  # type: ignore[misc]
            if scene is not None:
                first = snaps[0].lead
                lead_x = first.x if first is not None and active[0] else None
                next_tick = recorder.platoon_tick(t, scene, lead_x)  # type: ignore[union-attr]
            if top.ended is not None:
                reason = top.ended
                break
            if n and not left:
                reason = "ego_arrived"
                break
            if watched:
                diverged = [name for name, c in watched if c.diverged]  # type: ignore[attr-defined]
            if diverged:
                reason = "barrier_state_diverged"
                break
            if step >= n_steps:
                break
            if stopping:
                reason = "interrupted"
                break
            if not finite:
                reason = "non_finite_state"
                break
            doing = W_APPLY
            world.apply_vehicles(commands)
            doing = W_STEP
            evs = world.step()
            doing = None
            if (why := _bad_events(evs)) is not None:
                raise failure(world, "step", f"returned {why}", t)
            for ev in evs:
                emit(ev.t - t0, ev.kind, ev.detail or {})
            step += 1
            doing = W_OBSERVE
            top = world.observe()
            snaps = world.observe_vehicles()
            doing = None
            if top.__class__ is not WorldSnapshot:
                top = _snapshot(world, "observe", top, t, clock=True)
            if not lo < top.t - t0 - t < hi:  # also NaN
                raise _clock_error(world, t, top.t - t0, dt)
            t = top.t - t0
            for i in range(n):
                if driven[i]:  # the force that the world's own model implies
                    a = snaps[i].ego_a
                    accs[i] = a
                    Fs[i] = force_for_acceleration(snaps[i].ego_v, a, params)
                elif commands[i] is not None:  # the follower model's, not a finite difference
                    F = commands[i].F  # type: ignore[union-attr]
                    Fs[i] = F
                    accs[i] = acceleration(snaps[i].ego_v, F, params)
            if progress is not None and step % 500 == 0:
                progress(t)
    except BaseException as exc:  # noqa: BLE001 - the log ends with it, then it goes on
        end = {"steps": step, "vehicles": n}
        raise _ended_by(
            exc, doing, t, end, emit, lambda: _bad_platoon(world, top, snaps, n, t)
        ) from None
    t_end = t
    for i in range(n):
        if in_violation[i]:
            emit(t_end, "violation", {"vehicle": names[i], "state": "open",
                                      "duration": t_end - violation_start[i]})  # fmt: skip
    end: dict = {"reason": reason, "steps": step, "vehicles": n}
    if reason == "barrier_state_diverged":
        end["diverged"] = diverged
    if reason == "interrupted":
        end["signal"] = signal_name(stopping[0])
    emit(t_end, "end", end)
    return RunResult(
        reason=reason, steps=step, t_end=t_end, wall_s=time.perf_counter() - wall0, events=events
    )


_LOOPS = (simulate.__code__, simulate_platoon.__code__)
