"""A tiny in-test plant for closed-loop controller tests (independent of bas_acc.cosim).

Lead at constant speed; follower by ``bas_acc.vehicle.step_follower`` (RK4, u = Ḟ held
over dt); the gap from the two positions, ``D = D0 + v_l t − (x_f − x_f0)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from bas_acc.controllers.base import Controller, Observation
from bas_acc.vehicle import PAPER_VEHICLE, FollowerState, acceleration, resistance, step_follower

TAU = 1.8  # [s] paper τ_d
V_D = 22.0  # [m/s] paper v_d
M_G = PAPER_VEHICLE.M * PAPER_VEHICLE.g  # [N] follower weight


@dataclass
class Trace:
    """Sampled closed-loop trajectory (one entry per control step, before the step)."""

    t: list[float] = field(default_factory=list)
    v_f: list[float] = field(default_factory=list)
    D: list[float] = field(default_factory=list)
    a_f: list[float] = field(default_factory=list)
    F: list[float] = field(default_factory=list)
    z: list[float | None] = field(default_factory=list)
    u: list[float] = field(default_factory=list)
    saturated: list[bool] = field(default_factory=list)
    int_e: list[float] = field(default_factory=list)  # ∫(v_f − v_d) dt by the plant [m]

    def h(self, i: int) -> float:
        return self.D[i] - TAU * self.v_f[i]

    @property
    def hs(self) -> list[float]:
        return [d - TAU * v for d, v in zip(self.D, self.v_f, strict=True)]

    @property
    def min_h(self) -> float:
        return min(self.hs)

    @property
    def min_time_headway(self) -> float:
        return min(d / v for d, v in zip(self.D, self.v_f, strict=True) if v > 0.1)

    @property
    def max_abs_accel_g(self) -> float:
        return max(abs(a) for a in self.a_f) / PAPER_VEHICLE.g

    @property
    def max_abs_F(self) -> float:
        return max(abs(f) for f in self.F)


def run_closed_loop(
    controller: Controller,
    *,
    duration: float = 100.0,
    dt: float = 0.01,
    v_l: float | None = 10.0,
    v_f: float = 18.0,
    D0: float = 150.0,
) -> Trace:
    """Run the paper scenario (or a free road with ``v_l=None``) and return the trace.

    The follower starts in force equilibrium at ``v_f`` (F = road load, a = 0).
    """
    state = FollowerState(x=0.0, v=v_f, F=resistance(v_f, PAPER_VEHICLE))
    trace = Trace()
    n = int(round(duration / dt))
    int_e = 0.0
    for k in range(n + 1):
        t = k * dt
        a = acceleration(state.v, state.F, PAPER_VEHICLE)
        if v_l is None:
            obs = Observation(t=t, v_f=state.v, a_f=a, F=state.F)
        else:
            D = D0 + v_l * t - state.x
            obs = Observation(
                t=t, v_f=state.v, a_f=a, F=state.F, D=D, v_l=v_l, a_l=0.0, lead_id="lead"
            )
        if k == 0:
            controller.reset(obs)
        cmd = controller.step(obs, dt)
        trace.t.append(t)
        trace.v_f.append(state.v)
        trace.D.append(obs.D if obs.D is not None else float("inf"))
        trace.a_f.append(a)
        trace.F.append(state.F)
        trace.z.append(controller.internal_state()["z"])
        trace.u.append(cmd.u)
        trace.saturated.append(cmd.saturated)
        trace.int_e.append(int_e)
        v0 = state.v
        state = step_follower(state, cmd.u, dt, PAPER_VEHICLE)
        int_e += 0.5 * (v0 + state.v - 2 * V_D) * dt
    return trace
