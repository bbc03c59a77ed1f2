r"""Linear design tools for linearized safety embedded systems (python-control naming).

* :func:`closed_loop_eigenvalues` — :math:`\operatorname{eig}(A - BK)` for :math:`u = -Kx`.
* :func:`lqr` — ``K, S, E`` from the continuous algebraic Riccati equation.
* :func:`place` — pole placement that copes with uncontrollable barrier-state modes.
* :func:`controllable_subspace` — orthonormal bases of the controllable subspace and
  its complement (Kalman decomposition).

Why the BaS modes are uncontrollable
------------------------------------
Linearizing a safety embedded system at an equilibrium gives, for each barrier state,
the row :math:`\dot z = \nabla\beta A x + \gamma\nabla\beta x - \gamma z + \nabla\beta B u`
(paper eq. ``safety embedded linear system`` with :math:`\nabla\beta = \phi(\beta_0)\nabla h`).
The combination :math:`w = z - \nabla\beta\, x` obeys :math:`\dot w = -\gamma w` whatever
``u`` is: to first order z is a function of x, and the mode :math:`-\gamma` is
uncontrollable. A gain :math:`K = [K_x, k_z]` therefore acts on the x-dynamics only
through :math:`K_x + k_z\nabla\beta`, and the z-gain is a free parameter of the
linear design (it matters for the nonlinear closed loop, which is where safety lives).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike, NDArray

from bas_acc.errors import ConfigError

__all__ = [
    "BasGainWarning",
    "closed_loop_eigenvalues",
    "controllable_subspace",
    "lqr",
    "place",
]

Matrix = NDArray[np.float64]


class BasGainWarning(UserWarning):
    """A barrier-state gain was chosen by a default rule or came out (near) zero."""


def _matrices(A: ArrayLike, B: ArrayLike) -> tuple[Matrix, Matrix]:
    Am = np.atleast_2d(np.asarray(A, dtype=np.float64))
    Bm = np.asarray(B, dtype=np.float64)
    if Bm.ndim == 1:
        Bm = Bm[:, None]
    n = Am.shape[0]
    if Am.shape != (n, n):
        raise ConfigError(f"A must be square, got A.shape={Am.shape}")
    if Bm.ndim != 2 or Bm.shape[0] != n:
        raise ConfigError(f"B must have {n} rows, got B.shape={Bm.shape}")
    if not (np.all(np.isfinite(Am)) and np.all(np.isfinite(Bm))):
        raise ConfigError("A and B must be finite")
    return Am, Bm


def closed_loop_eigenvalues(A: ArrayLike, B: ArrayLike, K: ArrayLike) -> NDArray[np.complex128]:
    r"""Eigenvalues of :math:`A - BK` (closed loop under :math:`u = -Kx`), sorted by real part.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    K : array_like, shape (m, n)
    """
    Am, Bm = _matrices(A, B)
    Km = np.atleast_2d(np.asarray(K, dtype=np.float64))
    if Km.shape != (Bm.shape[1], Am.shape[0]):
        raise ConfigError(
            f"K must have shape ({Bm.shape[1]}, {Am.shape[0]}), got K.shape={Km.shape}"
        )
    eig = np.linalg.eigvals(Am - Bm @ Km)
    return eig[np.lexsort((eig.imag, eig.real))]


def controllable_subspace(
    A: ArrayLike, B: ArrayLike, *, rtol: float = 1e-9
) -> tuple[Matrix, Matrix]:
    r"""Orthonormal bases ``(T_c, T_u)`` of the controllable subspace and its complement.

    :math:`T_c` spans :math:`\operatorname{im}[B, AB, \dots, A^{n-1}B]`; the rank is
    decided by singular values above ``rtol`` times the largest. :math:`T_u^\top`
    spans the uncontrollable left-invariant subspace: :math:`T_u^\top B = 0` and
    :math:`T_u^\top A = A_{uu} T_u^\top`.
    """
    Am, Bm = _matrices(A, B)
    n = Am.shape[0]
    blocks = [Bm]
    for _ in range(n - 1):
        blocks.append(Am @ blocks[-1])
    C = np.hstack(blocks)
    U, s, _ = np.linalg.svd(C)
    r = int(np.sum(s > rtol * max(s[0], 1e-300))) if s.size else 0
    return U[:, :r], U[:, r:]


def lqr(
    A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike
) -> tuple[Matrix, Matrix, NDArray[np.complex128]]:
    r"""Linear quadratic regulator, :math:`\min\int_0^\infty x^\top Q x + u^\top R u\,dt`.

    Solves :math:`A^\top S + S A - S B R^{-1} B^\top S + Q = 0` with
    :func:`scipy.linalg.solve_continuous_are`. Uncontrollable BaS modes are stable
    (:math:`-\gamma`), so the pair stays stabilizable and the Riccati equation solvable.

    Returns
    -------
    K : numpy.ndarray, shape (m, n)
        Gain :math:`R^{-1} B^\top S` for :math:`u = -Kx`.
    S : numpy.ndarray, shape (n, n)
        Riccati solution.
    E : numpy.ndarray, shape (n,)
        Closed-loop eigenvalues.
    """
    Am, Bm = _matrices(A, B)
    n, m = Bm.shape
    Qm = np.atleast_2d(np.asarray(Q, dtype=np.float64))
    Rm = np.atleast_2d(np.asarray(R, dtype=np.float64))
    if Qm.shape != (n, n):
        raise ConfigError(f"Q must have shape ({n}, {n}), got Q.shape={Qm.shape}")
    if Rm.shape != (m, m):
        raise ConfigError(f"R must have shape ({m}, {m}), got R.shape={Rm.shape}")
    if np.min(np.linalg.eigvalsh(0.5 * (Rm + Rm.T))) <= 0:
        raise ConfigError("R must be positive definite")
    S = sla.solve_continuous_are(Am, Bm, Qm, Rm)
    K = np.linalg.solve(Rm, Bm.T @ S)
    return K, S, closed_loop_eigenvalues(Am, Bm, K)


def _match_poles(
    required: NDArray[np.complex128], poles: list[complex], tol: float
) -> list[complex]:
    remaining = list(poles)
    for lam in required:
        dist = [abs(p - lam) for p in remaining]
        k = int(np.argmin(dist)) if dist else -1
        if k < 0 or dist[k] > tol * max(1.0, abs(lam)):
            raise ConfigError(
                "poles must include every uncontrollable eigenvalue (feedback cannot move it), "
                f"got poles={[complex(p) for p in poles]}, uncontrollable eigenvalues="
                f"{[complex(v) for v in required]}"
            )
        remaining.pop(k)
    return remaining


def place(
    A: ArrayLike,
    B: ArrayLike,
    poles: Sequence[complex] | ArrayLike,
    *,
    bas_indices: Sequence[int] | None = None,
    bas_gain: ArrayLike | str | None = None,
    method: str = "YT",
    rtol: float = 1e-9,
    pole_tol: float = 1e-6,
) -> Matrix:
    r"""Pole placement, eig(A − BK) = p, that chooses the BaS gain deliberately.

    Controllable pair: :func:`scipy.signal.place_poles` (``method``, default ``"YT"``,
    Yang–Tits; ``"KNV0"`` is Kautsky–Nichols–Van Dooren). If ``bas_indices`` is given
    and a BaS column of K comes out zero, a :class:`BasGainWarning` is raised.

    Uncontrollable pair (the usual case for a linearized safety embedded system, see
    the module docstring): the uncontrollable eigenvalues (the :math:`-\gamma_i`) must
    be among ``poles``; the remaining poles are placed on the controllable subspace
    :math:`T_c` (Kalman decomposition) with ``place_poles``, giving the minimum-norm gain
    :math:`K_0 = K_c T_c^\top` (no component along the uncontrollable directions
    :math:`W = T_u^\top`). Every :math:`K = K_0 + M W` has the same closed-loop
    eigenvalues, because :math:`W B = 0` and :math:`W A = A_{uu} W`. The BaS gain is then
    chosen by this rule:

    * ``bas_gain`` numeric, shape (m, len(bas_indices)): M is solved so that the BaS
      columns of K equal ``bas_gain`` to rounding (needs as many uncontrollable modes
      as BaS indices, with :math:`W` invertible on those columns). This is how the paper's
      example-1 gain is reproduced: ``bas_gain=-4.2902`` gives
      ``K = [-2.1143, 5.2857, -4.2902]``.
    * ``bas_gain="min_norm"``: keep :math:`K_0` (smallest Frobenius norm).
    * ``bas_gain=None``: keep :math:`K_0` and emit a :class:`BasGainWarning` that the
      BaS gain was not chosen (it is small and, for safety, usually too small).

    A BaS gain that is exactly zero without being asked for always raises a
    :class:`BasGainWarning`.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    poles : sequence of complex, length n
        Desired closed-loop eigenvalues (complex ones in conjugate pairs).
    bas_indices : sequence of int, optional
        Indices of the barrier states in the state vector.
    bas_gain : array_like or "min_norm", optional
        BaS gain rule, see above.
    method : {"YT", "KNV0"}
        Passed to :func:`scipy.signal.place_poles`.
    rtol : float
        Rank tolerance of the controllability test.
    pole_tol : float
        Relative tolerance to match uncontrollable eigenvalues with ``poles``.

    Returns
    -------
    numpy.ndarray, shape (m, n)
        Gain K for :math:`u = -Kx`.
    """
    from scipy.signal import place_poles  # lazy: scipy.signal costs ~1 s to import

    Am, Bm = _matrices(A, B)
    n, m = Bm.shape
    p = np.atleast_1d(np.asarray(poles, dtype=np.complex128))
    if p.shape != (n,):
        raise ConfigError(f"poles must hold {n} values, got {p.size}")
    bas = [] if bas_indices is None else [int(i) for i in bas_indices]
    for i in bas:
        if not 0 <= i < n:
            raise ConfigError(f"bas_indices must be in [0, {n - 1}], got {i}")
    if isinstance(bas_gain, str) and bas_gain != "min_norm":
        raise ConfigError(f"bas_gain must be a number, an array or 'min_norm', got {bas_gain!r}")
    if bas_gain is not None and not isinstance(bas_gain, str) and not bas:
        raise ConfigError("bas_gain needs bas_indices (which states are barrier states)")
    Tc, Tu = controllable_subspace(Am, Bm, rtol=rtol)
    r = Tc.shape[1]
    if r == n:
        if bas_gain is not None and not isinstance(bas_gain, str):
            raise ConfigError(
                "bas_gain can only be chosen when the BaS modes are uncontrollable; "
                "the pair (A, B) is controllable, so K is fixed by the poles"
            )
        K = place_poles(Am, Bm, p, method=method).gain_matrix
    else:
        if r == 0:
            raise ConfigError("the pair (A, B) has no controllable mode (B = 0?)")
        Auu = Tu.T @ Am @ Tu
        rest = _match_poles(np.linalg.eigvals(Auu), list(p), pole_tol)
        Ac, Bc = Tc.T @ Am @ Tc, Tc.T @ Bm
        Kc = place_poles(Ac, Bc, np.asarray(rest), method=method).gain_matrix
        K = Kc @ Tc.T
        W = Tu.T
        if bas_gain is None:
            if bas:
                warnings.warn(
                    "BaS modes are uncontrollable in the linearization; bas_gain not given, "
                    f"using the minimum-norm gain with BaS gain {K[:, bas].ravel().tolist()}. "
                    "Pass bas_gain=... to choose it (or 'min_norm' to accept this).",
                    BasGainWarning,
                    stacklevel=2,
                )
        elif not isinstance(bas_gain, str):
            G = np.asarray(bas_gain, dtype=np.float64).reshape(m, len(bas))
            Wb = W[:, bas]
            if Wb.shape[0] != Wb.shape[1] or np.linalg.matrix_rank(Wb) < Wb.shape[0]:
                raise ConfigError(
                    f"bas_gain cannot be imposed: {W.shape[0]} uncontrollable modes for "
                    f"{len(bas)} BaS indices (need a square invertible coupling)"
                )
            M = (G - K[:, bas]) @ np.linalg.inv(Wb)
            K = K + M @ W
    got = np.sort_complex(np.linalg.eigvals(Am - Bm @ K))
    want = np.sort_complex(p)
    if np.max(np.abs(got - want) / np.maximum(1.0, np.abs(want))) > 1e-6:
        warnings.warn(
            f"placed eigenvalues {got.tolist()} differ from the requested poles {want.tolist()} "
            "(ill-conditioned placement)",
            BasGainWarning,
            stacklevel=2,
        )
    if (
        bas
        and np.any(np.all(K[:, bas] == 0.0, axis=0))
        and not (bas_gain is not None and not isinstance(bas_gain, str))
    ):
        warnings.warn(
            f"pole placement returned a zero BaS gain for states {bas}: the barrier state "
            "does not enter the control law",
            BasGainWarning,
            stacklevel=2,
        )
    return K
