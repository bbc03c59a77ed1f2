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

One concept a module, all re-exported here:

- :mod:`~bas_acc.disturbances.channels`: :class:`Channel` and the channels' stream codes;
- :mod:`~bas_acc.disturbances.shapes`: the signal shapes, their sup-norms, their sum;
- :mod:`~bas_acc.disturbances.lead`: lead behaviour (applied by :func:`perturb_lead`);
- :mod:`~bas_acc.disturbances.parse`: the text form, :func:`parse_disturbance`;
- :mod:`~bas_acc.disturbances.injector`: :class:`DisturbanceSet`, :func:`make_disturbance`,
  :func:`realize`.
"""

from bas_acc.disturbances.channels import Channel
from bas_acc.disturbances.injector import DisturbanceSet, make_disturbance, perturb_lead, realize
from bas_acc.disturbances.lead import LeadBrake, LeadEvent, LeadStopGo, PerturbedLead
from bas_acc.disturbances.parse import CONSTANTS, DEFAULT_DT, parse_disturbance
from bas_acc.disturbances.shapes import (
    Bias,
    ChannelDisturbance,
    Decaying,
    Gauss,
    Pulse,
    Shape,
    Sine,
    Step,
    Uniform,
)

__all__ = [
    "Channel", "CONSTANTS", "DEFAULT_DT",  # channels and constants
    "Shape", "Uniform", "Decaying", "Sine", "Step", "Pulse", "Gauss", "Bias",  # signal shapes
    "ChannelDisturbance",
    "LeadEvent", "LeadBrake", "LeadStopGo", "PerturbedLead", "perturb_lead",  # lead behaviour
    "parse_disturbance", "DisturbanceSet", "make_disturbance", "realize",
]  # fmt: skip
