r"""Table 1 of seed 001: the closed forms of :math:`I`, :math:`C`, :math:`\Delta` and :math:`\Theta` for power springs.

For :math:`\tau = c\phi^n` the normalised functions do not depend on the amplitude. Linear:
:math:`sI = \bar x`, :math:`C = -s/\bar x`, :math:`\Delta = 0`, :math:`\Theta = \arcsin\bar x`; cubic:
:math:`sI = (\bar x + sF)/2`, :math:`C = F/2 - s/(2\bar x^3)` (not Table 1's :math:`(F - s)/(2\bar x^3)`),
:math:`\Delta = K(-1)`, :math:`\Theta = F(\bar x; j)`; any odd :math:`n` by Gauss hypergeometric functions
(the derivation and the remarks on Table 1 are in :mod:`optimal.vsa.costate`).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from scipy import special

from optimal.vsa.kernel import ArcKernel, _as_array, _unit_interval

FloatArray = npt.NDArray[np.float64]

__all__ = ["CubicKernel", "LinearKernel", "PowerKernel", "power_turning_jump"]


def _one_minus_power(x: npt.ArrayLike, power: int) -> FloatArray:
    r""":math:`1 - |x|^{power}` without cancellation near :math:`|x| = 1`."""
    magnitude = _unit_interval(x)
    with np.errstate(divide="ignore"):
        return -np.expm1(power * np.log(magnitude))


def power_turning_jump(exponent: int) -> float:
    r""":math:`\Delta` of eq. (29) for :math:`\tau = c\phi^n` in closed form.

    With :math:`\beta = 1/(n+1)`, integrating :math:`dC/d\bar x = 2n/((n+1)\bar x^{n+1}s)` from
    the origin (where :math:`C \approx \bar x - 2/((n+1)\bar x^n)`) to 1 and continuing the Beta
    integral analytically gives

    .. math::

        \frac{\Delta}{2} = \frac{2n}{(n+1)^2}\Bigl(B(\beta - 1, \tfrac12) + \frac{1}{1-\beta}\Bigr) - \frac{2}{n+1}.

    ``n = 1``: 0; ``n = 3``: :math:`K(-1) = F(1; j)`; ``n = 5``:
    :math:`\sqrt3\pi^2 2^{8/3}/(27\Gamma(2/3)^3)`, the entries of Table 1.
    """
    n = int(exponent)
    beta = 1.0 / (n + 1)
    beta_function = special.gamma(beta - 1.0) * special.gamma(0.5) / special.gamma(beta - 0.5)
    half = 2.0 * n / (n + 1) ** 2 * (beta_function + 1.0 / (1.0 - beta)) - 2.0 / (n + 1)
    return 0.0 if n == 1 else float(2.0 * half)


class PowerKernel(ArcKernel):
    r"""Closed forms for :math:`\tau = c\phi^n` (any odd ``n``) with the hypergeometric function.

    :math:`p = |\bar x|^{n+1}` does not depend on :math:`c` or the amplitude. With
    :math:`\beta = 1/(n+1)` and :math:`z = \bar x^{n+1}` (Euler's transformation of
    :math:`\bar x\,{}_2F_1(\tfrac32, \beta; 1+\beta; z)`, the series of :math:`I`):

    .. math::

        sI = \bar x\,{}_2F_1(\beta - \tfrac12, 1; 1+\beta; z), \qquad
        \Theta = \bar x\,{}_2F_1(\tfrac12, \beta; 1+\beta; z),

    which for ``n = 5`` is Table 1's :math:`\bar x\tilde F(1, -\tfrac13; \tfrac76; \bar x^6)`.
    """

    amplitude_free = True

    def __init__(self, exponent: int) -> None:
        r"""Kernel of the profile :math:`c\phi^n` (``exponent`` odd, positive)."""
        if exponent < 1 or exponent % 2 == 0:
            raise ValueError(f"exponent must be an odd positive integer, got {exponent!r}")
        self.exponent = int(exponent)
        self.beta = 1.0 / (self.exponent + 1)
        self._delta = power_turning_jump(self.exponent)
        self._quarter = float(special.beta(self.beta, 0.5) / (self.exponent + 1))

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.exponent})"

    def kinetic_fraction(self, x, amplitude=1.0):  # type: ignore[no-untyped-def]
        """:math:`1 - |x|^{n+1}`."""
        x, _ = np.broadcast_arrays(_as_array(x), _as_array(amplitude))
        return _one_minus_power(x, self.exponent + 1)

    def slope(self, x, amplitude=1.0):  # type: ignore[no-untyped-def]
        """:math:`(n+1)x^n`."""
        x, _ = np.broadcast_arrays(_as_array(x), _as_array(amplitude))
        return (self.exponent + 1) * x**self.exponent

    def scaled_integral(self, x, amplitude=1.0):  # type: ignore[no-untyped-def]
        r""":math:`x\,{}_2F_1(\beta - 1/2, 1; 1 + \beta; x^{n+1})`."""
        x, _ = np.broadcast_arrays(_as_array(x), _as_array(amplitude))
        z = _unit_interval(x) ** (self.exponent + 1)
        return x * special.hyp2f1(self.beta - 0.5, 1.0, 1.0 + self.beta, z)

    def rate_function(self, x, amplitude=1.0):  # type: ignore[no-untyped-def]
        """Eq. (28) near the origin, the integral of :math:`dC/dx` from the turning point near it."""
        x, _ = np.broadcast_arrays(_as_array(x), _as_array(amplitude))
        n = self.exponent
        magnitude = _unit_interval(x)
        fraction = self.kinetic_fraction(magnitude)
        speed = np.sqrt(fraction)
        with np.errstate(divide="ignore", invalid="ignore"):
            near_origin = (self.scaled_integral(magnitude) - 2.0 / ((n + 1) * magnitude**n)) / speed
            near_turning = 0.5 * self._delta - 4.0 * n / (n + 1) ** 2 * speed * special.hyp2f1(
                2.0 - self.beta, 0.5, 1.5, np.minimum(fraction, 0.5)
            )
        values = np.where(fraction > 0.5, near_origin, near_turning)
        return np.sign(x) * np.where(magnitude == 0.0, -np.inf, values)

    def turning_jump(self, amplitude=1.0):  # type: ignore[no-untyped-def]
        """:func:`power_turning_jump`."""
        return np.full_like(_as_array(amplitude), self._delta)

    def phase(self, x, amplitude=1.0):  # type: ignore[no-untyped-def]
        r""":math:`x\,{}_2F_1(1/2, \beta; 1 + \beta; x^{n+1})`."""
        x, _ = np.broadcast_arrays(_as_array(x), _as_array(amplitude))
        z = _unit_interval(x) ** (self.exponent + 1)
        return np.where(np.abs(x) >= 1.0, np.sign(x) * self._quarter, x * special.hyp2f1(0.5, self.beta, 1.0 + self.beta, z))

    def quarter(self, amplitude=1.0):  # type: ignore[no-untyped-def]
        r""":math:`B(\beta, 1/2)/(n+1)`."""
        return np.full_like(_as_array(amplitude), self._quarter)

    # ---- near the turning point, in terms of s (z = x^(n+1) = 1 - s^2): no cancellation
    _NEAR = math.sqrt(0.5)
    """Below this normalised speed the forms in s are used."""

    def _position(self, speed: FloatArray) -> FloatArray:
        r""":math:`|\bar x| = (1 - s^2)^\beta`."""
        with np.errstate(divide="ignore"):
            return np.exp(self.beta * np.log1p(-np.minimum(speed * speed, 1.0)))

    def _complement(self, speed: FloatArray) -> FloatArray:
        r""":math:`\Theta(1) - \Theta(|\bar x|) = 2\beta s\,{}_2F_1(1-\beta, \tfrac12; \tfrac32; s^2)`."""
        return 2.0 * self.beta * speed * special.hyp2f1(1.0 - self.beta, 0.5, 1.5, speed * speed)

    def _rate_near(self, speed: FloatArray) -> FloatArray:
        r""":math:`C(|\bar x|) = \Delta/2 - \tfrac{4n}{(n+1)^2}s\,{}_2F_1(2-\beta, \tfrac12; \tfrac32; s^2)`."""
        n = self.exponent
        return 0.5 * self._delta - 4.0 * n / (n + 1) ** 2 * speed * special.hyp2f1(2.0 - self.beta, 0.5, 1.5, speed * speed)

    def _integral_near(self, speed: FloatArray) -> FloatArray:
        r""":math:`I(|\bar x|) = C + 2/(p's)`."""
        slope = (self.exponent + 1) * self._position(speed) ** self.exponent
        with np.errstate(divide="ignore", invalid="ignore"):
            return self._rate_near(speed) + 2.0 / (slope * speed)

    def _near_or_far(self, x, speed, amplitude, near_value, far_value, near_fill, far_fill):  # type: ignore[no-untyped-def]
        """``sign(x) * near_value(s)`` where the speed ``s`` is below the switch-over, ``far_value(x)`` elsewhere.

        Each branch is evaluated on harmless fill values where it is not used, so neither warns.
        """
        x, speed, _ = np.broadcast_arrays(_as_array(x), _as_array(speed), _as_array(amplitude))
        near = speed < self._NEAR
        far = far_value(np.where(near, far_fill, x))
        return np.where(near, np.sign(x) * near_value(np.where(near, speed, near_fill)), far)

    def phase_at(self, x, speed, amplitude=1.0):  # type: ignore[no-untyped-def]
        r""":math:`\Theta`, near the turning points as the quarter period minus the complement in :math:`s`."""
        return self._near_or_far(x, speed, amplitude, lambda s: self._quarter - self._complement(s), self.phase, 0.0, 0.0)

    def integral_at(self, x, speed, amplitude=1.0):  # type: ignore[no-untyped-def]
        r""":math:`I`, near the turning points from :math:`s`."""
        return self._near_or_far(x, speed, amplitude, self._integral_near, self.integral, 1.0, 0.0)

    def rate_at(self, x, speed, amplitude=1.0):  # type: ignore[no-untyped-def]
        r""":math:`C`, near the turning points from :math:`s`."""
        return self._near_or_far(x, speed, amplitude, self._rate_near, self.rate_function, 0.0, 0.5)

    def _near_start(self, magnitude: FloatArray) -> FloatArray:
        r"""Start of Newton's method in s for :math:`|y| \ge I(s = 1/\sqrt2)`: a table of :math:`s|y|` in :math:`1/|y|`."""
        table = getattr(self, "_near_table", None)
        if table is None:
            speeds = np.linspace(1e-6, self._NEAR, 1025)
            values = self._integral_near(speeds)  # decreasing in s
            table = (1.0 / values[::-1], (speeds * values)[::-1])
            self._near_table = table
        inverse, product = table
        w = 1.0 / magnitude
        guess = w * np.interp(w, inverse, product, left=2.0 / (self.exponent + 1))
        return np.clip(guess, 1e-300, self._NEAR)

    def integral_inverse_at(self, y, amplitude=1.0):  # type: ignore[no-untyped-def]
        r""":math:`(\bar x^*, s)` with :math:`I(\bar x^*) = y`; near the turning points by Newton's method in :math:`s`.

        Near means :math:`|y| \ge I(s = 1/\sqrt2)`. With :math:`dI/ds = -2/(p's^2)`, from a tabulated
        start (:math:`s \approx 2/((n+1)|y|)` asymptotically), safeguarded by bisection on :math:`(0, 1/\sqrt2]`.
        """
        y, _ = np.broadcast_arrays(_as_array(y), _as_array(amplitude))
        shape = y.shape
        y = y.reshape(-1)
        magnitude = np.abs(y)
        split = getattr(self, "_split", None)
        if split is None:
            split = self._split = float(self._integral_near(np.array(self._NEAR)))
        near = (magnitude >= split) & np.isfinite(magnitude)
        x = np.empty_like(y)
        speed = np.empty_like(y)
        far = ~near
        if np.any(far):
            x[far] = np.asarray(self.integral_inverse(y[far]), dtype=np.float64).reshape(-1)
            speed[far] = np.sqrt(self.kinetic_fraction(x[far]))
        if np.any(near):
            target = magnitude[near]
            low = np.zeros_like(target)
            high = np.full_like(target, self._NEAR)
            s = self._near_start(target)
            for _ in range(60):
                value = self._integral_near(s) - target  # I decreases with s
                low = np.where(value > 0.0, s, low)
                high = np.where(value < 0.0, s, high)
                slope = (self.exponent + 1) * self._position(s) ** self.exponent
                candidate = s + value * slope * s * s / 2.0
                outside = (candidate <= low) | (candidate >= high)
                candidate = np.where(outside, 0.5 * (low + high), candidate)
                converged = (np.abs(candidate - s) <= 4e-16 * s) | (value == 0.0)
                s = candidate
                if np.all(converged):
                    break
            speed[near] = s
            x[near] = np.sign(y[near]) * self._position(s)
        infinite = np.isinf(magnitude)
        x = np.where(infinite, np.sign(y), x)
        speed = np.where(infinite, 0.0, speed)
        return x.reshape(shape), speed.reshape(shape)

    def rate_inverse_at(self, y, side, amplitude=1.0):  # type: ignore[no-untyped-def]
        r""":math:`(\bar x, s)` with :math:`C(\bar x) = y` on the side ``side`` (NaN where none exists).

        On :math:`(0, 1]` (the negative side mirrors it) :math:`C` increases to :math:`\Delta/2`. Beyond
        :math:`s = 1/\sqrt2` (:math:`y \ge C(s = 1/\sqrt2)`): bisection in :math:`s`, where
        :math:`C = \Delta/2 - c\,s + \dots`; before it, Newton's method in :math:`\bar x` with
        :math:`dC/d\bar x = 2n/((n+1)\bar x^{n+1}s)`, from the asymptote
        :math:`\bar x \approx (2/((n+1)|y|))^{1/n}` of :math:`C \approx -2/p'`, safeguarded by bisection.
        """
        y, side, _ = np.broadcast_arrays(_as_array(y), _as_array(side), _as_array(amplitude))
        shape = y.shape
        y, side = y.reshape(-1), side.reshape(-1)
        mirrored = np.where(side < 0.0, -y, y)
        n = self.exponent
        split = getattr(self, "_rate_split", None)
        if split is None:
            split = self._rate_split = float(self._rate_near(np.array(self._NEAR)))
        exists = mirrored < 0.5 * self._delta
        near = exists & (mirrored >= split)
        far = exists & ~near
        x = np.full_like(mirrored, np.nan)
        speed = np.full_like(mirrored, np.nan)
        if np.any(far):
            target = mirrored[far]
            edge = float(self._position(np.array(self._NEAR)))
            low, high = np.zeros_like(target), np.full_like(target, edge)
            with np.errstate(divide="ignore", over="ignore"):
                guess = (2.0 / ((n + 1) * np.maximum(-target, 1e-300))) ** (1.0 / n)
            value = np.clip(guess, 1e-300, edge)
            for _ in range(80):
                rate = self.rate_function(value)
                residual = rate - target
                low = np.where(residual < 0.0, value, low)
                high = np.where(residual > 0.0, value, high)
                slope = 2.0 * n / ((n + 1) * value ** (n + 1) * np.sqrt(self.kinetic_fraction(value)))
                with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                    candidate = value - residual / slope
                outside = ~np.isfinite(candidate) | (candidate <= low) | (candidate >= high)
                candidate = np.where(outside, 0.5 * (low + high), candidate)
                converged = (np.abs(candidate - value) <= 2e-16 * value) | (residual == 0.0)
                value = candidate
                if np.all(converged):
                    break
            x[far] = value
            speed[far] = np.sqrt(self.kinetic_fraction(value))
        if np.any(near):
            target = mirrored[near]
            low = np.zeros_like(target)
            high = np.full_like(target, self._NEAR)
            for _ in range(64):  # C(s) decreases from Delta/2 at s = 0
                middle = 0.5 * (low + high)
                above = self._rate_near(middle) > target
                low = np.where(above, middle, low)
                high = np.where(above, high, middle)
            s = 0.5 * (low + high)
            speed[near] = s
            x[near] = self._position(s)
        x = np.where(side < 0.0, -x, x)
        return x.reshape(shape), speed.reshape(shape)


class LinearKernel(PowerKernel):
    r"""Table 1, linear column: :math:`I = \bar x/\sqrt{1-\bar x^2}`, :math:`C = -s/\bar x`, :math:`\Delta = 0`.

    And :math:`\Theta = \arcsin\bar x`: the time of eq. (18) is the phase of the harmonic oscillator.
    """

    def __init__(self) -> None:
        r"""The linear profile :math:`k\phi`."""
        super().__init__(1)

    def kinetic_fraction(self, x, amplitude=1.0):  # type: ignore[no-untyped-def]
        """:math:`(1 - x)(1 + x)`."""
        x, _ = np.broadcast_arrays(_as_array(x), _as_array(amplitude))
        magnitude = _unit_interval(x)
        return (1.0 - magnitude) * (1.0 + magnitude)

    def scaled_integral(self, x, amplitude=1.0):  # type: ignore[no-untyped-def]
        """:math:`x`."""
        x, _ = np.broadcast_arrays(_as_array(x), _as_array(amplitude))
        return np.clip(x, -1.0, 1.0)

    def rate_function(self, x, amplitude=1.0):  # type: ignore[no-untyped-def]
        r""":math:`-\sqrt{1-x^2}/x`."""
        x, _ = np.broadcast_arrays(_as_array(x), _as_array(amplitude))
        with np.errstate(divide="ignore"):
            return np.where(x == 0.0, -np.inf, -np.sqrt(self.kinetic_fraction(x)) / np.where(x == 0.0, 1.0, x))

    def phase(self, x, amplitude=1.0):  # type: ignore[no-untyped-def]
        r""":math:`\arcsin x`."""
        x, _ = np.broadcast_arrays(_as_array(x), _as_array(amplitude))
        return np.arcsin(np.clip(x, -1.0, 1.0))

    def integral_inverse(self, y, amplitude=1.0):  # type: ignore[no-untyped-def]
        r""":math:`y/\sqrt{1+y^2}` (:math:`G` is the identity)."""
        y, _ = np.broadcast_arrays(_as_array(y), _as_array(amplitude))
        with np.errstate(invalid="ignore", over="ignore"):
            values = y / np.sqrt(1.0 + y * y)
        return np.where(np.abs(y) > 1e150, np.sign(y), values)

    def integral_inverse_at(self, y, amplitude=1.0):  # type: ignore[no-untyped-def]
        r""":math:`(y, 1)/\sqrt{1+y^2}`."""
        y, _ = np.broadcast_arrays(_as_array(y), _as_array(amplitude))
        magnitude = np.abs(y)
        huge = magnitude > 1e150
        safe = np.where(huge, 1.0, y)
        norm = np.sqrt(1.0 + safe * safe)
        x = np.where(huge, np.sign(y), safe / norm)
        with np.errstate(divide="ignore"):
            speed = np.where(huge, 1.0 / magnitude, 1.0 / norm)
        return x, speed

    def rate_inverse_at(self, y, side, amplitude=1.0):  # type: ignore[no-untyped-def]
        r""":math:`(\pm1, |y|)/\sqrt{1+y^2}` where the sign of ``side`` allows it."""
        y, side, _ = np.broadcast_arrays(_as_array(y), _as_array(side), _as_array(amplitude))
        exists = np.where(side < 0.0, y > 0.0, y < 0.0)
        norm = np.sqrt(1.0 + y * y)
        return np.where(exists, np.sign(side) / norm, np.nan), np.where(exists, np.abs(y) / norm, np.nan)

    def rate_function_inverse(self, y, side, amplitude=1.0):  # type: ignore[no-untyped-def]
        r""":math:`\pm 1/\sqrt{1+y^2}` where the sign of ``side`` allows it."""
        y, side, _ = np.broadcast_arrays(_as_array(y), _as_array(side), _as_array(amplitude))
        exists = np.where(side < 0.0, y > 0.0, y < 0.0)
        return np.where(exists, np.sign(side) / np.sqrt(1.0 + y * y), np.nan)


class CubicKernel(PowerKernel):
    r"""Table 1, cubic column, with :math:`F(\bar x; j)` = ``ellipkinc(arcsin(x), -1)``.

    :math:`sI = (\bar x + sF)/2` (Table 1's :math:`I` and :math:`\lambda_2`),
    :math:`\Theta = F(\bar x; j)`, :math:`\Delta = F(1; j) = K(-1)`, and
    :math:`C = F/2 - s/(2\bar x^3)`, derived from (28):
    :math:`I - 2/(p's) = \tfrac12(\bar x/s + F) - 1/(2\bar x^3 s) = \tfrac12(F - s/\bar x^3)`
    since :math:`\bar x/s - 1/(\bar x^3 s) = -s/\bar x^3`. Table 1 prints
    :math:`(F - s)/(2\bar x^3)`, which has the same limit at 1 but not the same values inside.
    """

    def __init__(self) -> None:
        r"""The pure cubic profile :math:`c\phi^3`."""
        super().__init__(3)

    @staticmethod
    def elliptic(x: npt.ArrayLike) -> FloatArray:
        r""":math:`F(x; j) = \int_0^x d\xi/\sqrt{1-\xi^4}` = ``ellipkinc(arcsin(x), -1)``."""
        return special.ellipkinc(np.arcsin(np.clip(_as_array(x), -1.0, 1.0)), -1.0)

    def kinetic_fraction(self, x, amplitude=1.0):  # type: ignore[no-untyped-def]
        """:math:`(1 - x^2)(1 + x^2)`."""
        x, _ = np.broadcast_arrays(_as_array(x), _as_array(amplitude))
        magnitude = _unit_interval(x)
        return (1.0 - magnitude) * (1.0 + magnitude) * (1.0 + magnitude * magnitude)

    def scaled_integral(self, x, amplitude=1.0):  # type: ignore[no-untyped-def]
        """:math:`(x + sF(x))/2`."""
        x, _ = np.broadcast_arrays(_as_array(x), _as_array(amplitude))
        x = np.clip(x, -1.0, 1.0)
        return 0.5 * (x + np.sqrt(self.kinetic_fraction(x)) * self.elliptic(x))

    def rate_function(self, x, amplitude=1.0):  # type: ignore[no-untyped-def]
        """:math:`F(x)/2 - s/(2x^3)`, from eq. (28) (Table 1's entry is wrong inside (0, 1))."""
        x, _ = np.broadcast_arrays(_as_array(x), _as_array(amplitude))
        x = np.clip(x, -1.0, 1.0)
        safe = np.where(x == 0.0, 1.0, x)
        with np.errstate(divide="ignore", over="ignore"):  # C -> -inf at 0+ (x^3 may underflow first)
            values = 0.5 * self.elliptic(x) - np.sqrt(self.kinetic_fraction(x)) / (2.0 * safe**3)
        return np.where(x == 0.0, -np.inf, values)

    def phase(self, x, amplitude=1.0):  # type: ignore[no-untyped-def]
        """:math:`F(x; j)`."""
        x, _ = np.broadcast_arrays(_as_array(x), _as_array(amplitude))
        return self.elliptic(x)
