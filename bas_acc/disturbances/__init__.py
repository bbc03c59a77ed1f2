"""Disturbance injectors for IS³ tests: actuator, sensor and lead behaviour, seeded."""

from bas_acc.disturbances.channels import Channel
from bas_acc.disturbances.injector import DisturbanceSet, make_disturbance, realize
from bas_acc.disturbances.parse import CONSTANTS, DEFAULT_DT, parse_disturbance
from bas_acc.disturbances.shapes import (
    Bias,
    ChannelDisturbance,
    Decaying,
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
    perturb_lead,
)

__all__ = [
    "Channel", "CONSTANTS", "DEFAULT_DT",  # channels and constants
    "Shape", "Uniform", "Decaying", "Sine", "Step", "Pulse", "Gauss", "Bias",  # signal shapes
    "ChannelDisturbance",
    "LeadEvent", "LeadBrake", "LeadStopGo", "PerturbedLead", "perturb_lead",  # lead behaviour
    "parse_disturbance", "DisturbanceSet", "make_disturbance", "realize",
]  # fmt: skip
