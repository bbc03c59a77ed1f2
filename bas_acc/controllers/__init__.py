"""ACC controllers: PIDB (the paper's), PID (no barrier), CLF-CBF-QP (Ames et al.), IDM.

Use :func:`make_controller` to build one by its command-line name.
"""

from __future__ import annotations

from typing import Any

from bas_acc.controllers.base import (
    Command,
    Controller,
    Observation,
    command_from_acceleration,
    command_from_force,
)
from bas_acc.controllers.cbf_qp import CBFQP, CBFBarrier
from bas_acc.controllers.idm import IDM, IDMParams, idm_acceleration
from bas_acc.controllers.observer import Observer
from bas_acc.controllers.pid import PID
from bas_acc.controllers.pidb import (
    K1,
    K2,
    PIDB,
    BarrierMode,
    ForceBounds,
    paper_beta0,
    parse_gains,
)
from bas_acc.errors import ConfigError

__all__ = [
    # interface (base.py)
    "Observation",
    "Command",
    "Controller",
    "command_from_force",
    "command_from_acceleration",
    # controllers
    "PIDB",
    "PID",
    "CBFQP",
    "IDM",
    "Observer",
    # their parameters
    "K1",
    "K2",
    "parse_gains",
    "paper_beta0",
    "BarrierMode",
    "ForceBounds",
    "CBFBarrier",
    "IDMParams",
    "idm_acceleration",
    # registry
    "CONTROLLER_NAMES",
    "make_controller",
]

#: Names accepted by ``--controller`` (``sumo-acc`` is SUMO's own ACC, built by the SUMO world).
CONTROLLER_NAMES: tuple[str, ...] = ("pidb", "pid", "cbf-qp", "idm", "sumo-acc")

# "observer" is not a --controller choice: bas_acc.cosim.run uses it for sumo-acc runs.
_FACTORIES: dict[str, Any] = {
    "pidb": PIDB,
    "pid": PID,
    "cbf-qp": CBFQP,
    "idm": IDM,
    "observer": Observer,
}


def make_controller(name: str, **options: Any) -> Controller:
    """Build the controller called ``name`` with keyword ``options`` passed to its constructor.

    Parameters
    ----------
    name : str
        One of :data:`CONTROLLER_NAMES` except ``"sumo-acc"``, or ``"observer"``
        (a passive :class:`Observer`, used by the loop when the world drives the follower).
    **options
        Constructor keywords, e.g. ``gains="K1"``, ``v_d=22.0``, ``tau_d=1.8``.

    Raises
    ------
    ConfigError
        For an unknown name, for ``"sumo-acc"`` (it needs ``--world sumo``), or for
        options the controller does not take.
    """
    if name == "sumo-acc":
        raise ConfigError(
            "controller='sumo-acc' is SUMO's built-in ACC and needs --world sumo; "
            "the SUMO world builds it, not make_controller"
        )
    factory = _FACTORIES.get(name)
    if factory is None:
        raise ConfigError(
            f"controller must be one of {', '.join(CONTROLLER_NAMES)}, got controller={name!r}"
        )
    try:
        return factory(**options)  # type: ignore[no-any-return]
    except TypeError as exc:
        raise ConfigError(f"bad option for controller={name!r}: {exc}") from None
