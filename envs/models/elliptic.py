r"""The Jacobi elliptic functions for the one parameter :math:`m = 1/2`, fast on floats and arrays.

The pure cubic spring of seed 001 makes the deflection a quartic oscillator,
:math:`\ddot\phi = -a\phi^3`, whose motion is :math:`\phi = A\,\mathrm{cn}(s_0 + A\sqrt a\,t \mid 1/2)`
(:func:`envs.models.vsa_steps.quartic_step`): the elliptic parameter never changes. The general routine
``scipy.special.ellipj`` (an AGM and a descending Landen recurrence with one ``arcsin`` per step) is
most of the cost of a step of the vector environment; for the single parameter 1/2 a reduction by the
quarter period and one short polynomial do the same job at a fraction of the cost, with the same
operations on Python floats and on arrays, so that the single and the vector environment stay equal
bit for bit.

Method
------
With :math:`K = K(1/2)` (the lemniscatic case, :math:`K = K'`), write :math:`u = x + qK` with
:math:`q` the nearest integer to :math:`u/K` and :math:`|x| \le K/2` (a two-part :math:`K` keeps the
reduction accurate: :math:`qK_{hi}` is exact for :math:`|u| < 2^{26} K`). On :math:`[-K/2, K/2]`,
:math:`\mathrm{sn}\,x = x(1 + x^2 P(x^2))` with :math:`P` of degree 11: the Chebyshev interpolant of
:math:`(\mathrm{sn}(\sqrt t)/\sqrt t - 1)/t` on :math:`t \in [0, K^2/4]` at 12 nodes, computed with
mpmath at 50 digits and rounded to doubles (truncation error below :math:`10^{-16}`; the nearest
singularity, the pole at :math:`iK'`, is two interval half-widths away). There
:math:`\mathrm{sn}^2 x \le 1/(1 + k') < 0.59`, so :math:`\mathrm{cn}\,x = \sqrt{1 - \mathrm{sn}^2 x}` and
:math:`\mathrm{dn}\,x = \sqrt{1 - m\,\mathrm{sn}^2 x}` lose nothing to cancellation. The quarter-period
shifts (DLMF 22.4.iii), with :math:`k' = \sqrt{1 - m} = 1/\sqrt 2`,

.. math::

    \mathrm{sn}(x + K) = \frac{\mathrm{cn}\,x}{\mathrm{dn}\,x},\quad
    \mathrm{cn}(x + K) = -\frac{k'\,\mathrm{sn}\,x}{\mathrm{dn}\,x},\quad
    \mathrm{dn}(x + K) = \frac{k'}{\mathrm{dn}\,x},

applied :math:`q \bmod 4` times, give the functions at :math:`u`. The error is a few units in the
last place of the reduced argument: below :math:`2\cdot 10^{-16}` for :math:`|u| \lesssim 10`, and
growing as :math:`|u|\,\varepsilon` beyond, as for any argument reduction.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

PARAMETER = 0.5
"""The elliptic parameter :math:`m = k^2` of every function here."""

QUARTER_PERIOD = 1.8540746773013719
r""":math:`K(1/2) = \Gamma(1/4)^2/(4\sqrt\pi)`, the quarter period of sn and cn (``scipy.special.ellipk(0.5)``)."""

# Two-part K: _K_HIGH has 26 significant bits, so q * _K_HIGH is exact for |q| < 2**27.
_K_HIGH = 1.8540746569633484
_K_LOW = 2.0338023529761974e-08
_INVERSE_K = 0.5393526011883794
MAX_ARGUMENT = 2.0**27 * _K_HIGH
"""Largest argument :func:`ellipj_half` reduces exactly (``q * _K_HIGH`` is exact for ``|q| < 2**27``): beyond it
the reduced argument leaves the first quarter and ``sqrt(1 - sn^2)`` has no real value."""
_REDUCED = 0.9  # below K/2 = 0.927 with a margin: |u| <= _REDUCED rounds u / K to q = 0 for sure
_COMPLEMENTARY_MODULUS = 0.7071067811865476  # k' = sqrt(1 - m)

# sn(x) = x + x t P(t), t = x^2, on |x| <= K/2; P's coefficients from the constant term up.
_SN_COEFFICIENTS = (
    -0.24999999999999958,
    0.06874999999985594,
    -0.02031249999197494,
    0.005891926907599796,
    -0.001713865190759164,
    0.0004986124663665251,
    -0.00014498896149036815,
    4.202827542990685e-05,
    -1.1951089999275171e-05,
    3.1419601246537078e-06,
    -6.557848172105708e-07,
    7.630744422343327e-08,
)
_HORNER = _SN_COEFFICIENTS[-2::-1]  # the coefficients Horner's rule adds, after the leading one
# The same numbers as 0-d arrays for the array path: NumPy takes them faster than Python floats.
_LEADING_0D = np.asarray(_SN_COEFFICIENTS[-1])
_HORNER_0D = tuple(np.asarray(value) for value in _HORNER)
_ONE_0D = np.asarray(1.0)
_PARAMETER_0D = np.asarray(PARAMETER)


def ellipj_half(u: Any) -> tuple[Any, Any, Any]:
    r"""The Jacobi functions :math:`(\mathrm{sn}, \mathrm{cn}, \mathrm{dn})(u \mid 1/2)` of a float or an array.

    The same values as ``scipy.special.ellipj(u, 0.5)[:3]`` to about :math:`10^{-16}(1 + |u|)`
    (see the module docstring for the method), at a fraction of its cost. A Python float gives three
    floats, computed with the same operations in the same order as an array, element by element, so
    the two agree bit for bit. A NaN or infinite argument gives NaN.

    Parameters
    ----------
    u : float or array_like
        The argument (any real; the accuracy degrades as :math:`|u|\varepsilon` for large ones).

    Returns
    -------
    sn, cn, dn : float or numpy.ndarray
        The three functions at ``u`` (floats for a float ``u``, arrays of ``u``'s shape otherwise).
    """
    if isinstance(u, float | int) and not isinstance(u, bool):
        return _ellipj_half_float(float(u))
    return _ellipj_half_array(np.asarray(u, dtype=np.float64))


def _ellipj_half_float(u: float) -> tuple[float, float, float]:
    if not math.isfinite(u):
        return math.nan, math.nan, math.nan
    q = float(round(u * _INVERSE_K))
    x = (u - q * _K_HIGH) - q * _K_LOW
    t = x * x
    p = _SN_COEFFICIENTS[-1]
    for coefficient in _HORNER:
        p = p * t + coefficient
    s = x + x * t * p
    s2 = s * s
    c = math.sqrt(1.0 - s2)
    d = math.sqrt(1.0 - PARAMETER * s2)
    quarter = int(q) & 3  # q mod 4, also for negative q (two's complement)
    if quarter == 0:
        return s, c, d
    if quarter == 1:
        return c / d, -(_COMPLEMENTARY_MODULUS * s / d), _COMPLEMENTARY_MODULUS / d
    if quarter == 2:
        return -s, -c, d
    return -(c / d), _COMPLEMENTARY_MODULUS * s / d, _COMPLEMENTARY_MODULUS / d


def _ellipj_half_array(u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if u.size and np.abs(u).max() <= _REDUCED:
        # Every argument is already reduced (q = 0, the usual case of a short time step): the general
        # path below would compute x = u and keep the first quarter, so this gives the same bits.
        return _first_quarter(u)
    finite = np.isfinite(u)
    if not finite.all():
        # NaN out, without the warnings of inf - inf and of casting NaN to an integer.
        values = _ellipj_half_array(np.where(finite, u, 0.0))
        return tuple(np.where(finite, v, np.nan) for v in values)  # type: ignore[return-value]
    q = np.rint(u * _INVERSE_K)
    x = u - q * _K_HIGH
    x -= q * _K_LOW
    s, c, d = _first_quarter(x)
    quarter = q.astype(np.int64)  # only its two lowest bits matter: q mod 4, for negative q too
    odd = (quarter & 1).astype(bool)
    sn = np.where(odd, c / d, s)
    cn = np.where(odd, _COMPLEMENTARY_MODULUS * s / d, c)
    dn = np.where(odd, _COMPLEMENTARY_MODULUS / d, d)
    # Multiplying by +-1 is exact: sn < 0 after shifts by 2K and 3K, cn after K and 2K.
    sn *= 1.0 - (quarter & 2)
    cn *= 1.0 - ((quarter + 1) & 2)
    return sn, cn, dn


def _first_quarter(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """sn, cn, dn of reduced arguments ``|x| <= K/2``: the polynomial and two square roots."""
    t = x * x
    p = _LEADING_0D * t
    p += _HORNER_0D[0]
    for coefficient in _HORNER_0D[1:]:
        p *= t
        p += coefficient
    s = x * t
    s *= p
    s += x
    s2 = s * s
    c = np.subtract(_ONE_0D, s2)
    np.sqrt(c, out=c)
    d = np.multiply(_PARAMETER_0D, s2)
    np.subtract(_ONE_0D, d, out=d)
    np.sqrt(d, out=d)
    return s, c, d
