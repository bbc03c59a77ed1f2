r"""Barrier-state (BaS) dynamics :math:`f_b(x, z, u)` (paper eq. ``barrier states dynamics (z)``).

For a safety function :math:`h(x) > 0`, a barrier operator :math:`\mathbf{B}` and
:math:`\beta_0 = \mathbf{B}(h(x_{eq}))`, the barrier state obeys

.. math::

    \dot z = f_b(x, z, u) = \phi(z + \beta_0)\, L_{f(x,u)} h(x)
              - \gamma\,\big(z + \beta_0 - \mathbf{B}(h(x))\big),
    \qquad \phi = \mathbf{B}' \circ \mathbf{B}^{-1}.

With :math:`z(0) = \beta(x_0) - \beta_0` the solution is exactly
:math:`z(t) = \beta(x(t)) - \beta_0` (paper Lemma 1 and the Remark after it).
Several barrier states are the same equation applied row by row (one ``h_i``,
``gamma_i``, ``beta0_i`` and operator per row). Several constraints may also be
merged into one BaS through the aggregated safety function
:math:`1/\mathbf{h} = \sum_i 1/h_i` (paper eq. ``aggregated h``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bas_acc.core.barrier import BarrierOperator
from bas_acc.errors import ConfigError

__all__ = [
    "barrier_state_rate",
    "barrier_state_from_state",
    "aggregate_safety",
    "aggregate_safety_gradient",
]


def _as_barriers(barrier: BarrierOperator | Sequence[BarrierOperator], q: int) -> list:
    if isinstance(barrier, Sequence):
        if len(barrier) != q:
            raise ConfigError(
                f"barrier must be one operator or one per constraint, got {len(barrier)} "
                f"operators for {q} constraints"
            )
        return list(barrier)
    return [barrier] * q


def barrier_state_rate(
    barrier: BarrierOperator | Sequence[BarrierOperator],
    h: ArrayLike,
    lie_h: ArrayLike,
    z: ArrayLike,
    beta0: ArrayLike,
    gamma: ArrayLike,
) -> NDArray[np.float64]:
    r"""Barrier-state rate :math:`\dot z = f_b` for one or several barrier states.

    Parameters
    ----------
    barrier : BarrierOperator or sequence of BarrierOperator
        One operator for all rows, or one per row.
    h : array_like, shape (q,)
        Safety values :math:`h_i(x)` (> 0 inside the safe set).
    lie_h : array_like, shape (q,)
        Lie derivatives :math:`L_{f(x,u)} h_i = \nabla h_i(x) \cdot f(x, u)` [units of h / s].
    z : array_like, shape (q,)
        Barrier states.
    beta0 : array_like, shape (q,)
        Offsets :math:`\beta_{0,i} = \mathbf{B}(h_i(x_{eq}))`.
    gamma : array_like, shape (q,)
        Gains :math:`\gamma_i > 0` [1/s].

    Returns
    -------
    numpy.ndarray, shape (q,)
        :math:`\phi(z+\beta_0) L_f h - \gamma (z + \beta_0 - \mathbf{B}(h))` (paper eq. for ż).
    """
    hv = np.atleast_1d(np.asarray(h, dtype=np.float64))
    q = hv.shape[0]
    ops = _as_barriers(barrier, q)
    y = np.atleast_1d(np.asarray(z, dtype=np.float64)) + np.asarray(beta0, dtype=np.float64)
    lf = np.broadcast_to(np.asarray(lie_h, dtype=np.float64), (q,))
    g = np.broadcast_to(np.asarray(gamma, dtype=np.float64), (q,))
    phi = np.array([float(op.phi(y[i])) for i, op in enumerate(ops)])
    b = np.array([float(op.value(hv[i])) for i, op in enumerate(ops)])
    return phi * lf - g * (y - b)


def barrier_state_from_state(
    barrier: BarrierOperator | Sequence[BarrierOperator], h: ArrayLike, beta0: ArrayLike
) -> NDArray[np.float64]:
    r"""Barrier state computed from the state, :math:`z = \mathbf{B}(h(x)) - \beta_0`.

    This is the exact solution of the BaS equation when
    :math:`z(0) = \beta(x_0) - \beta_0` (paper Remark on using the barrier in the
    control law instead of propagating it), and the paper's default ``z(0)``.
    """
    hv = np.atleast_1d(np.asarray(h, dtype=np.float64))
    ops = _as_barriers(barrier, hv.shape[0])
    b = np.array([float(op.value(hv[i])) for i, op in enumerate(ops)])
    return b - np.asarray(beta0, dtype=np.float64)


def aggregate_safety(h: ArrayLike) -> float:
    r"""Aggregated safety function :math:`\mathbf{h}` with :math:`1/\mathbf{h} = \sum_i 1/h_i`.

    Paper eq. ``aggregated h (safety function)``. Valid (and > 0) only when every
    :math:`h_i > 0`; a non-positive entry returns ``0.0`` or a negative value so the
    aggregated constraint reads as violated.

    Parameters
    ----------
    h : array_like, shape (p,)
        Individual safety values.
    """
    hv = np.atleast_1d(np.asarray(h, dtype=np.float64))
    if hv.size == 0:
        raise ConfigError("h must hold at least one constraint, got h=[]")
    if np.any(hv <= 0.0):
        return float(np.min(hv))
    return float(1.0 / np.sum(1.0 / hv))


def aggregate_safety_gradient(h: ArrayLike, grad_h: ArrayLike) -> NDArray[np.float64]:
    r"""Gradient of :func:`aggregate_safety`, :math:`\mathbf{h}^2 \sum_i \nabla h_i / h_i^2`.

    Parameters
    ----------
    h : array_like, shape (p,)
        Individual safety values (all > 0).
    grad_h : array_like, shape (p, n)
        Their gradients, one row each.
    """
    hv = np.atleast_1d(np.asarray(h, dtype=np.float64))
    gh = np.atleast_2d(np.asarray(grad_h, dtype=np.float64))
    if gh.shape[0] != hv.shape[0]:
        raise ConfigError(
            "grad_h must have one row per constraint, "
            f"got grad_h.shape={gh.shape}, h.shape={hv.shape}"
        )
    agg = aggregate_safety(hv)
    return agg * agg * np.sum(gh / (hv * hv)[:, None], axis=0)
