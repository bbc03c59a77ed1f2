r"""Input-constrained safety embedding (paper, "Input Constrained Safety Embedded Control").

The input becomes a state, :math:`\tilde x = [x; u]`, driven by the new input
:math:`v = \dot u`, so :math:`\dot{\tilde x} = [f(x, u); v]`. Each input constraint
:math:`g_j(u) > 0` gets a barrier state (paper eq. ``temporal barrier states dynamics``)

.. math::

    \dot z^u = \mathbf{B}'(g(u))\, L_v g(u)
              - \gamma\big(z^u + \beta^{u\circ} - \mathbf{B}(g(u))\big),

exactly the generic BaS equation applied to the augmented system, so the result
is an ordinary :class:`~bas_acc.core.embedded.SafetyEmbeddedSystem`. The barrier
states are ordered input constraints first, then state constraints, as in the
paper's example (:math:`z_1, z_2` for :math:`g_1, g_2`, :math:`z_3` for :math:`h`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bas_acc.core.barrier import BarrierOperator
from bas_acc.core.embedded import SafetyEmbeddedSystem
from bas_acc.errors import ConfigError

__all__ = ["input_constrained_system"]

Vector = NDArray[np.float64]


def input_constrained_system(
    f: Callable[[Vector, Vector], ArrayLike],
    h: Callable[[Vector], ArrayLike],
    g: Callable[[Vector], ArrayLike],
    *,
    barrier: BarrierOperator | Sequence[BarrierOperator],
    gamma: Sequence[float] | float,
    x_eq: ArrayLike,
    u_eq: ArrayLike,
    f_jac: Callable[[Vector, Vector], tuple[ArrayLike, ArrayLike]] | None = None,
    h_grad: Callable[[Vector], ArrayLike] | None = None,
    g_grad: Callable[[Vector], ArrayLike] | None = None,
) -> SafetyEmbeddedSystem:
    r"""Build the safety embedded system of :math:`\tilde x = [x; u]` with :math:`v = \dot u`.

    Parameters
    ----------
    f : callable
        Plant ``f(x, u) -> x_dot`` (n,).
    h : callable
        State constraints ``h(x) -> (q_x,)``.
    g : callable
        Input constraints ``g(u) -> (q_u,)``, e.g. ``[u_max - u, u - u_min]``.
    barrier : BarrierOperator or sequence
        One operator, or one per constraint in the order ``[g..., h...]``.
    gamma : float or sequence of float
        BaS gains [1/s], in the order ``[g..., h...]``.
    x_eq, u_eq : array_like
        Equilibrium; the augmented point is ``[x_eq; u_eq]`` with ``v_eq = 0``.
    f_jac, h_grad, g_grad : callable, optional
        Analytic Jacobians; when all three are given the embedded system can be
        linearized analytically.

    Returns
    -------
    SafetyEmbeddedSystem
        State ``[x, u, z_g..., z_h...]``, input ``v`` (m,).
    """
    xe = np.atleast_1d(np.asarray(x_eq, dtype=np.float64))
    ue = np.atleast_1d(np.asarray(u_eq, dtype=np.float64))
    n, m = xe.shape[0], ue.shape[0]
    if xe.ndim != 1 or ue.ndim != 1:
        raise ConfigError(f"x_eq and u_eq must be 1-D, got shapes {xe.shape}, {ue.shape}")

    def f_aug(xt: Vector, v: Vector) -> Vector:
        return np.concatenate([np.asarray(f(xt[:n], xt[n:]), dtype=np.float64), v])

    def h_aug(xt: Vector) -> Vector:
        return np.concatenate(
            [
                np.atleast_1d(np.asarray(g(xt[n:]), dtype=np.float64)),
                np.atleast_1d(np.asarray(h(xt[:n]), dtype=np.float64)),
            ]
        )

    f_jac_aug = None
    h_grad_aug = None
    if f_jac is not None:

        def f_jac_aug(xt: Vector, v: Vector) -> tuple[Vector, Vector]:
            A, B = f_jac(xt[:n], xt[n:])
            At = np.zeros((n + m, n + m))
            At[:n, :n] = np.asarray(A, dtype=np.float64).reshape(n, n)
            At[:n, n:] = np.asarray(B, dtype=np.float64).reshape(n, m)
            Bt = np.vstack([np.zeros((n, m)), np.eye(m)])
            return At, Bt

    if h_grad is not None and g_grad is not None:

        def h_grad_aug(xt: Vector) -> Vector:
            Gg = np.atleast_2d(np.asarray(g_grad(xt[n:]), dtype=np.float64)).reshape(-1, m)
            Gh = np.atleast_2d(np.asarray(h_grad(xt[:n]), dtype=np.float64)).reshape(-1, n)
            top = np.hstack([np.zeros((Gg.shape[0], n)), Gg])
            bottom = np.hstack([Gh, np.zeros((Gh.shape[0], m))])
            return np.vstack([top, bottom])

    return SafetyEmbeddedSystem(
        f=f_aug,
        h=h_aug,
        barrier=barrier,
        gamma=gamma,
        x_eq=np.concatenate([xe, ue]),
        u_eq=np.zeros(m),
        f_jac=f_jac_aug,
        h_grad=h_grad_aug,
    )
