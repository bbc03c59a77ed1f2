"""ACC controllers: PIDB (the paper's), PIDB-ISO, PID, CLF-CBF-QP (Ames et al.), IDM, SUMO's.

Every controller, built-in or a plugin's, is found through :data:`CONTROLLERS`, the
entry-point group ``bas_acc.controllers``; :func:`make_controller` builds one by name.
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
from bas_acc.controllers.pidb_iso import ISO_GAINS, PIDBISO
from bas_acc.controllers.simulator import SimulatorModel, SumoACC, SumoCACC, SumoIDM
from bas_acc.errors import ConfigError
from bas_acc.plugins import Option, Registry

__all__ = [
    # interface (base.py)
    "Observation",
    "Command",
    "Controller",
    "command_from_force",
    "command_from_acceleration",
    # controllers
    "PIDB",
    "PIDBISO",
    "PID",
    "CBFQP",
    "IDM",
    "SimulatorModel",
    "SumoACC",
    "SumoCACC",
    "SumoIDM",
    # their parameters
    "K1",
    "K2",
    "ISO_GAINS",
    "parse_gains",
    "paper_beta0",
    "BarrierMode",
    "ForceBounds",
    "CBFBarrier",
    "IDMParams",
    "idm_acceleration",
    # registry
    "CONTROLLERS",
    "make_controller",
    "declared_options",
    "describe_controllers",
]

#: Every controller, from the entry-point group ``bas_acc.controllers`` (built-ins included).
CONTROLLERS = Registry(
    "bas_acc.controllers",
    "controller",
    contract=("reset", "step"),
    hint="see bas_acc.controllers.base.Controller",
)


def make_controller(name: str, **options: Any) -> Controller:
    """Build the controller ``name`` (a registered name or ``package.module:Class``).

    Parameters
    ----------
    name : str
        One of ``CONTROLLERS.names()``, or ``package.module:Class``.
    **options
        Constructor keywords: ``v_d`` and ``tau_d`` (every controller takes them) and the
        options the class declares (``options``), e.g. ``gains="K1"``.

    Raises
    ------
    ConfigError
        For an unknown name, a class that cannot be loaded, or options it does not take.
    """
    cls = CONTROLLERS.load(name)
    try:
        return cls(**options)  # type: ignore[no-any-return]
    except TypeError as exc:
        raise ConfigError(f"bad option for controller={name!r}: {exc}") from None


def declared_options() -> dict[str, tuple[Option, tuple[str, ...]]]:
    """Every option a registered controller declares: name → (the Option, who declares it).

    A plugin that cannot be loaded is left out here; its error shows when it is chosen.
    """
    out: dict[str, tuple[Option, tuple[str, ...]]] = {}
    for name in CONTROLLERS.names():
        try:
            declared = CONTROLLERS.options(name)
        except ConfigError:
            continue
        for option in declared:
            first, owners = out.get(option.name, (option, ()))
            out[option.name] = (first, (*owners, name))
    return out


def describe_controllers() -> list[dict[str, object]]:
    """Every registered controller as plain data: name, class, description, options.

    What ``bas-acc controllers --json`` prints and the service's ``GET /controllers``
    answers (each option's name, type, default, unit, choices and help).
    """
    items: list[dict[str, object]] = []
    for name in CONTROLLERS.names():
        cls = CONTROLLERS.load(name)
        doc = (cls.__doc__ or "").strip().splitlines()
        items.append({
            "name": name,
            "class": f"{cls.__module__}:{cls.__qualname__}",
            "description": doc[0] if doc else "",
            "simulator_model": getattr(cls, "simulator_model", "") or None,
            "options": [
                {"name": o.name, "type": o.kind.__name__, "default": o.default, "unit": o.unit,
                 "choices": list(o.choices), "help": o.help}
                for o in CONTROLLERS.options(name)
            ],
        })  # fmt: skip
    return items
