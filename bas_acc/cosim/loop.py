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
from typing import Any, Protocol

from bas_acc.controllers.base import Command, Controller, Observation
from bas_acc.cosim.world import STREAM_END_REASONS, ManyWorld, World, WorldSnapshot
from bas_acc.errors import ConfigError
from bas_acc.interrupt import PENDING, signal_name
from bas_acc.log.topics import TRAFFIC_HZ
from bas_acc.vehicle import (
    PAPER_VEHICLE,
    FollowerState,
    VehicleParams,
    acceleration,
    force_for_acceleration,
    resistance,
    step_follower,
)

__all__ = ["Disturbance", "RunResult", "simulate", "simulate_platoon"]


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
    """
    wall0 = time.perf_counter()
    dt = world.dt
    n_steps = int(round(duration / dt))
    snap = world.reset(seed=seed) if initial is None else initial
    fs = FollowerState(snap.ego_x, snap.ego_v, resistance(snap.ego_v, params))
    # log, events, disturbances and the controller use time from the run start (SUMO's
    # clock starts when ego is inserted, one step in)
    t0 = snap.t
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
    controller.reset(obs)
    barrier_of = getattr(controller, "barrier_state", None)
    if barrier_of is None:  # a controller with internal_state() only

        def barrier_of() -> tuple[float | None, float | None]:
            s = controller.internal_state()
            return s.get("z"), s.get("beta")

    step = 0
    prev_lead_id = snap.lead.id if snap.lead is not None else None
    # a world that drives the follower itself for a while (an OpenSCENARIO ego before the
    # storyboard activates its controller): the controller is only observed, then reset at
    # the takeover with what it observes
    drives = getattr(world, "drives_follower", None)
    driven = follower_driven_by_world or (drives is not None and drives())
    traffic_of = getattr(world, "traffic", None)  # every vehicle, for /traffic (optional)
    log_traffic = getattr(recorder, "traffic", None) if traffic_of is not None else None
    if log_traffic is not None and traffic_of() is None:  # type: ignore[misc]
        log_traffic = None
    traffic_every = max(1, round(1.0 / (TRAFFIC_HZ * dt)))
    while True:
        t = snap.t - t0
        cmd: Command = controller.step(obs, dt)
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
            z, beta = barrier_of()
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
            log_traffic(t, *traffic_of())  # type: ignore[misc]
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
            reason = "non_finite_state"
            break
        world.apply(None if driven else nxt)
        for ev in world.step():
            emit(ev.t - t0, ev.kind, ev.detail or {})
        step += 1
        prev_lead_id = lead.id if lead is not None else None
        snap = world.observe()
        if driven:  # the force that SUMO's own model implies
            a_f = snap.ego_a
            F = force_for_acceleration(snap.ego_v, a_f, params)
        else:  # the follower model's acceleration, not the simulator's finite difference
            F = nxt.F
            a_f = acceleration(snap.ego_v, F, params)
        fs = FollowerState(snap.ego_x, snap.ego_v, F)
        d = sample(snap.t - t0) if sample else zero
        obs = observation(snap, fs.F, a_f, d)
        if drives is not None and driven and not follower_driven_by_world and not drives():
            driven = False  # the controller under test takes over from here
            controller.reset(obs)
        if progress is not None and step % 500 == 0:
            progress(snap.t - t0)
    if in_violation:
        t_end = snap.t - t0
        emit(t_end, "violation", {"state": "open", "duration": t_end - violation_start})
    end: dict = {"reason": reason, "steps": step}
    if reason == "interrupted":
        end["signal"] = signal_name(stopping[0])
    emit(snap.t - t0, "end", end)
    return RunResult(
        reason=reason,
        steps=step,
        t_end=snap.t - t0,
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
    dt = world.dt
    names = list(world.vehicles)
    n = len(names)
    if len(controllers) != n:
        raise ConfigError(
            f"need one controller per controlled vehicle ({n}: {', '.join(names)}), "
            f"got {len(controllers)}"
        )
    driven = list(driven_by_world) if driven_by_world else [False] * n
    n_steps = int(round(duration / dt))
    top = world.reset(seed=seed)
    t0 = top.t
    snaps = world.observe_vehicles()
    Fs = [resistance(s.ego_v, params) for s in snaps]
    accs = [s.ego_a if driven[i] else acceleration(s.ego_v, Fs[i], params)
            for i, s in enumerate(snaps)]  # fmt: skip
    active = [True] * n
    events: list[dict] = []
    in_violation = [False] * n
    violation_start = [0.0] * n
    prev_lead = [s.lead.id if s.lead is not None else None for s in snaps]
    reason = "duration"
    stopping = PENDING
    records = [recorder.vehicle(name).record for name in names] if recorder is not None else None

    def emit(t: float, kind: str, detail: dict) -> None:
        events.append({"t": t, "kind": kind, "detail": detail})
        if recorder is not None:
            recorder.event(t, kind, detail)

    barriers = [_barrier_of(c) for c in controllers]
    for i, c in enumerate(controllers):
        s = snaps[i]
        lead = s.lead
        if lead is None or s.D is None:
            c.reset(Observation(0.0, s.ego_v, accs[i], Fs[i]))
        else:
            c.reset(Observation(0.0, s.ego_v, accs[i], Fs[i], s.D, lead.v, lead.a, lead.id))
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
    while True:
        t = top.t - t0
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
                cmd: Command = c.step(obs, dt)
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
                cmd = c.step(Observation(t, v, accs[i], F), dt)
                lead_id = lead_x = lead_v = lead_a = th = h = None
                prev_lead[i] = None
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
        world.apply_vehicles(commands)
        for ev in world.step():
            emit(ev.t - t0, ev.kind, ev.detail or {})
        step += 1
        top = world.observe()
        snaps = world.observe_vehicles()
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
            progress(top.t - t0)
    t_end = top.t - t0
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
