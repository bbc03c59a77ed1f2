r"""Safety embedded systems, paper eq. ``safety embedded system``.

The plant :math:`\dot x = f(x, u)` is augmented with one barrier state per
safety function :math:`h_i(x) > 0` (paper eq. ``Augmented_Representation``):

.. math::

    \bar x = \begin{bmatrix} x \\ z \end{bmatrix}, \qquad
    \bar f = \begin{bmatrix} f(x, u) \\ f_b(x, z, u) \end{bmatrix},\qquad
    f_b = \phi(z + \beta_0) \nabla h\, f - \gamma (z + \beta_0 - \mathbf{B}(h)).

Its linearization at :math:`(x_{eq}, z_{eq}, u_{eq})` (paper eq. ``safety embedded
linear system``) is, row by row for each barrier state,

.. math::

    \bar A = \begin{bmatrix} A & 0 \\
        \phi(y)(\nabla h A + f^\top \nabla^2 h) + \gamma \mathbf{B}'(h) \nabla h &
        \phi'(y) L_f h - \gamma \end{bmatrix}, \qquad
    \bar B = \begin{bmatrix} B \\ \phi(y) \nabla h B \end{bmatrix},

with :math:`y = z_{eq} + \beta_0`. At an equilibrium (:math:`f = 0`) the Hessian
term and :math:`L_f h` vanish and this is exactly the paper's formula; the general
form is needed for the ACC, which the paper linearizes where :math:`L_f h \ne 0`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import BDF, DOP853, LSODA, RK23, RK45, Radau
from scipy.optimize import brentq

from bas_acc.core.barrier import BarrierOperator
from bas_acc.core.linearize import central_difference, numerical_jacobian
from bas_acc.errors import ConfigError, UnsafeInitialStateError

__all__ = ["SafetyEmbeddedSystem", "SimulationResult", "BarrierStateMode"]

Vector = NDArray[np.float64]
Controller = Callable[[float, Vector], ArrayLike]
_SOLVERS = {
    "RK45": RK45,
    "RK23": RK23,
    "DOP853": DOP853,
    "Radau": Radau,
    "BDF": BDF,
    "LSODA": LSODA,
}


class BarrierStateMode(StrEnum):
    r"""How the barrier state is obtained during a simulation.

    ``INTEGRATED``: z is a state integrated with :math:`\dot z = f_b` (what the IS³
    analysis is about). ``COMPUTED``: z = :math:`\beta(x) - \beta_0` at every instant
    (the paper's Remark; equal to the integrated z when z(0) = β(x0) − β0).
    """

    INTEGRATED = "integrated"
    COMPUTED = "computed"


@dataclass(frozen=True)
class SimulationResult:
    """Trajectory of a closed-loop simulation and why it ended.

    Attributes
    ----------
    t : numpy.ndarray, shape (N,)
        Times [s].
    x : numpy.ndarray, shape (N, n)
        Plant states.
    z : numpy.ndarray, shape (N, q)
        Barrier states.
    u : numpy.ndarray, shape (N, m)
        Controls recomputed at the samples.
    h : numpy.ndarray, shape (N, q)
        Safety values :math:`h_i(x(t))`.
    status : str
        ``"completed"``, ``"unsafe"``, ``"non-finite"``, ``"diverged"`` or ``"solver-failed"``.
    reason : str
        Human-readable reason, e.g. ``"unsafe: h <= 0 at t=1.234 s (constraint 0)"``.
    """

    t: Vector
    x: NDArray[np.float64]
    z: NDArray[np.float64]
    u: NDArray[np.float64]
    h: NDArray[np.float64]
    status: str
    reason: str

    @property
    def completed(self) -> bool:
        """True when the run reached ``t_final``."""
        return self.status == "completed"


def _vector(name: str, value: ArrayLike) -> Vector:
    arr = np.atleast_1d(np.asarray(value, dtype=np.float64))
    if arr.ndim != 1:
        raise ConfigError(f"{name} must be a 1-D vector, got {name}.shape={arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} must be finite, got {name}={arr.tolist()}")
    return arr


@dataclass(frozen=True)
class SafetyEmbeddedSystem:
    r"""Plant plus barrier states, paper eq. ``safety embedded system``.

    Parameters
    ----------
    f : callable
        ``f(x, u) -> x_dot``, shape (n,).
    h : callable
        ``h(x) -> (q,)`` safety values, > 0 inside the safe set (a scalar is one constraint).
    barrier : BarrierOperator or sequence of BarrierOperator
        One operator for all constraints or one per constraint.
    gamma : float or sequence of float
        BaS gains :math:`\gamma_i > 0` [1/s], one for all or one per constraint.
    x_eq : array_like, shape (n,)
        Linearization point / target of the plant.
    u_eq : array_like, shape (m,)
        Input at the linearization point.
    beta0 : array_like, optional
        Offsets :math:`\beta_{0,i}`; default :math:`\mathbf{B}(h(x_{eq}))` (paper).
    f_jac : callable, optional
        ``f_jac(x, u) -> (A, B)`` analytic Jacobians of ``f``.
    h_grad : callable, optional
        ``h_grad(x) -> (q, n)`` analytic gradients of ``h``; numerical otherwise.
    h_hess : callable, optional
        ``h_hess(x) -> (q, n, n)``; only needed for analytic linearization away from an
        equilibrium of ``f`` when ``h`` is not affine.
    """

    f: Callable[[Vector, Vector], ArrayLike]
    h: Callable[[Vector], ArrayLike]
    barrier: BarrierOperator | Sequence[BarrierOperator]
    gamma: float | Sequence[float]
    x_eq: ArrayLike
    u_eq: ArrayLike
    beta0: ArrayLike | None = None
    f_jac: Callable[[Vector, Vector], tuple[ArrayLike, ArrayLike]] | None = None
    h_grad: Callable[[Vector], ArrayLike] | None = None
    h_hess: Callable[[Vector], ArrayLike] | None = None
    _ops: tuple = field(init=False, repr=False)
    _gamma: Vector = field(init=False, repr=False)
    _beta0: Vector = field(init=False, repr=False)

    def __post_init__(self) -> None:
        x_eq = _vector("x_eq", self.x_eq)
        u_eq = _vector("u_eq", self.u_eq)
        object.__setattr__(self, "x_eq", x_eq)
        object.__setattr__(self, "u_eq", u_eq)
        f0 = np.atleast_1d(np.asarray(self.f(x_eq, u_eq), dtype=np.float64))
        if f0.shape != x_eq.shape:
            raise ConfigError(
                f"f(x_eq, u_eq) must have the shape of x_eq, got shape {f0.shape}, "
                f"x_eq.shape={x_eq.shape}"
            )
        h0 = np.atleast_1d(np.asarray(self.h(x_eq), dtype=np.float64))
        q = h0.shape[0]
        if isinstance(self.barrier, Sequence) and not isinstance(self.barrier, str):
            if len(self.barrier) != q:
                raise ConfigError(
                    f"barrier must be one operator or one per constraint, got "
                    f"{len(self.barrier)} operators for {q} constraints"
                )
            ops = tuple(self.barrier)
        else:
            ops = (self.barrier,) * q
        for op in ops:
            if not isinstance(op, BarrierOperator):
                raise ConfigError(f"barrier must implement BarrierOperator, got {op!r}")
        gam = (
            np.broadcast_to(np.asarray(self.gamma, dtype=np.float64), (q,)).copy()
            if np.ndim(self.gamma) == 0
            else np.asarray(self.gamma, dtype=np.float64)
        )
        if gam.shape != (q,):
            raise ConfigError(
                f"gamma must be a scalar or one value per constraint, got {len(gam)} "
                f"values for {q} constraints"
            )
        for g in gam:
            if not (np.isfinite(g) and g > 0):
                raise ConfigError(f"gamma must be > 0, got gamma={float(g)!r}")
        if self.beta0 is None:
            if np.any(h0 <= 0):
                raise ConfigError(
                    f"h(x_eq) must be > 0 to define beta0 = B(h(x_eq)), got h(x_eq)={h0.tolist()}"
                )
            b0 = np.array([float(op.value(h0[i])) for i, op in enumerate(ops)])
        else:
            b0 = np.broadcast_to(np.asarray(self.beta0, dtype=np.float64), (q,)).copy()
            if not np.all(np.isfinite(b0)):
                raise ConfigError(f"beta0 must be finite, got beta0={b0.tolist()}")
        object.__setattr__(self, "_ops", ops)
        object.__setattr__(self, "_gamma", gam)
        object.__setattr__(self, "_beta0", b0)

    # ---- sizes and barriers -------------------------------------------------------
    @property
    def n_x(self) -> int:
        """Number of plant states n."""
        return int(np.asarray(self.x_eq).shape[0])

    @property
    def n_z(self) -> int:
        """Number of barrier states q."""
        return int(self._beta0.shape[0])

    @property
    def n_u(self) -> int:
        """Number of inputs m."""
        return int(np.asarray(self.u_eq).shape[0])

    @property
    def beta_offset(self) -> Vector:
        r"""The offsets :math:`\beta_0` actually used, shape (q,)."""
        return self._beta0.copy()

    @property
    def gammas(self) -> Vector:
        r"""The BaS gains :math:`\gamma_i`, shape (q,)."""
        return self._gamma.copy()

    def safety(self, x: ArrayLike) -> Vector:
        """Safety values :math:`h(x)`, shape (q,)."""
        return np.atleast_1d(np.asarray(self.h(np.asarray(x, dtype=np.float64)), dtype=np.float64))

    def grad_h(self, x: ArrayLike) -> NDArray[np.float64]:
        r"""Gradients :math:`\nabla h_i(x)`, shape (q, n): analytic if given, else numerical."""
        xv = np.asarray(x, dtype=np.float64)
        if self.h_grad is not None:
            return np.atleast_2d(np.asarray(self.h_grad(xv), dtype=np.float64)).reshape(
                self.n_z, self.n_x
            )
        return central_difference(self.safety, xv)

    def beta(self, x: ArrayLike) -> Vector:
        r"""Barriers :math:`\beta_i(x) = \mathbf{B}_i(h_i(x))`, shape (q,)."""
        hv = self.safety(x)
        return np.array([float(op.value(hv[i])) for i, op in enumerate(self._ops)])

    def initial_barrier_state(self, x0: ArrayLike) -> Vector:
        r"""Default :math:`z(0) = \beta(x_0) - \beta_0` (paper Lemma 1 / Remark)."""
        return self.beta(x0) - self._beta0

    def _phi(self, y: Vector) -> Vector:
        return np.array([float(op.phi(y[i])) for i, op in enumerate(self._ops)])

    # ---- dynamics -----------------------------------------------------------------
    def f_b(self, x: ArrayLike, z: ArrayLike, u: ArrayLike) -> Vector:
        """Barrier-state rate :math:`f_b(x, z, u)` (paper eq. ``barrier states dynamics (z)``)."""
        xv = np.asarray(x, dtype=np.float64)
        uv = np.atleast_1d(np.asarray(u, dtype=np.float64))
        y = np.atleast_1d(np.asarray(z, dtype=np.float64)) + self._beta0
        lie = self.grad_h(xv) @ np.asarray(self.f(xv, uv), dtype=np.float64)
        return self._phi(y) * lie - self._gamma * (y - self.beta(xv))

    def f_bar(self, x_bar: ArrayLike, u: ArrayLike) -> Vector:
        r"""Embedded vector field :math:`\bar f = [f; f_b]`, shape (n + q,)."""
        xb = np.asarray(x_bar, dtype=np.float64)
        x, z = xb[: self.n_x], xb[self.n_x :]
        uv = np.atleast_1d(np.asarray(u, dtype=np.float64))
        return np.concatenate([np.asarray(self.f(x, uv), dtype=np.float64), self.f_b(x, z, uv)])

    @property
    def x_bar_eq(self) -> Vector:
        r"""Linearization point of the embedded state, :math:`[x_{eq}; \beta(x_{eq}) - \beta_0]`."""
        return np.concatenate([np.asarray(self.x_eq), self.initial_barrier_state(self.x_eq)])

    # ---- linearization --------------------------------------------------------------
    def linearize_numeric(self, *, eps: float | None = None) -> tuple[NDArray[np.float64], ...]:
        r"""Central-difference Jacobians of :math:`\bar f` at the point, ``(A_bar, B_bar)``."""
        xb0, u0 = self.x_bar_eq, np.asarray(self.u_eq)
        A = numerical_jacobian(lambda xb: self.f_bar(xb, u0), xb0, eps=eps)
        B = numerical_jacobian(lambda u: self.f_bar(xb0, u), u0, eps=eps)
        return A, B

    def linearize_analytic(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Analytic ``(A_bar, B_bar)`` from ``f_jac`` and ``h_grad`` (module docstring formula).

        Raises
        ------
        ConfigError
            If ``f_jac`` or ``h_grad`` is missing, or the point is not an equilibrium of
            ``f`` while ``h`` has curvature and no ``h_hess`` is given.
        """
        if self.f_jac is None or self.h_grad is None:
            raise ConfigError(
                "analytic linearization needs f_jac and h_grad, got "
                f"f_jac={'set' if self.f_jac else None}, h_grad={'set' if self.h_grad else None}"
            )
        x0, u0 = np.asarray(self.x_eq), np.asarray(self.u_eq)
        n, q, m = self.n_x, self.n_z, self.n_u
        A, B = self.f_jac(x0, u0)
        A = np.asarray(A, dtype=np.float64).reshape(n, n)
        B = np.asarray(B, dtype=np.float64).reshape(n, m)
        f0 = np.asarray(self.f(x0, u0), dtype=np.float64)
        G = self.grad_h(x0)
        hv = self.safety(x0)
        y = self.initial_barrier_state(x0) + self._beta0
        phi = self._phi(y)
        dphi = np.array([float(op.phi_prime(y[i])) for i, op in enumerate(self._ops)])
        dB = np.array([float(op.derivative(hv[i])) for i, op in enumerate(self._ops)])
        curvature = np.zeros((q, n))
        if np.any(f0 != 0.0):
            if self.h_hess is not None:
                H = np.asarray(self.h_hess(x0), dtype=np.float64).reshape(q, n, n)
                curvature = np.einsum("qij,i->qj", H, f0)
            else:
                H = np.stack(
                    [numerical_jacobian(lambda x, i=i: self.grad_h(x)[i], x0) for i in range(q)]
                )
                if np.max(np.abs(H)) > 1e-8:
                    raise ConfigError(
                        "analytic linearization away from an equilibrium needs h_hess for a "
                        f"curved h, got f(x_eq, u_eq)={f0.tolist()}"
                    )
        lie = G @ f0
        A_bar = np.zeros((n + q, n + q))
        A_bar[:n, :n] = A
        A_bar[n:, :n] = phi[:, None] * (G @ A + curvature) + (self._gamma * dB)[:, None] * G
        A_bar[n:, n:] = np.diag(dphi * lie - self._gamma)
        B_bar = np.vstack([B, phi[:, None] * (G @ B)])
        return A_bar, B_bar

    def linearize(self, *, method: str = "auto") -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Linearized ``(A_bar, B_bar)``, paper eq. ``safety embedded linear system``.

        Parameters
        ----------
        method : {"auto", "analytic", "numeric"}
            ``"auto"`` uses the analytic Jacobians when ``f_jac`` and ``h_grad`` are given,
            else central differences.
        """
        if method not in ("auto", "analytic", "numeric"):
            raise ConfigError(
                f"method must be one of 'auto', 'analytic', 'numeric', got method={method!r}"
            )
        missing = self.f_jac is None or self.h_grad is None
        if method == "numeric" or (method == "auto" and missing):
            return self.linearize_numeric()
        return self.linearize_analytic()

    def jacobian_mismatch(self) -> float:
        """Largest absolute difference between analytic and numerical ``(A_bar, B_bar)``."""
        Aa, Ba = self.linearize_analytic()
        An, Bn = self.linearize_numeric()
        return float(max(np.max(np.abs(Aa - An)), np.max(np.abs(Ba - Bn))))

    def check_jacobians(self, *, atol: float = 1e-6) -> float:
        """Raise :class:`ConfigError` if analytic and numerical Jacobians differ by > ``atol``.

        Returns the mismatch when it is within ``atol``.
        """
        err = self.jacobian_mismatch()
        if not err <= atol:
            raise ConfigError(
                "analytic and numerical Jacobians disagree: "
                f"max |difference|={err:.3e} > atol={atol:g}"
            )
        return err

    # ---- simulation ---------------------------------------------------------------
    def simulate(
        self,
        controller: Controller,
        x0: ArrayLike,
        t_final: float,
        *,
        z0: ArrayLike | None = None,
        mode: BarrierStateMode | str = BarrierStateMode.INTEGRATED,
        t_eval: ArrayLike | None = None,
        max_step: float = np.inf,
        rtol: float = 1e-8,
        atol: float = 1e-10,
        state_bound: float = 1e8,
        method: str = "RK45",
    ) -> SimulationResult:
        r"""Simulate :math:`\dot{\bar x} = \bar f(\bar x, u(t, \bar x))` with a SciPy ODE solver.

        The run stops early, with ``status``/``reason`` saying why, when any
        :math:`h_i(x) \le 0` (``"unsafe"``), when the state is not finite
        (``"non-finite"``), or when :math:`\max|\bar x|` exceeds ``state_bound``
        (``"diverged"``, e.g. a barrier state escaping to infinity).

        Parameters
        ----------
        controller : callable
            ``controller(t, x_bar) -> u`` with ``x_bar = [x; z]``.
        x0 : array_like, shape (n,)
            Initial plant state, must satisfy :math:`h(x_0) > 0`.
        t_final : float
            End time [s] (> 0).
        z0 : array_like, optional
            Initial barrier state (integrated mode only); default :math:`\beta(x_0) - \beta_0`.
        mode : BarrierStateMode or str
            ``"integrated"`` (z from :math:`\dot z = f_b`) or ``"computed"`` (z = β(x) − β0).
        t_eval : array_like, optional
            Output times [s]; default: every solver step.
        max_step, rtol, atol : float
            Solver settings, as in :func:`scipy.integrate.solve_ivp`.
        method : str
            ``"RK45"``, ``"RK23"``, ``"DOP853"``, ``"Radau"``, ``"BDF"`` or ``"LSODA"``
            (the same integrators ``solve_ivp`` uses; stepped here so that the h <= 0
            crossing is located by root finding on the step's dense output).
        state_bound : float
            Divergence threshold on :math:`\max_i |\bar x_i|`.
        """
        try:
            mode = BarrierStateMode(mode)
        except ValueError:
            raise ConfigError(
                f"mode must be 'integrated' or 'computed', got mode={mode!r}"
            ) from None
        if not (np.isfinite(t_final) and t_final > 0):
            raise ConfigError(f"t_final must be > 0, got t_final={t_final!r}")
        xi = _vector("x0", x0)
        if xi.shape != (self.n_x,):
            raise ConfigError(f"x0 must have shape ({self.n_x},), got x0.shape={xi.shape}")
        h0 = self.safety(xi)
        if np.any(h0 <= 0):
            raise UnsafeInitialStateError(f"h(x0) must be > 0, got h(x0)={h0.tolist()}")
        n, q = self.n_x, self.n_z
        if mode is BarrierStateMode.INTEGRATED:
            zi = self.initial_barrier_state(xi) if z0 is None else _vector("z0", z0)
            if zi.shape != (q,):
                raise ConfigError(f"z0 must have shape ({q},), got z0.shape={zi.shape}")
            y0 = np.concatenate([xi, zi])
        else:
            if z0 is not None:
                raise ConfigError("z0 must be None in computed mode, got a value")
            y0 = xi
        first_bad: list[float] = []

        def full(y: Vector) -> Vector:
            if mode is BarrierStateMode.INTEGRATED:
                return y
            return np.concatenate([y, self.initial_barrier_state(y)])

        def rhs(t: float, y: Vector) -> Vector:
            xb = full(y)
            u = np.atleast_1d(np.asarray(controller(t, xb), dtype=np.float64))
            dy = (
                self.f_bar(xb, u)
                if mode is BarrierStateMode.INTEGRATED
                else np.asarray(self.f(xb[:n], u), dtype=np.float64)
            )
            if not (np.all(np.isfinite(dy)) and np.all(np.isfinite(y))) and not first_bad:
                first_bad.append(t)
                h_bad = self.safety(xb[:n]) if np.all(np.isfinite(xb[:n])) else np.zeros(0)
                if np.any(h_bad <= 0):
                    first_bad.append(float(np.argmin(h_bad)))
            return dy

        if method not in _SOLVERS:
            raise ConfigError(f"method must be one of {sorted(_SOLVERS)}, got method={method!r}")
        grid = None if t_eval is None else np.sort(np.asarray(t_eval, dtype=np.float64))
        solver = _SOLVERS[method](
            rhs, 0.0, y0, float(t_final), max_step=max_step, rtol=rtol, atol=atol
        )
        ts: list[float] = [0.0]
        ys_list: list[Vector] = [y0.copy()]
        if grid is not None:
            ts, ys_list = [], []
            k_grid = 0
            while k_grid < grid.size and grid[k_grid] <= 0.0:
                ts.append(float(grid[k_grid]))
                ys_list.append(y0.copy())
                k_grid += 1
        status, reason = "", ""
        while not status:
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                message = solver.step()
            t_old, t_new, y_new = float(solver.t_old or 0.0), float(solver.t), solver.y.copy()
            if solver.status == "failed":
                if len(first_bad) == 2:
                    status = "unsafe"
                    reason = (
                        f"unsafe: h <= 0 at t={first_bad[0]:.6g} s "
                        f"(constraint {int(first_bad[1])}, the barrier is undefined beyond)"
                    )
                elif first_bad:
                    status, reason = "non-finite", f"non-finite state at t={first_bad[0]:.6g} s"
                elif np.min(h_last := self.safety(solver.y[:n])) < 1e-6 * max(1.0, *h0):
                    # the barrier state blows up as h -> 0+ and the step size collapses
                    status = "unsafe"
                    reason = (
                        f"unsafe: h -> 0 at t={t_new:.6g} s (constraint {int(np.argmin(h_last))}, "
                        "solver stalled at the boundary)"
                    )
                else:
                    status, reason = "solver-failed", f"solver failed at t={t_new:.6g} s: {message}"
                break
            if not np.all(np.isfinite(y_new)):
                status, reason = "non-finite", f"non-finite state at t={t_new:.6g} s"
                break
            dense = solver.dense_output()
            t_stop = None
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                h_new = self.safety(y_new[:n])
            if np.any(h_new <= 0):
                i = int(np.argmin(h_new))
                t_stop = t_new
                try:
                    t_stop = float(
                        brentq(lambda s, i=i, d=dense: self.safety(d(s)[:n])[i], t_old, t_new)
                    )
                except ValueError:
                    pass
                status = "unsafe"
                reason = f"unsafe: h <= 0 at t={t_stop:.6g} s (constraint {i})"
            elif np.max(np.abs(y_new)) > state_bound:
                t_stop = t_new
                status = "diverged"
                reason = f"diverged: |state| > {state_bound:g} at t={t_new:.6g} s"
            elif solver.status == "finished":
                status, reason = "completed", "completed"
            t_end = t_new if t_stop is None else t_stop
            if grid is None:
                ts.append(t_end)
                ys_list.append(y_new if t_stop is None else dense(t_stop))
            else:
                while k_grid < grid.size and grid[k_grid] <= t_end:
                    ts.append(float(grid[k_grid]))
                    ys_list.append(dense(grid[k_grid]))
                    k_grid += 1
                if t_stop is not None and (not ts or ts[-1] < t_stop):
                    ts.append(t_stop)
                    ys_list.append(dense(t_stop))
        t_arr = np.asarray(ts, dtype=np.float64)
        y_arr = np.array(ys_list).reshape(t_arr.size, -1)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            ys = np.array([full(y_arr[k]) for k in range(t_arr.size)]).reshape(t_arr.size, n + q)
            us = np.array(
                [
                    np.atleast_1d(np.asarray(controller(t_arr[k], ys[k]), dtype=np.float64))
                    for k in range(t_arr.size)
                ]
            ).reshape(t_arr.size, -1)
            hs = np.array([self.safety(ys[k, :n]) for k in range(t_arr.size)]).reshape(
                t_arr.size, q
            )
        return SimulationResult(
            t=t_arr, x=ys[:, :n], z=ys[:, n:], u=us, h=hs, status=status, reason=reason
        )
