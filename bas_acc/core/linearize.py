r"""Numerical linearization by central differences (python-control style: the point is explicit).

``A, B = linearize(f, x_eq, u_eq)`` returns :math:`A = \partial f/\partial x` and
:math:`B = \partial f/\partial u` at :math:`(x_{eq}, u_{eq})`, as used for the
paper's linearized safety embedded system (paper eq. ``safety embedded linear system``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bas_acc.errors import ConfigError

__all__ = ["numerical_jacobian", "central_difference", "linearize"]


def _as_vector(name: str, value: ArrayLike) -> NDArray[np.float64]:
    arr = np.atleast_1d(np.asarray(value, dtype=np.float64))
    if arr.ndim != 1:
        raise ConfigError(f"{name} must be a 1-D vector, got {name}.shape={arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} must be finite, got {name}={arr.tolist()}")
    return arr


def numerical_jacobian(
    fun: Callable[[NDArray[np.float64]], ArrayLike],
    x: ArrayLike,
    *,
    eps: float | None = None,
) -> NDArray[np.float64]:
    r"""Central-difference Jacobian of ``fun`` at ``x``.

    Parameters
    ----------
    fun : callable
        ``fun(x) -> array_like`` of shape (p,).
    x : array_like, shape (n,)
        Point of evaluation.
    eps : float, optional
        Step; default :math:`\epsilon^{1/3}\max(1, |x_j|)` per coordinate
        (:math:`\epsilon` = machine epsilon), the usual choice for central differences.

    Returns
    -------
    numpy.ndarray, shape (p, n)
    """
    x0 = _as_vector("x", x)
    if eps is not None and not (eps > 0 and np.isfinite(eps)):
        raise ConfigError(f"eps must be > 0, got eps={eps!r}")
    return central_difference(fun, x0, eps)


def central_difference(
    fun: Callable[[NDArray[np.float64]], ArrayLike],
    x0: NDArray[np.float64],
    eps: float | None = None,
) -> NDArray[np.float64]:
    """:func:`numerical_jacobian` without input checks (for use inside ODE right-hand sides)."""
    f0 = np.atleast_1d(np.asarray(fun(x0), dtype=np.float64))
    jac = np.empty((f0.shape[0], x0.shape[0]))
    base = np.finfo(np.float64).eps ** (1.0 / 3.0)
    for j in range(x0.shape[0]):
        step = eps if eps is not None else base * max(1.0, abs(x0[j]))
        xp = x0.copy()
        xm = x0.copy()
        xp[j] += step
        xm[j] -= step
        fp = np.atleast_1d(np.asarray(fun(xp), dtype=np.float64))
        fm = np.atleast_1d(np.asarray(fun(xm), dtype=np.float64))
        jac[:, j] = (fp - fm) / (2.0 * step)
    return jac


def linearize(
    f: Callable[[NDArray[np.float64], NDArray[np.float64]], ArrayLike],
    x_eq: ArrayLike,
    u_eq: ArrayLike,
    *,
    eps: float | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    r"""Linearize :math:`\dot x = f(x, u)` at :math:`(x_{eq}, u_{eq})` by central differences.

    Parameters
    ----------
    f : callable
        ``f(x, u) -> x_dot`` with ``x`` of shape (n,), ``u`` of shape (m,).
    x_eq : array_like, shape (n,)
        State of the linearization point (need not be an equilibrium).
    u_eq : array_like, shape (m,)
        Input of the linearization point.
    eps : float, optional
        Difference step, see :func:`numerical_jacobian`.

    Returns
    -------
    A : numpy.ndarray, shape (n, n)
        :math:`\partial f / \partial x`.
    B : numpy.ndarray, shape (n, m)
        :math:`\partial f / \partial u`.
    """
    x0 = _as_vector("x_eq", x_eq)
    u0 = _as_vector("u_eq", u_eq)
    A = numerical_jacobian(lambda x: f(x, u0), x0, eps=eps)
    B = numerical_jacobian(lambda u: f(x0, u), u0, eps=eps)
    return A, B
