r"""The paper's adaptive-cruise-control safety embedded system and PIDB eigenvalues.

Plant (paper section "Adaptive Cruise Control via Barrier States", after Ames et al.
2016), :math:`x = [v_l, v_f, D, \int e, \dot v_f]`, :math:`e = v_f - v_d`, :math:`u = \dot F`:

.. math::

    \dot x = \begin{bmatrix} a_l \\ x_5 \\ x_1 - x_2 \\ x_2 - v_d \\
             (u - f_1 x_5 - c\, f_2 x_2 x_5)/M \end{bmatrix}, \qquad
    h = D - \tau_d v_f,\quad \beta = 1/h .

The paper writes :math:`c = 1`. Differentiating :math:`M\dot v_f = F - f_0 - f_1 v_f - f_2 v_f^2`
gives :math:`\frac{d}{dt}(f_2 v_f^2) = 2 f_2 v_f \dot v_f`, i.e. :math:`c = 2`
(:attr:`DragRateModel.EXACT`). The paper form is the default. Note that the
eigenvalues the paper reports are matched to every printed digit by the exact form
(c = 2) at :data:`PAPER_POINT`, and within 0.2 % by the paper form.

PIDB control (paper): :math:`u = -(K_P(v_f - v_d) + K_I\int e + K_D\dot v_f + K_B z)`.

The paper does not state where it linearized. :data:`PAPER_POINT` (:math:`v_f = v_d`,
:math:`h = \tau_d v_d`, :math:`L_f h = v_l - v_f - \tau_d\dot v_f = v_d`, γ = 1) reproduces
all eight reported eigenvalues; :data:`CRUISE_POINT` is the physical equilibrium
:math:`v_l = v_f = v_d`, :math:`h = \tau_d v_d` (:math:`L_f h = 0`), where the barrier mode
is :math:`-\gamma` instead of :math:`-\gamma - 2\beta_0 L_f h \approx -2.11`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

from bas_acc.core.barrier import InverseBarrier
from bas_acc.core.design import closed_loop_eigenvalues
from bas_acc.core.embedded import SafetyEmbeddedSystem
from bas_acc.core.gains import GAIN_PRESETS, K1, K2, Gains, parse_gains
from bas_acc.errors import ConfigError, check_positive
from bas_acc.vehicle import PAPER_VEHICLE, VehicleParams

__all__ = [
    "DragRateModel",
    "AccLinearizationPoint",
    "paper_point",
    "cruise_point",
    "PAPER_POINT",
    "CRUISE_POINT",
    "K1",
    "K2",
    "GAIN_PRESETS",
    "parse_gains",
    "ACC_STATES",
    "acc_embedded_system",
    "pidb_control",
    "pidb_gain_matrix",
    "pidb_eigenvalues",
]

ACC_STATES = ("v_l", "v_f", "D", "int_e", "a_f")
"""Names of the plant states, in order: lead speed [m/s], follower speed [m/s],
gap [m], integral of the speed error [m], follower acceleration [m/s²]."""


class DragRateModel(StrEnum):
    r"""Which derivative of the road load enters :math:`\ddot v_f`.

    ``PAPER``: :math:`f_2 v_f \dot v_f` (as printed). ``EXACT``: :math:`2 f_2 v_f \dot v_f`.
    """

    PAPER = "paper"
    EXACT = "exact"


def _finite(name: str, value: float) -> float:
    if not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"{name} must be a finite number, got {name}={value!r}")
    return float(value)


@dataclass(frozen=True)
class AccLinearizationPoint:
    r"""An explicit ACC linearization point.

    Parameters
    ----------
    v_l : float
        Lead speed [m/s].
    v_f : float
        Follower speed [m/s]; sets the :math:`f_2 v_f` damping term.
    D : float
        Gap [m]; :math:`h = D - \tau_d v_f` must be > 0.
    a_f : float
        Follower acceleration :math:`\dot v_f` [m/s²].
    int_e : float
        Integral of the speed error [m] (does not affect the Jacobian).
    name : str
        Label written into reports.
    """

    v_l: float
    v_f: float
    D: float
    a_f: float = 0.0
    int_e: float = 0.0
    name: str = "custom"

    def __post_init__(self) -> None:
        for field_name in ("v_l", "v_f", "D", "a_f", "int_e"):
            _finite(field_name, getattr(self, field_name))

    def h(self, tau_d: float) -> float:
        r"""Safety value :math:`h = D - \tau_d v_f` [m]."""
        return self.D - tau_d * self.v_f

    def lie_h(self, tau_d: float) -> float:
        r"""Lie derivative :math:`L_f h = v_l - v_f - \tau_d a_f` [m/s]."""
        return self.v_l - self.v_f - tau_d * self.a_f

    def state(self) -> NDArray[np.float64]:
        """Plant state ``[v_l, v_f, D, int_e, a_f]`` of the point."""
        return np.array([self.v_l, self.v_f, self.D, self.int_e, self.a_f])


def paper_point(tau_d: float = 1.8, v_d: float = 22.0) -> AccLinearizationPoint:
    r"""Point that reproduces the paper's eigenvalues: v_f = v_d, v_l = 2 v_d, D = 2 τ_d v_d.

    There :math:`h = \tau_d v_d` (so :math:`\beta_0 = 1/(\tau_d v_d)`) and
    :math:`L_f h = v_d`. It is not an equilibrium (the gap grows at :math:`v_d`).
    """
    check_positive("tau_d", tau_d)
    check_positive("v_d", v_d)
    return AccLinearizationPoint(v_l=2 * v_d, v_f=v_d, D=2 * tau_d * v_d, name="paper")


def cruise_point(tau_d: float = 1.8, v_d: float = 22.0) -> AccLinearizationPoint:
    r"""Physical cruise equilibrium v_l = v_f = v_d, h = τ_d v_d (so :math:`L_f h = 0`)."""
    check_positive("tau_d", tau_d)
    check_positive("v_d", v_d)
    return AccLinearizationPoint(v_l=v_d, v_f=v_d, D=2 * tau_d * v_d, name="cruise")


PAPER_POINT = paper_point()
CRUISE_POINT = cruise_point()


def _check_gains(gains: tuple[float, ...] | list[float]) -> Gains:
    g = tuple(float(v) for v in gains)
    if len(g) != 4 or not all(math.isfinite(v) for v in g):
        raise ConfigError(
            f"gains must be four finite numbers (KP, KI, KD, KB), got gains={gains!r}"
        )
    return g  # type: ignore[return-value]


def acc_embedded_system(
    params: VehicleParams = PAPER_VEHICLE,
    *,
    tau_d: float = 1.8,
    v_d: float = 22.0,
    gamma: float = 1.0,
    point: AccLinearizationPoint | None = None,
    beta0: float | None = None,
    a_l: float = 0.0,
    drag_rate: DragRateModel | str = DragRateModel.PAPER,
) -> SafetyEmbeddedSystem:
    r"""ACC safety embedded system (paper, 6-state :math:`\bar x = [x, z]`).

    Parameters
    ----------
    params : VehicleParams
        Follower mass [kg] and road-load coefficients.
    tau_d : float
        Desired time headway [s].
    v_d : float
        Desired speed [m/s].
    gamma : float
        BaS gain γ [1/s].
    point : AccLinearizationPoint, optional
        Linearization point; default :data:`PAPER_POINT` for these ``tau_d``, ``v_d``.
    beta0 : float, optional
        :math:`\beta_0`; default :math:`1/h(\text{point})`. The paper's "β0 = 1/h(x_d)".
    a_l : float
        Lead acceleration [m/s²] (constant).
    drag_rate : DragRateModel or str
        ``"paper"`` (default) or ``"exact"``, see the module docstring.
    """
    check_positive("tau_d", tau_d)
    check_positive("v_d", v_d)
    check_positive("gamma", gamma)
    _finite("a_l", a_l)
    try:
        c = 1.0 if DragRateModel(drag_rate) is DragRateModel.PAPER else 2.0
    except ValueError:
        raise ConfigError(
            f"drag_rate must be 'paper' or 'exact', got drag_rate={drag_rate!r}"
        ) from None
    pt = paper_point(tau_d, v_d) if point is None else point
    if pt.h(tau_d) <= 0:
        raise ConfigError(
            f"point must be safe, h = D - tau_d*v_f > 0, got h={pt.h(tau_d)!r} at {pt!r}"
        )
    if beta0 is not None:
        _finite("beta0", beta0)
    M, f1, f2 = params.M, params.f1, params.f2

    def f(x: NDArray[np.float64], u: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.array(
            [
                a_l,
                x[4],
                x[0] - x[1],
                x[1] - v_d,
                (u[0] - f1 * x[4] - c * f2 * x[1] * x[4]) / M,
            ]
        )

    def f_jac(x: NDArray[np.float64], u: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
        A = np.zeros((5, 5))
        A[1, 4] = 1.0
        A[2, 0], A[2, 1] = 1.0, -1.0
        A[3, 1] = 1.0
        A[4, 1] = -c * f2 * x[4] / M
        A[4, 4] = -(f1 + c * f2 * x[1]) / M
        B = np.zeros((5, 1))
        B[4, 0] = 1.0 / M
        return A, B

    grad = np.array([[0.0, -tau_d, 1.0, 0.0, 0.0]])
    return SafetyEmbeddedSystem(
        f=f,
        h=lambda x: np.array([x[2] - tau_d * x[1]]),
        barrier=InverseBarrier(),
        gamma=gamma,
        x_eq=pt.state(),
        u_eq=np.zeros(1),
        beta0=None if beta0 is None else beta0,
        f_jac=f_jac,
        h_grad=lambda x: grad,
        h_hess=lambda x: np.zeros((1, 5, 5)),
    )


def pidb_gain_matrix(gains: tuple[float, ...] | list[float]) -> NDArray[np.float64]:
    """PIDB gain ``[[0, KP, 0, KI, KD, KB]]`` on x_bar = [v_l, v_f, D, int_e, a_f, z]."""
    kp, ki, kd, kb = _check_gains(gains)
    return np.array([[0.0, kp, 0.0, ki, kd, kb]])


def pidb_control(
    gains: tuple[float, ...] | list[float], x_bar: NDArray[np.float64], v_d: float = 22.0
) -> float:
    r"""PIDB law :math:`u = -(K_P(v_f - v_d) + K_I\int e + K_D\dot v_f + K_B z)` [N/s]."""
    kp, ki, kd, kb = _check_gains(gains)
    return -(kp * (x_bar[1] - v_d) + ki * x_bar[3] + kd * x_bar[4] + kb * x_bar[5])


def pidb_eigenvalues(
    gains: tuple[float, ...] | list[float],
    *,
    gamma: float = 1.0,
    tau_d: float = 1.8,
    v_d: float = 22.0,
    point: AccLinearizationPoint | None = None,
    params: VehicleParams = PAPER_VEHICLE,
    beta0: float | None = None,
    drag_rate: DragRateModel | str = DragRateModel.PAPER,
) -> dict:
    r"""Closed-loop eigenvalues of the linearized PIDB ACC system, as a JSON-able dict.

    The lead speed :math:`v_l` is exogenous (:math:`\dot v_l = a_l`) and is dropped,
    keeping :math:`(v_f, D, \int e, \dot v_f, z)`. These five states have one
    structural zero eigenvalue: :math:`D + \int e` is conserved by the linearization
    (:math:`\frac{d}{dt}(D + \int e) = v_l - v_d`). It is removed from ``eigenvalues``
    and reported under ``linearization["zero_mode"]``; the four remaining ones are the
    "eigenvalues of the controlled states" the paper reports.

    Returns
    -------
    dict
        ``{"gains": [KP, KI, KD, KB], "eigenvalues": [[re, im], ...] (most negative first),
        "gamma": γ, "linearization": {point, beta0, L_f h, h, states kept, ...}}``.
    """
    g = _check_gains(gains)
    pt = paper_point(tau_d, v_d) if point is None else point
    sys = acc_embedded_system(
        params, tau_d=tau_d, v_d=v_d, gamma=gamma, point=pt, beta0=beta0, drag_rate=drag_rate
    )
    A_bar, B_bar = sys.linearize(method="analytic")
    keep = [1, 2, 3, 4, 5]
    A = A_bar[np.ix_(keep, keep)]
    B = B_bar[keep, :]
    K = pidb_gain_matrix(g)[:, keep]
    eig = closed_loop_eigenvalues(A, B, K)
    k0 = int(np.argmin(np.abs(eig)))
    zero = complex(eig[k0])
    scale = max(1.0, float(np.max(np.abs(eig))))
    removed = abs(zero) < 1e-9 * scale
    rest = np.delete(eig, k0) if removed else eig
    b0 = float(sys.beta_offset[0])
    return {
        "gains": [float(v) for v in g],
        "eigenvalues": [[float(e.real), float(e.imag)] for e in rest],
        "gamma": float(gamma),
        "linearization": {
            "name": pt.name,
            "v_l": pt.v_l,
            "v_f": pt.v_f,
            "D": pt.D,
            "a_f": pt.a_f,
            "h": pt.h(tau_d),
            "beta0": b0,
            "z": float(sys.initial_barrier_state(pt.state())[0]),
            "L_f_h": pt.lie_h(tau_d),
            "tau_d": float(tau_d),
            "v_d": float(v_d),
            "drag_rate": str(DragRateModel(drag_rate).value),
            "states_kept": ["v_f", "D", "int_e", "a_f", "z"],
            "states_dropped": ["v_l (exogenous lead speed)"],
            "zero_mode": (
                {"removed": True, "value": [zero.real, zero.imag], "conserved": "D + int_e"}
                if removed
                else {"removed": False}
            ),
        },
    }
