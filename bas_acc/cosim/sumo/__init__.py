"""A :class:`~bas_acc.cosim.world.World` backed by SUMO through libsumo (``--world sumo``).

The package splits the world by job; every module imports only the ones below it:

- :mod:`~bas_acc.cosim.sumo.world`: :class:`SumoWorld` itself (reset, stepping, events);
- :mod:`~bas_acc.cosim.sumo.binding`: the libsumo session and the per-vehicle reads and
  writes, the only module that imports libsumo (lazily: importing this package does not);
- :mod:`~bas_acc.cosim.sumo.options`: the world's run options, which vehicles a run
  controls and by which controller;
- :mod:`~bas_acc.cosim.sumo.checks`: the checks of a SUMO configuration before SUMO
  starts, and SUMO's error messages read back.

``bas_acc.cosim.sumo:SumoWorld`` (the ``sumo`` world's entry point) and the names below
are re-exported here.
"""

from bas_acc.cosim.sumo.checks import sumo_binary, sumocfg_end
from bas_acc.cosim.sumo.options import (
    MODEL_VTYPES,
    SUMO_MODEL_VTYPES,
    EgoModel,
    controlled_vehicles,
    natural_key,
)
from bas_acc.cosim.sumo.world import SumoWorld

__all__ = [
    "EgoModel",
    "SumoWorld",
    "sumo_binary",
    "sumocfg_end",
    "MODEL_VTYPES",
    "SUMO_MODEL_VTYPES",
    "controlled_vehicles",
    "natural_key",
]
