"""Barrier-state math: barrier operators, BaS dynamics, safety embedded systems, design tools.

Pure numpy/scipy; importing this package loads no simulator, plotting library or
command-line framework. Paper: Almubarak, Sadegh, Theodorou, "Barrier States Theory
for Safety-Critical Multi-Objective Control".
"""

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
from bas_acc.core.linearize import linearize, numerical_jacobian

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
