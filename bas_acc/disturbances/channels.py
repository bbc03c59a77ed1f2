"""Disturbance channels: where a disturbance enters the loop, and its code in the draw stream.

The one home of the channel names that the shapes, the parser, the lead events and the
injector share. A channel's code is part of every random term's stream key (seed,
channel code, term index, chunk): changing a code changes every realization.
"""

from __future__ import annotations

from enum import StrEnum

__all__ = ["Channel", "CHANNEL_CODE"]


class Channel(StrEnum):
    """Where a disturbance enters the loop."""

    ACTUATOR = "actuator"  # added to u = Ḟ [N/s]
    ACTUATOR_FORCE = "actuator_force"  # added to the wheel force F [N]
    SENSOR_D = "sensor_D"  # added to the measured gap [m]
    SENSOR_V = "sensor_v"  # added to the measured follower speed [m/s]
    LEAD = "lead"  # lead behaviour, applied by the world with perturb_lead


# the channel's code in a random term's stream key: fixed, it selects the draws
CHANNEL_CODE = {Channel.ACTUATOR: 1, Channel.ACTUATOR_FORCE: 2, Channel.SENSOR_D: 3,
                Channel.SENSOR_V: 4, Channel.LEAD: 5}  # fmt: skip
