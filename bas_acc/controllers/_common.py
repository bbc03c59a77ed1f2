"""Small helpers shared by the controllers: input checks and the reciprocal barrier integrator.

Private module: the public names live in the controller modules.
"""

from __future__ import annotations

import math

from bas_acc.errors import ConfigError

__all__ = [
    "check_finite",
    "check_positive",
    "check_positive_int",
    "integrate_reciprocal_barrier",
]


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def check_positive(name: str, value: float) -> float:
    """Return ``value`` as a float if it is a finite number > 0, else raise :class:`ConfigError`."""
    if not _is_number(value) or not math.isfinite(value) or not value > 0:
        raise ConfigError(f"{name} must be > 0, got {name}={value!r}")
    return float(value)


def check_finite(name: str, value: float) -> float:
    """Return ``value`` as a float if it is a finite number, else raise :class:`ConfigError`."""
    if not _is_number(value) or not math.isfinite(value):
        raise ConfigError(f"{name} must be a finite number, got {name}={value!r}")
    return float(value)


def check_positive_int(name: str, value: int) -> int:
    """Return ``value`` if it is an int >= 1, else raise :class:`ConfigError`."""
    if not isinstance(value, int) or isinstance(value, bool) or value < 1:
        raise ConfigError(f"{name} must be an integer >= 1, got {name}={value!r}")
    return value


def integrate_reciprocal_barrier(
    y: float,
    h0: float,
    h1: float,
    hdot0: float,
    hdot1: float,
    dt: float,
    gamma: float,
) -> float:
    r"""Integrate the inverse-barrier BaS over one sample interval, in reciprocal form.

    For the inverse barrier :math:`\beta = 1/h` the barrier state of the paper
    (section "Barrier States", BaS dynamics with :math:`\mathbf{B}(h) = 1/h`) obeys

    .. math:: \dot w = -w^2\,\dot h - \gamma\,(w - 1/h), \qquad w = z + \beta_0,

    which is stiff when :math:`h \to 0` (the Jacobian :math:`-2w\dot h - \gamma`
    grows like :math:`1/h`). With :math:`y = 1/w` the same ODE reads

    .. math:: \dot y = \dot h + \gamma\, y\,(1 - y/h),

    whose Jacobian at the exact solution :math:`y = h` is :math:`-\gamma`: not
    stiff for any :math:`h > 0`. Both forms have the same solution while
    :math:`w > 0`; a finite-time blow-up of :math:`z` shows as :math:`y \to 0`.

    :math:`h(t)` over the interval is the cubic Hermite interpolant of the two
    samples ``(h0, hdot0)`` and ``(h1, hdot1)``, and :math:`\dot h` its
    derivative, so :math:`y = h` is an exact solution of the interpolated ODE
    and the paper's remark (:math:`z = \beta(x) - \beta_0`) holds up to the RK4
    error. Sub-steps are added when :math:`|\gamma (1 - 2y/h)|\,\Delta t` is large
    (e.g. a barrier state far from its barrier) or when :math:`\dot h` changes by
    more than 2 % of :math:`h/\Delta t` over the step (close to the boundary).

    Parameters
    ----------
    y : float
        Reciprocal barrier state :math:`1/(z + \beta_0)` at the start [same unit as h].
    h0, h1 : float
        Safety function at the start and end of the interval (both > 0).
    hdot0, hdot1 : float
        Its time derivative :math:`L_f h` at the start and end [unit of h per s].
    dt : float
        Interval length [s], > 0.
    gamma : float
        BaS gain :math:`\gamma` [1/s], > 0.

    Returns
    -------
    float
        The reciprocal barrier state at the end of the interval (may be <= 0 or
        non-finite, e.g. NaN for non-finite inputs, if the barrier state diverged;
        the caller checks).
    """
    m0 = hdot0 * dt
    m1 = hdot1 * dt
    h_low = h0 if h0 < h1 else h1
    stiffness = abs(gamma * (1.0 - 2.0 * y / h_low)) * dt
    swing = abs(m1 - m0) / h_low  # change of ḣ over the step, relative to h
    if not math.isfinite(stiffness + swing):
        return math.nan  # broken input: the caller flags the barrier state as diverged
    if stiffness < 0.5 and swing < 0.02:
        # one RK4 step: the Hermite interpolant is needed only at s = 0, 1/2, 1
        h_mid = 0.5 * (h0 + h1) + 0.125 * (m0 - m1)
        if h_mid <= 0.0:
            h_mid = 0.5 * (h0 + h1)
        hd_mid = (1.5 * (h1 - h0) - 0.25 * (m0 + m1)) / dt
        k1 = hdot0 + gamma * y * (1.0 - y / h0)
        y2 = y + 0.5 * dt * k1
        k2 = hd_mid + gamma * y2 * (1.0 - y2 / h_mid)
        y3 = y + 0.5 * dt * k2
        k3 = hd_mid + gamma * y3 * (1.0 - y3 / h_mid)
        y4 = y + dt * k3
        k4 = hdot1 + gamma * y4 * (1.0 - y4 / h1)
        return y + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    n = min(1000, int(max(stiffness / 0.5, swing / 0.02)) + 1)
    ds = 1.0 / n
    hs = ds * dt  # sub-step in seconds
    inv_dt = 1.0 / dt

    def rhs(yv: float, s: float) -> float:
        s2 = s * s
        s3 = s2 * s
        h = (
            (2 * s3 - 3 * s2 + 1) * h0
            + (s3 - 2 * s2 + s) * m0
            + (3 * s2 - 2 * s3) * h1
            + (s3 - s2) * m1
        )
        if h <= 0.0:  # the cubic can dip below zero between two tiny positive samples
            h = (1.0 - s) * h0 + s * h1
        hd = (
            (6 * s2 - 6 * s) * h0
            + (3 * s2 - 4 * s + 1) * m0
            + (6 * s - 6 * s2) * h1
            + (3 * s2 - 2 * s) * m1
        ) * inv_dt
        return hd + gamma * yv * (1.0 - yv / h)

    s = 0.0
    for _ in range(n):
        k1 = rhs(y, s)
        k2 = rhs(y + 0.5 * hs * k1, s + 0.5 * ds)
        k3 = rhs(y + 0.5 * hs * k2, s + 0.5 * ds)
        k4 = rhs(y + hs * k3, s + ds)
        y = y + hs / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        s += ds
    return y
