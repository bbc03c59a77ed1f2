"""Barrier-state math: barrier operators, BaS dynamics, safety embedded systems, design tools.

Pure numpy/scipy; importing this package loads no simulator, plotting library or
command-line framework. Paper: Almubarak, Sadegh, Theodorou, "Barrier States Theory
for Safety-Critical Multi-Objective Control".
"""

import importlib
from typing import TYPE_CHECKING, Any

# eager: the function shares its submodule's name, and numpy is all it needs
from bas_acc.core.linearize import linearize, numerical_jacobian

if TYPE_CHECKING:  # the names for type checkers; at run time they load on first use
    from bas_acc.core.acc import (
        ACC_STATES,
        CRUISE_POINT,
        GAIN_PRESETS,
        K1,
        K2,
        PAPER_POINT,
        AccLinearizationPoint,
        DragRateModel,
        acc_embedded_system,
        cruise_point,
        paper_point,
        parse_gains,
        pidb_control,
        pidb_eigenvalues,
        pidb_gain_matrix,
    )
    from bas_acc.core.barrier import BarrierOperator, InverseBarrier, LogBarrier
    from bas_acc.core.bas import (
        aggregate_safety,
        aggregate_safety_gradient,
        barrier_state_from_state,
        barrier_state_rate,
    )
    from bas_acc.core.design import (
        BasGainWarning,
        closed_loop_eigenvalues,
        controllable_subspace,
        lqr,
        place,
    )
    from bas_acc.core.embedded import BarrierStateMode, SafetyEmbeddedSystem, SimulationResult
    from bas_acc.core.input_constraints import input_constrained_system

# name -> submodule: ``import bas_acc.core`` stays cheap (the controllers need only the
# gains), and scipy is loaded when the design or simulation tools are first used.
_SUBMODULE = {
    "ACC_STATES": "acc",
    "CRUISE_POINT": "acc",
    "GAIN_PRESETS": "acc",
    "K1": "acc",
    "K2": "acc",
    "PAPER_POINT": "acc",
    "AccLinearizationPoint": "acc",
    "DragRateModel": "acc",
    "acc_embedded_system": "acc",
    "cruise_point": "acc",
    "paper_point": "acc",
    "parse_gains": "acc",
    "pidb_control": "acc",
    "pidb_eigenvalues": "acc",
    "pidb_gain_matrix": "acc",
    "BarrierOperator": "barrier",
    "InverseBarrier": "barrier",
    "LogBarrier": "barrier",
    "aggregate_safety": "bas",
    "aggregate_safety_gradient": "bas",
    "barrier_state_from_state": "bas",
    "barrier_state_rate": "bas",
    "BasGainWarning": "design",
    "closed_loop_eigenvalues": "design",
    "controllable_subspace": "design",
    "lqr": "design",
    "place": "design",
    "BarrierStateMode": "embedded",
    "SafetyEmbeddedSystem": "embedded",
    "SimulationResult": "embedded",
    "input_constrained_system": "input_constraints",
}
_SUBMODULE.update({"Gains": "gains"})


def __getattr__(name: str) -> Any:
    module = _SUBMODULE.get(name)
    if module is None:
        raise AttributeError(f"module 'bas_acc.core' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"bas_acc.core.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)


__all__ = [
    # barrier operators (barrier.py)
    "BarrierOperator",
    "InverseBarrier",
    "LogBarrier",
    # barrier-state dynamics (bas.py)
    "barrier_state_rate",
    "barrier_state_from_state",
    "aggregate_safety",
    "aggregate_safety_gradient",
    # safety embedded systems (embedded.py, input_constraints.py)
    "SafetyEmbeddedSystem",
    "SimulationResult",
    "BarrierStateMode",
    "input_constrained_system",
    # linearization and design (linearize.py, design.py)
    "linearize",
    "numerical_jacobian",
    "closed_loop_eigenvalues",
    "controllable_subspace",
    "lqr",
    "place",
    "BasGainWarning",
    # adaptive cruise control (acc.py)
    "ACC_STATES",
    "AccLinearizationPoint",
    "DragRateModel",
    "PAPER_POINT",
    "CRUISE_POINT",
    "paper_point",
    "cruise_point",
    "K1",
    "K2",
    "GAIN_PRESETS",
    "parse_gains",
    "acc_embedded_system",
    "pidb_control",
    "pidb_gain_matrix",
    "pidb_eigenvalues",
]
