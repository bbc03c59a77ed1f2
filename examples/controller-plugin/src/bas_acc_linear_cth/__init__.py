"""The classic constant-time-headway (CTH) linear ACC, as a bas_acc controller plugin.

With a lead, the commanded acceleration is the linear spacing-and-speed law

    a = k1·(D − s0 − τ·v_f) + k2·(v_l − v_f)

whose equilibrium is the constant-time-headway spacing D = s0 + τ·v_f at the lead's
speed; with no lead (or when cruising asks for less), the cruise law
a = kv·(v_d − v_f). The command is the smaller of the two, clipped to [−a_brake, a_max],
as production ACCs switch between cruise and gap control. Gains after Milanés &
Shladover (2014), "Modeling cooperative and autonomous adaptive cruise control dynamic
responses using experimental data".
"""

from __future__ import annotations

from bas_acc.controllers import Command, Observation, command_from_acceleration
from bas_acc.plugins import Option

__all__ = ["LinearCTH"]


class LinearCTH:
    """Constant-time-headway linear ACC: ``a = k1·(D − s0 − τ·v_f) + k2·(v_l − v_f)``."""

    name = "linear-cth"
    options = (
        Option(
            "k1", float, 0.23, unit="1/s²", minimum=0.0, exclusive=True, help="spacing-error gain"
        ),
        Option("k2", float, 0.07, unit="1/s", minimum=0.0, help="relative-speed gain"),
        Option("kv", float, 0.4, unit="1/s", minimum=0.0, exclusive=True, help="cruise speed gain"),
        Option("s0", float, 2.0, unit="m", minimum=0.0, help="standstill gap"),
        Option(
            "a_max",
            float,
            2.0,
            unit="m/s²",
            minimum=0.0,
            exclusive=True,
            help="largest acceleration",
        ),
        Option(
            "a_brake",
            float,
            4.0,
            unit="m/s²",
            minimum=0.0,
            exclusive=True,
            help="largest deceleration",
        ),
    )

    def __init__(
        self,
        *,
        v_d: float,
        tau_d: float,
        k1: float,
        k2: float,
        kv: float,
        s0: float,
        a_max: float,
        a_brake: float,
    ) -> None:
        self.v_d, self.tau = v_d, tau_d
        self.k1, self.k2, self.kv, self.s0 = k1, k2, kv, s0
        self.a_max, self.a_brake = a_max, a_brake

    def reset(self, observation: Observation) -> None:
        """No internal state."""

    def step(self, observation: Observation, dt: float) -> Command:
        """The smaller of the cruise and the gap law, clipped, as a force-rate command."""
        o = observation
        a = self.kv * (self.v_d - o.v_f)
        if o.D is not None and o.v_l is not None:
            gap = self.k1 * (o.D - self.s0 - self.tau * o.v_f) + self.k2 * (o.v_l - o.v_f)
            a = min(a, gap)
        clipped = min(max(a, -self.a_brake), self.a_max)
        return command_from_acceleration(o, clipped, dt, saturated=clipped != a)

    def internal_state(self) -> dict[str, float | None]:
        """No barrier state."""
        return {"z": None, "beta": None}
