r"""The closed-form free motion of the deflection of the visco-elastic joint, vectorised over time.

:math:`\ddot\phi + 2\zeta\dot\phi + \omega^2\phi = 0` in three regimes that keep every entry accurate, for
:meth:`envs.models.visco_elastic.ViscoElasticJoint.transition` (the one step of the environments and the solvers).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
_Entries = tuple[FloatArray, FloatArray, FloatArray, FloatArray]  # p11, p12, p22 and the integral of h, filled per regime

# Below this |kappa * t| the hyperbolic/trigonometric closed forms lose accuracy to cancellation;
# the power series in z = kappa^2 t^2 is used instead (it converges quickly for |z| < 1).
_SERIES_TERMS = 20
# Below this omega * t the integral of the impulse response is taken from its Taylor series:
# the closed form (1 - Phi_11) / omega^2 would cancel catastrophically.
_SMALL_OMEGA_T = 0.05
_TAYLOR_TERMS = 48


def oscillator_transition(zeta: float, omega: float, t: FloatArray, with_integral: bool = True) -> tuple[FloatArray, ...]:
    r"""Closed-form :math:`e^{A_\phi t}` of the deflection and :math:`\int_0^t h`, vectorised.

    For :math:`\ddot\phi + 2\zeta\dot\phi + \omega^2\phi = 0`, with :math:`\kappa^2 = \zeta^2 -
    \omega^2`, :math:`C = \cosh\kappa t`, :math:`S = \sinh(\kappa t)/\kappa` and
    :math:`E = e^{-\zeta t}`:
    :math:`\Phi_{11} = E(C + \zeta S)`, :math:`\Phi_{12} = E S = h(t)` (the impulse response),
    :math:`\Phi_{21} = -\omega^2 E S`, :math:`\Phi_{22} = E(C - \zeta S)`, and
    :math:`\int_0^t h = (1 - \Phi_{11})/\omega^2`. Three regimes keep every entry accurate:
    two decaying exponentials when :math:`\kappa t \ge 1` (overdamped; no overflow, no
    cancellation), sines and cosines when :math:`i\kappa t \ge 1` (underdamped), and the power
    series in :math:`z = \kappa^2 t^2` in between (near-critical and short times). The integral
    of :math:`h` comes from its Taylor series where :math:`\omega t` is small; ``with_integral=False``
    skips it (the switching function needs only :math:`e^{At}B`) and returns zeros in its place.
    """
    shape = t.shape
    t = t.reshape(-1)
    omega2 = omega * omega
    kappa2 = (zeta - omega) * (zeta + omega)
    z = kappa2 * t * t
    entries = (np.empty_like(t), np.empty_like(t), np.empty_like(t), np.empty_like(t))  # p11, p12, p22, integral
    over = z >= 1.0
    if np.any(over):
        _overdamped(zeta, omega2, math.sqrt(kappa2), t, over, entries)
    under = z <= -1.0
    if np.any(under):
        _underdamped(zeta, omega2, math.sqrt(-kappa2), t, under, entries)
    near = ~(over | under)
    if np.any(near):
        _near_critical(zeta, omega2, t, z, near, entries)
    p11, p12, p22, integral = entries
    # Only in the near-critical regime can omega*t be small with zeta*t bounded (zeta*t < 1.01
    # there), which is where the Taylor series converges without cancellation.
    small = near & (omega * t < _SMALL_OMEGA_T)
    if not with_integral:
        integral_values = np.zeros_like(t)
        return tuple(a.reshape(shape) for a in (p11, p12, -omega2 * p12, p22, integral_values))
    if np.any(small):
        integral[small] = _impulse_integral_taylor(t[small], zeta, omega2)
    return tuple(a.reshape(shape) for a in (p11, p12, -omega2 * p12, p22, integral))


def _overdamped(zeta: float, omega2: float, kappa: float, t: FloatArray, over: BoolArray, entries: _Entries) -> None:
    r"""Two decaying exponentials where :math:`\kappa t \ge 1` (no overflow, no cancellation), into ``entries``."""
    p11, p12, p22, integral = entries
    fast = zeta + kappa
    slow = omega2 / fast  # = zeta - kappa without cancellation
    tt = t[over]
    e_slow, e_fast = np.exp(-slow * tt), np.exp(-fast * tt)
    width = fast - slow
    p11[over] = (fast * e_slow - slow * e_fast) / width
    p12[over] = (e_slow - e_fast) / width
    p22[over] = (fast * e_fast - slow * e_slow) / width
    integral[over] = (-np.expm1(-slow * tt) / slow + np.expm1(-fast * tt) / fast) / width


def _underdamped(zeta: float, omega2: float, beta: float, t: FloatArray, under: BoolArray, entries: _Entries) -> None:
    r"""Sines and cosines where :math:`i\kappa t \ge 1`, into ``entries``."""
    p11, p12, p22, integral = entries
    tt = t[under]
    decay = np.exp(-zeta * tt)
    cosine, sine = np.cos(beta * tt), np.sin(beta * tt) / beta
    p11[under] = decay * (cosine + zeta * sine)
    p12[under] = decay * sine
    p22[under] = decay * (cosine - zeta * sine)
    integral[under] = (1.0 - p11[under]) / omega2


def _near_critical(zeta: float, omega2: float, t: FloatArray, z: FloatArray, near: BoolArray, entries: _Entries) -> None:
    r"""The power series in :math:`z = \kappa^2 t^2` in between (near-critical and short times), into ``entries``."""
    p11, p12, p22, integral = entries
    tt = t[near]
    zz = z[near]
    # C = sum z^n / (2n)!, S / t = sum z^n / (2n+1)!, by Horner from the highest term.
    cosh_series = np.ones_like(zz)
    sinh_series = np.ones_like(zz)
    for n in range(_SERIES_TERMS, 0, -1):
        cosh_series = 1.0 + zz * cosh_series / ((2 * n) * (2 * n - 1))
        sinh_series = 1.0 + zz * sinh_series / ((2 * n + 1) * (2 * n))
    decay = np.exp(-zeta * tt)
    s_term = decay * tt * sinh_series
    c_term = decay * cosh_series
    p11[near] = c_term + zeta * s_term
    p12[near] = s_term
    p22[near] = c_term - zeta * s_term
    integral[near] = (1.0 - p11[near]) / omega2


def _impulse_integral_taylor(t: FloatArray, zeta: float, omega2: float) -> FloatArray:
    r"""Taylor series of :math:`\int_0^t h` with :math:`h'' + 2\zeta h' + \omega^2 h = 0`, :math:`h(0)=0`, :math:`h'(0)=1`.

    Used only where :math:`\omega t` is small. The coefficients :math:`c_n` of
    :math:`h(s) = \sum c_n s^n` follow :math:`c_{n+2} = -(2\zeta(n+1)c_{n+1} + \omega^2 c_n)/((n+2)(n+1))`;
    the terms are scaled by powers of ``t`` as they are generated, so nothing overflows.
    """
    # a_n = c_n t^n; then int_0^t h = sum a_n t / (n + 1).
    previous = np.zeros_like(t)  # a_0
    current = t.copy()  # a_1
    total = current * t / 2.0
    for n in range(0, _TAYLOR_TERMS):
        following = -(2.0 * zeta * (n + 1) * current * t + omega2 * previous * t * t) / ((n + 2) * (n + 1))
        total += following * t / (n + 3)
        previous, current = current, following
    return total
