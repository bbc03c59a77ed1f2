r"""Barrier operators :math:`\mathbf{B}` (paper, Definition "Barrier Functions").

A barrier operator maps a safety value :math:`\eta = h(x) > 0` to a barrier
:math:`\beta = \mathbf{B}(\eta)` that blows up as :math:`\eta \to 0^+`. The
barrier-state dynamics (paper eq. ``barrier states dynamics (z)``) need four maps:

* :math:`\mathbf{B}(\eta)` (:meth:`value`),
* :math:`\mathbf{B}'(\eta)` (:meth:`derivative`),
* :math:`\mathbf{B}^{-1}(y)` (:meth:`inverse`),
* :math:`\phi(y) = \mathbf{B}' \circ \mathbf{B}^{-1}(y)` (:meth:`phi`), which the
  definition requires to be smooth everywhere, and its derivative :meth:`phi_prime`
  (needed for analytic Jacobians of the embedded system).

Any object with these five methods satisfies :class:`BarrierOperator` and can be
plugged into :class:`bas_acc.core.embedded.SafetyEmbeddedSystem`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["BarrierOperator", "InverseBarrier", "LogBarrier"]


@runtime_checkable
class BarrierOperator(Protocol):
    r"""Protocol of a barrier operator :math:`\mathbf{B}` (paper, Definition 3).

    All methods act elementwise on scalars or arrays and return float arrays.
    """

    name: str

    def value(self, eta: ArrayLike) -> NDArray[np.float64]:
        r"""Barrier :math:`\mathbf{B}(\eta)` for :math:`\eta > 0`."""
        ...

    def derivative(self, eta: ArrayLike) -> NDArray[np.float64]:
        r"""Derivative :math:`\mathbf{B}'(\eta)`."""
        ...

    def inverse(self, y: ArrayLike) -> NDArray[np.float64]:
        r"""Inverse :math:`\mathbf{B}^{-1}(y)` for ``y`` in the range of ``B``."""
        ...

    def phi(self, y: ArrayLike) -> NDArray[np.float64]:
        r"""Composition :math:`\phi(y) = \mathbf{B}'(\mathbf{B}^{-1}(y))`, smooth for all ``y``."""
        ...

    def phi_prime(self, y: ArrayLike) -> NDArray[np.float64]:
        r"""Derivative :math:`\phi'(y)` of :meth:`phi`."""
        ...


@dataclass(frozen=True)
class InverseBarrier:
    r"""Inverse (Carroll) barrier :math:`\mathbf{B}(\eta) = 1/\eta`.

    Then :math:`\mathbf{B}'(\eta) = -1/\eta^2`, :math:`\mathbf{B}^{-1}(y) = 1/y` and
    :math:`\phi(y) = \mathbf{B}'\circ\mathbf{B}^{-1}(y) = -y^2`, so the BaS equation
    reads :math:`\dot z = -(z+\beta_0)^2 L_f h - \gamma(z + \beta_0 - 1/h)` as in the
    paper's examples.
    """

    name: str = "inverse"

    def value(self, eta: ArrayLike) -> NDArray[np.float64]:
        r"""Barrier :math:`1/\eta`."""
        return 1.0 / np.asarray(eta, dtype=np.float64)

    def derivative(self, eta: ArrayLike) -> NDArray[np.float64]:
        r"""Derivative :math:`-1/\eta^2`."""
        e = np.asarray(eta, dtype=np.float64)
        return -1.0 / (e * e)

    def inverse(self, y: ArrayLike) -> NDArray[np.float64]:
        """Inverse :math:`1/y`."""
        return 1.0 / np.asarray(y, dtype=np.float64)

    def phi(self, y: ArrayLike) -> NDArray[np.float64]:
        """Composition :math:`-y^2`."""
        yy = np.asarray(y, dtype=np.float64)
        return -(yy * yy)

    def phi_prime(self, y: ArrayLike) -> NDArray[np.float64]:
        """Derivative :math:`-2y`."""
        return -2.0 * np.asarray(y, dtype=np.float64)


@dataclass(frozen=True)
class LogBarrier:
    r"""Logarithmic barrier :math:`\mathbf{B}(\eta) = -\log(\eta/(1+\eta)) = \log(1 + 1/\eta)`.

    Then :math:`\mathbf{B}'(\eta) = -1/(\eta(1+\eta))`,
    :math:`\mathbf{B}^{-1}(y) = 1/(e^y - 1)` and
    :math:`\phi(y) = -(e^y - 1)^2/e^y = 2 - 2\cosh y`, smooth everywhere as the
    paper's definition requires. Used in the paper's two-robot example.
    """

    name: str = "log"

    def value(self, eta: ArrayLike) -> NDArray[np.float64]:
        r"""Barrier :math:`\log(1 + 1/\eta)`."""
        return np.log1p(1.0 / np.asarray(eta, dtype=np.float64))

    def derivative(self, eta: ArrayLike) -> NDArray[np.float64]:
        r"""Derivative :math:`-1/(\eta(1+\eta))`."""
        e = np.asarray(eta, dtype=np.float64)
        return -1.0 / (e * (1.0 + e))

    def inverse(self, y: ArrayLike) -> NDArray[np.float64]:
        """Inverse :math:`1/(e^y - 1)`."""
        return 1.0 / np.expm1(np.asarray(y, dtype=np.float64))

    def phi(self, y: ArrayLike) -> NDArray[np.float64]:
        r"""Composition :math:`2 - 2\cosh y`."""
        return 2.0 - 2.0 * np.cosh(np.asarray(y, dtype=np.float64))

    def phi_prime(self, y: ArrayLike) -> NDArray[np.float64]:
        r"""Derivative :math:`-2\sinh y`."""
        return -2.0 * np.sinh(np.asarray(y, dtype=np.float64))
