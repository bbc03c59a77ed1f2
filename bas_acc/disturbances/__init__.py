"""Disturbance injectors for IS³ tests: actuator, sensor and lead behaviour, seeded."""

from bas_acc.disturbances.channels import Channel
from bas_acc.disturbances.shapes import (
    CONSTANTS,
    DEFAULT_DT,
    Bias,
    ChannelDisturbance,
    Decaying,
    DisturbanceSet,
    Gauss,
    LeadBrake,
    LeadEvent,
    LeadStopGo,
    PerturbedLead,
    Pulse,
    Shape,
    Sine,
    Step,
    Uniform,
    make_disturbance,
    parse_disturbance,
    perturb_lead,
    realize,
)

__all__ = [
    "Channel", "CONSTANTS", "DEFAULT_DT",  # channels and constants
    "Shape", "Uniform", "Decaying", "Sine", "Step", "Pulse", "Gauss", "Bias",  # signal shapes
    "ChannelDisturbance",
    "LeadEvent", "LeadBrake", "LeadStopGo", "PerturbedLead", "perturb_lead",  # lead behaviour
    "parse_disturbance", "DisturbanceSet", "make_disturbance", "realize",
]  # fmt: skip
