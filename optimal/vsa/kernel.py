r"""The interface of the costate functions of one spring profile along an arc: :class:`ArcKernel`.

The functions (:math:`I`, :math:`C`, :math:`\Delta`, the phase :math:`\Theta` of eq. (18) and their inverses)
are defined and derived in :mod:`optimal.vsa.costate`; the closed forms of Table 1 of seed 001 are in
:mod:`optimal.vsa.closed_forms`, the quadrature for any other profile in :mod:`optimal.vsa.quadrature`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

__all__ = ["ArcKernel"]


def _as_array(x: npt.ArrayLike) -> FloatArray:
    return np.asarray(x, dtype=np.float64)


def _unit_interval(x: npt.ArrayLike) -> FloatArray:
    return np.clip(np.abs(_as_array(x)), 0.0, 1.0)


class ArcKernel(ABC):
    r"""The normalised functions of one spring profile along a constant-``u`` arc (Sect. 4.1-4.2).

    Every method takes the normalised deflection :math:`\bar x \in [-1, 1]` and the amplitude
    :math:`\phi_{max}` of the arc (ignored by the power profiles, whose functions do not depend on
    it) and broadcasts them.
    """

    amplitude_free: bool = False
    """True when the functions do not depend on the amplitude (power profiles)."""

    @abstractmethod
    def kinetic_fraction(self, x: npt.ArrayLike, amplitude: npt.ArrayLike = 1.0) -> FloatArray:
        r""":math:`s^2 = 1 - p(\bar x)`, the share of the energy that is kinetic (accurate near :math:`\pm1`)."""

    @abstractmethod
    def slope(self, x: npt.ArrayLike, amplitude: npt.ArrayLike = 1.0) -> FloatArray:
        r""":math:`p'(\bar x) = \phi_{max}\tau(\phi_{max}\bar x)/E` (odd, zero at 0)."""

    @abstractmethod
    def scaled_integral(self, x: npt.ArrayLike, amplitude: npt.ArrayLike = 1.0) -> FloatArray:
        r""":math:`s(\bar x) I(\bar x)`, finite on :math:`[-1, 1]` (:math:`2/p'(\pm1)` at the turning points)."""

    @abstractmethod
    def rate_function(self, x: npt.ArrayLike, amplitude: npt.ArrayLike = 1.0) -> FloatArray:
        r""":math:`C(\bar x)` of eq. (28); :math:`\mp\infty` at :math:`0^\pm`, :math:`\pm\Delta/2` at :math:`\pm1`."""

    @abstractmethod
    def turning_jump(self, amplitude: npt.ArrayLike = 1.0) -> FloatArray:
        r""":math:`\Delta = 2\lim_{\bar x\to1^-}C(\bar x)` of eq. (29)."""

    @abstractmethod
    def phase(self, x: npt.ArrayLike, amplitude: npt.ArrayLike = 1.0) -> FloatArray:
        r""":math:`\Theta(\bar x) = \int_0^{\bar x} d\xi/s`: eq. (18) in units of :math:`\phi_{max}/\dot\phi_{max}`."""

    def quarter(self, amplitude: npt.ArrayLike = 1.0) -> FloatArray:
        r""":math:`\Theta(1)`: a quarter period in units of :math:`\phi_{max}/\dot\phi_{max}`."""
        return self.phase(np.ones_like(_as_array(amplitude)), amplitude)

    # ------------------------------------------------------------------ derived quantities
    def speed_fraction(self, x: npt.ArrayLike, amplitude: npt.ArrayLike = 1.0) -> FloatArray:
        r""":math:`s(\bar x) = |\dot\phi/\dot\phi_{max}|`."""
        return np.sqrt(self.kinetic_fraction(x, amplitude))

    def integral(self, x: npt.ArrayLike, amplitude: npt.ArrayLike = 1.0) -> FloatArray:
        r""":math:`I(\bar x)` of eq. (26) (:math:`\pm\infty` at :math:`\pm1`)."""
        x = _as_array(x)
        with np.errstate(divide="ignore", invalid="ignore"):
            values = self.scaled_integral(x, amplitude) / self.speed_fraction(x, amplitude)
        return np.where(np.abs(x) >= 1.0, np.copysign(np.inf, x), values)

    def compressed_integral(self, x: npt.ArrayLike, amplitude: npt.ArrayLike = 1.0) -> FloatArray:
        r""":math:`G = I/\sqrt{1+I^2}`, a smooth increasing map of :math:`[-1, 1]` onto itself (used to invert :math:`I`)."""
        scaled = self.scaled_integral(x, amplitude)
        return scaled / np.sqrt(self.kinetic_fraction(x, amplitude) + scaled * scaled)

    def integral_inverse(self, y: npt.ArrayLike, amplitude: npt.ArrayLike = 1.0) -> FloatArray:
        r"""The :math:`\bar x^*` with :math:`I(\bar x^*) = y` (eq. (30), :math:`y = -r`), :math:`\pm1` at :math:`\pm\infty`.

        Newton's method on :math:`G(\bar x) = G(I^{-1}(y))` (with
        :math:`G' = (s^2 + (sI)^2)^{-3/2}`), safeguarded by bisection; :math:`G` is the identity for
        the linear profile.
        """
        y = _as_array(y)
        amplitude = _as_array(amplitude)
        y, amplitude = np.broadcast_arrays(y, amplitude)
        with np.errstate(invalid="ignore", over="ignore"):
            target = np.where(np.isinf(y), np.sign(y), y / np.sqrt(1.0 + y * y))
            target = np.where(np.abs(y) > 1e150, np.sign(y), target)
        x = self._inverse_guess(target)
        low, high = -np.ones_like(x), np.ones_like(x)
        done = np.abs(target) >= 1.0
        for _ in range(60):
            scaled = self.scaled_integral(x, amplitude)
            fraction = self.kinetic_fraction(x, amplitude)
            norm = fraction + scaled * scaled
            residual = scaled / np.sqrt(norm) - target
            low = np.where(residual < 0.0, x, low)
            high = np.where(residual > 0.0, x, high)
            candidate = x - residual * norm**1.5
            outside = (candidate < low) | (candidate > high)
            candidate = np.where(outside, 0.5 * (low + high), candidate)
            done = done | (np.abs(residual) <= 1e-15) | (np.abs(candidate - x) <= 1e-15)
            x = np.where(done, x, candidate)
            if np.all(done):
                break
        return np.where(np.abs(target) >= 1.0, target, x)

    # ------------------------------------------------------------------ (x, s) pairs: precise near the turning points
    # Near a turning point a position is poorly given by x alone (1 - x is known to one ulp while Theta, I and C
    # vary like sqrt(1 - x)); the extremal walk therefore carries the normalised speed s = |phi_dot|/phi_dot_max
    # as well. These defaults use x only; the power profiles override them with forms in s.
    def phase_at(self, x: npt.ArrayLike, speed: npt.ArrayLike, amplitude: npt.ArrayLike = 1.0) -> FloatArray:
        r""":math:`\Theta(\bar x)` given :math:`\bar x` and :math:`s(\bar x)`."""
        return self.phase(x, amplitude)

    def integral_at(self, x: npt.ArrayLike, speed: npt.ArrayLike, amplitude: npt.ArrayLike = 1.0) -> FloatArray:
        r""":math:`I(\bar x)` given :math:`\bar x` and :math:`s(\bar x)`."""
        return self.integral(x, amplitude)

    def rate_at(self, x: npt.ArrayLike, speed: npt.ArrayLike, amplitude: npt.ArrayLike = 1.0) -> FloatArray:
        r""":math:`C(\bar x)` given :math:`\bar x` and :math:`s(\bar x)`."""
        return self.rate_function(x, amplitude)

    def integral_inverse_at(self, y: npt.ArrayLike, amplitude: npt.ArrayLike = 1.0) -> tuple[FloatArray, FloatArray]:
        r""":math:`(\bar x^*, s(\bar x^*))` with :math:`I(\bar x^*) = y`."""
        x = self.integral_inverse(y, amplitude)
        return x, self.speed_fraction(x, amplitude)

    def rate_inverse_at(
        self, y: npt.ArrayLike, side: npt.ArrayLike, amplitude: npt.ArrayLike = 1.0
    ) -> tuple[FloatArray, FloatArray]:
        r""":math:`(\bar x, s(\bar x))` of sign ``side`` with :math:`C(\bar x) = y` (NaN where none exists)."""
        x = self.rate_function_inverse(y, side, amplitude)
        return x, self.speed_fraction(np.nan_to_num(x), amplitude)

    def _inverse_guess(self, target: FloatArray) -> FloatArray:
        """Start of Newton's method for :meth:`integral_inverse`: interpolated from a table of :math:`G` if it is universal."""
        if not self.amplitude_free:
            return target.copy()
        table = getattr(self, "_compressed_table", None)
        if table is None:
            grid = np.sin(np.linspace(0.0, 0.5 * math.pi, 1025))  # dense near the turning point, where G is steep
            table = (np.asarray(self.compressed_integral(grid)), grid)
            self._compressed_table = table
        values, grid = table
        return np.sign(target) * np.interp(np.abs(target), values, grid)

    def rate_function_inverse(self, y: npt.ArrayLike, side: npt.ArrayLike, amplitude: npt.ArrayLike = 1.0) -> FloatArray:
        r"""The :math:`\bar x` of sign ``side`` with :math:`C(\bar x) = y` (NaN where none exists).

        :math:`C` increases on :math:`(0, 1]` from :math:`-\infty` to :math:`\Delta/2` and on
        :math:`[-1, 0)` from :math:`-\Delta/2` to :math:`+\infty`; it is odd, so the negative side is
        the mirror image. Bisection on :math:`\arcsin\bar x` (60 halvings: to machine precision).
        """
        y, side, amplitude = np.broadcast_arrays(_as_array(y), _as_array(side), _as_array(amplitude))
        mirrored = np.where(side < 0.0, -y, y)  # solve C(x) = mirrored on (0, 1], then mirror
        half = 0.5 * self.turning_jump(amplitude)
        exists = mirrored < half
        low = np.zeros_like(mirrored)
        high = np.full_like(mirrored, 0.5 * math.pi)
        for _ in range(60):
            middle = 0.5 * (low + high)
            value = self.rate_function(np.sin(middle), amplitude)
            above = value > mirrored
            high = np.where(above, middle, high)
            low = np.where(above, low, middle)
        x = np.sin(0.5 * (low + high))
        return np.where(exists, np.where(side < 0.0, -x, x), np.nan)
