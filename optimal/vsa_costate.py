r"""The costate of seed 001 along the deflection: :math:`I`, :math:`C`, :math:`\Delta` and the time of eq. (18).

Along an arc of constant control ``u`` the joint of seed 001 is conservative (eq. (14)-(15)): with
the energy :math:`E`, the amplitude :math:`\phi_{max}` of eq. (17) and the peak rate
:math:`\dot\phi_{max} = \sqrt{2E/M}`, everything is a function of the normalised deflection
:math:`\bar x = \phi/\phi_{max} \in [-1, 1]` (eq. (25)). Write

.. math::

    p(\bar x) = \frac{V(\phi_{max}\bar x)}{E}, \qquad
    s(\bar x) = \Bigl|\frac{\dot\phi}{\dot\phi_{max}}\Bigr| = \sqrt{1 - p(\bar x)}, \qquad
    p'(\bar x) = \frac{\phi_{max}\,\tau(\phi_{max}\bar x)}{E},

(:math:`V` the potential of the profile of the arc). Then, on each half-swing between two turning
points (eq. (26) and (28), re-derived below),

.. math::

    \lambda_2 = s\,(\lambda_{20} + \lambda'_{20} I(\bar x)), \qquad
    \frac{\phi_{max}}{\dot\phi_{max}}\dot\lambda_2 = -\mathrm{sgn}(\dot\phi)\,\frac{p'(\bar x)}{2}
    \bigl(\lambda_{20} + \lambda'_{20} C(\bar x)\bigr),

    I(\bar x) = \int_0^{\bar x} s^{-3}\,d\xi, \qquad C(\bar x) = I(\bar x) - \frac{2}{p'(\bar x)\,s(\bar x)},
    \qquad \Delta = 2\lim_{\bar x\to 1^-} C(\bar x),

and the time along the arc is eq. (18), :math:`t = (\phi_{max}/\dot\phi_{max})\,\Theta(\bar x)` with
:math:`\Theta(\bar x) = \int_0^{\bar x} s^{-1}\,d\xi`.

Derivation (the extracted text is garbled in places, so it is redone here). :math:`\lambda_2` obeys
the variational equation (10) of the motion; its solutions along a constant-``u`` arc are spanned by
:math:`\dot\phi` and :math:`\dot\phi\int d\phi/\dot\phi^3`, i.e. by :math:`s` and :math:`sI`: this is
(26). Differentiating (26) with :math:`ds/d\bar x = -p'/(2s)` and
:math:`d\bar x/dt = \mathrm{sgn}(\dot\phi)\,\dot\phi_{max}s/\phi_{max}` gives the second line, which
is (28) since :math:`2E = M\dot\phi_{max}^2` turns the paper's
:math:`M\dot\phi_{max}^3/(\tau\phi_{max}|\dot\phi|)` into :math:`2/(p's)`. Two consequences used
throughout:

* :math:`dC/d\bar x = 2p''/(p'^2 s)` (integrate :math:`s^{-3} = (2/p')\,d(s^{-1})/d\bar x` by parts),
  positive and integrable at :math:`\bar x = 1`: :math:`C` increases from :math:`-\infty` (at
  :math:`0^+`) to :math:`\Delta/2`, and :math:`\Delta` is finite although :math:`I(1) = \infty`
  (Appendix A).
* :math:`sI \to 2/p'(1)` at the turning point: :math:`\lambda_2(\pm1) = 2\lambda'_{20}/p'(\pm1)`,
  i.e. :math:`\lambda_2 = \lambda'_{20}\,M\dot\phi_{max}^2/(\tau(\phi_{max})\phi_{max})` as in the
  line above (27). (The sentence after (23), "...:math:`M\phi_{max}^2/\tau`", is dimensionally
  wrong in the extracted text; (27) has the right expression.)

Closed forms (Table 1, with :math:`F(\bar x; j) = \int_0^{\bar x} d\xi/\sqrt{1-\xi^4}` =
``scipy.special.ellipkinc(arcsin(x), -1)``; the footnote's integrand lost its square root):

* linear: :math:`sI = \bar x`, :math:`C = -s/\bar x`, :math:`\Delta = 0`, :math:`\Theta = \arcsin\bar x`;
* cubic: :math:`sI = (\bar x + sF)/2`, :math:`C = F/2 - s/(2\bar x^3)` (**not** Table 1's
  :math:`(F - s)/(2\bar x^3)`), :math:`\Delta = F(1; j) = K(-1)`, :math:`\Theta = F(\bar x; j)`;
* any power :math:`c\phi^n`: :math:`sI = \bar x\,{}_2F_1(\beta-\tfrac12, 1; 1+\beta; \bar x^{n+1})`,
  :math:`\Theta = \bar x\,{}_2F_1(\tfrac12, \beta; 1+\beta; \bar x^{n+1})`,
  :math:`C = (sI - 2/((n+1)\bar x^n))/s` or, near the turning point,
  :math:`\Delta/2 - \tfrac{4n}{(n+1)^2}s\,{}_2F_1(2-\beta, \tfrac12; \tfrac32; s^2)`, and
  :math:`\Delta` from Beta functions (:func:`power_turning_jump`),

with :math:`\beta = 1/(n+1)`; the quintic row of Table 1 is the case ``n = 5`` (its :math:`I`,
:math:`C` and :math:`\Delta` agree with (26)-(29)). The cubic :math:`C` of Table 1 differs from the
one of (28) at every interior point and agrees only as :math:`\bar x \to 1`, so
:math:`\Delta = F(1; j)` stands; the tests check every closed form against quadrature.

For any other profile the same functions are computed by quadrature (:class:`QuadratureKernel`),
with the singularity at :math:`\bar x = \pm1` removed analytically: with
:math:`h(\xi) = s^2(\xi)/(1-\xi^2)` (smooth and positive on :math:`[-1, 1]`) and :math:`\xi = \sin\theta`,
:math:`d\xi/s = d\theta/\sqrt{h}` has no singularity, and :math:`h` itself is computed from an
integral of the torque rather than from a difference of potentials (no cancellation near the
turning point).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np
import numpy.typing as npt
from scipy import integrate, special

from envs.models.vsa import PowerSpring, SpringProfile

FloatArray = npt.NDArray[np.float64]

__all__ = [
    "ArcKernel",
    "CubicKernel",
    "LinearKernel",
    "PowerKernel",
    "QuadratureKernel",
    "arc_costate",
    "costate_on_arc",
    "kernel_for",
    "offset_after_turning_point",
    "offset_after_turning_switch",
    "power_turning_jump",
    "ratio_after_interior_switch",
    "ratio_after_zero_crossing",
    "slope_after_interior_switch",
    "slope_after_zero_crossing",
]

# Gauss-Legendre nodes on [0, 1] for the inner integral of the torque in h(xi).
_INNER_NODES, _INNER_WEIGHTS = np.polynomial.legendre.leggauss(24)
_INNER_NODES = 0.5 * (_INNER_NODES + 1.0)
_INNER_WEIGHTS = 0.5 * _INNER_WEIGHTS
# Composite Gauss-Legendre rule (panels x nodes) on [0, 1] for the vectorised quadrature.
_OUTER_NODES, _OUTER_WEIGHTS = np.polynomial.legendre.leggauss(20)
_OUTER_PANELS = 4


def _as_array(x: npt.ArrayLike) -> FloatArray:
    return np.asarray(x, dtype=np.float64)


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


# ---------------------------------------------------------------------- power profiles: closed forms
def _unit_interval(x: npt.ArrayLike) -> FloatArray:
    return np.clip(np.abs(_as_array(x)), 0.0, 1.0)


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


# ---------------------------------------------------------------------- any profile: quadrature
class QuadratureKernel(ArcKernel):
    r"""The functions of :class:`ArcKernel` for any odd, strictly increasing profile, by quadrature.

    With :math:`\xi = \sin\theta` and :math:`h(\xi) = s^2/(1-\xi^2)` (even, smooth, positive),

    .. math::

        \Theta(\bar x) = \int_0^{\arcsin\bar x}\frac{d\theta}{\sqrt{h}}, \qquad
        I(\bar x) = \int_0^{\arcsin\bar x}\frac{d\theta}{\cos^2\theta\,h^{3/2}}, \qquad
        C(\bar x) = C(x_m) + \int_{\arcsin x_m}^{\arcsin\bar x}\frac{2p''}{p'^2\sqrt h}\,d\theta,

    with :math:`I` used for :math:`|\bar x| \le x_m = 0.75` and the integral of
    :math:`dC/d\bar x = 2p''/(p'^2 s)` beyond, so that no integrand is singular (the one of
    :math:`I` would be at 1, where :math:`I` diverges). :math:`h` is
    :math:`\phi_{max}\,\overline{\tau}/(V(\phi_{max})(1+\xi))` with :math:`\overline{\tau}` the mean
    torque over :math:`[\phi_{max}\xi, \phi_{max}]` (24-point Gauss-Legendre): no difference of
    potentials, so no cancellation at the turning point.

    ``method="adaptive"`` integrates with ``scipy.integrate.quad`` (relative tolerance 1e-13, one
    point at a time: the reference the closed forms are tested against); ``"gauss"`` with a
    composite 4 x 20-point Gauss-Legendre rule, vectorised (what the solver uses for a general
    profile; tested against ``"adaptive"``).
    """

    _SPLIT = 0.75

    def __init__(self, profile: SpringProfile, method: str = "gauss") -> None:
        """Kernel of ``profile``; ``method`` is ``'gauss'`` or ``'adaptive'``."""
        if method not in ("gauss", "adaptive"):
            raise ValueError(f"method must be 'gauss' or 'adaptive', got {method!r}")
        self.profile = profile
        self.method = method

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.profile.name!r}, method={self.method!r})"

    # ---- the smooth pieces
    def _energy(self, amplitude: FloatArray) -> FloatArray:
        return _as_array(self.profile.potential(amplitude))

    def _h(self, xi: FloatArray, amplitude: FloatArray) -> FloatArray:
        r""":math:`h(\xi) = s^2/(1-\xi^2)` from the mean torque over the remaining deflection."""
        magnitude = np.abs(xi)
        points = magnitude[..., None] + (1.0 - magnitude[..., None]) * _INNER_NODES
        torque = _as_array(self.profile.torque(amplitude[..., None] * points))
        mean = torque @ _INNER_WEIGHTS
        return amplitude * mean / (self._energy(amplitude) * (1.0 + magnitude))

    def kinetic_fraction(self, x, amplitude=1.0):  # type: ignore[no-untyped-def]
        """:math:`(1-x^2)h(x)`."""
        x, amplitude = np.broadcast_arrays(_as_array(x), _as_array(amplitude))
        magnitude = _unit_interval(x)
        return (1.0 - magnitude) * (1.0 + magnitude) * self._h(magnitude, amplitude)

    def slope(self, x, amplitude=1.0):  # type: ignore[no-untyped-def]
        r""":math:`\phi_{max}\tau(\phi_{max}x)/V(\phi_{max})`."""
        x, amplitude = np.broadcast_arrays(_as_array(x), _as_array(amplitude))
        return amplitude * _as_array(self.profile.torque(amplitude * x)) / self._energy(amplitude)

    def _curvature(self, x: FloatArray, amplitude: FloatArray) -> FloatArray:
        return amplitude**2 * _as_array(self.profile.stiffness(amplitude * x)) / self._energy(amplitude)

    # integrands in theta (x = sin(theta)); each takes arrays of theta and amplitude
    def _phase_integrand(self, theta: FloatArray, amplitude: FloatArray) -> FloatArray:
        return 1.0 / np.sqrt(self._h(np.sin(theta), amplitude))

    def _integral_integrand(self, theta: FloatArray, amplitude: FloatArray) -> FloatArray:
        return 1.0 / (np.cos(theta) ** 2 * self._h(np.sin(theta), amplitude) ** 1.5)

    def _rate_integrand(self, theta: FloatArray, amplitude: FloatArray) -> FloatArray:
        xi = np.sin(theta)
        slope = self.slope(xi, amplitude)
        return 2.0 * self._curvature(xi, amplitude) / (slope * slope * np.sqrt(self._h(xi, amplitude)))

    def _integrate(self, integrand, lower: FloatArray, upper: FloatArray, amplitude: FloatArray) -> FloatArray:  # type: ignore[no-untyped-def]
        r""":math:`\int_{lower}^{upper}` integrand dθ, elementwise."""
        lower, upper, amplitude = np.broadcast_arrays(_as_array(lower), _as_array(upper), _as_array(amplitude))
        if self.method == "adaptive":
            out = np.empty(lower.shape)
            for index in np.ndindex(lower.shape):
                a, b, amp = float(lower[index]), float(upper[index]), np.asarray(float(amplitude[index]))
                if a == b:
                    out[index] = 0.0
                    continue
                out[index] = integrate.quad(
                    lambda t, amp=amp: float(integrand(np.asarray(t), amp)), a, b, epsabs=0.0, epsrel=1e-13, limit=200
                )[0]
            return out
        width = (upper - lower) / _OUTER_PANELS
        total = np.zeros(lower.shape)
        half_nodes = 0.5 * (_OUTER_NODES + 1.0)
        for panel in range(_OUTER_PANELS):
            start = lower + panel * width
            theta = start[..., None] + width[..., None] * half_nodes
            values = integrand(theta, np.broadcast_to(amplitude[..., None], theta.shape))
            total = total + 0.5 * width * (values @ _OUTER_WEIGHTS)
        return total

    def phase(self, x, amplitude=1.0):  # type: ignore[no-untyped-def]
        r""":math:`\int_0^{\arcsin x} h^{-1/2}d\theta`."""
        x, amplitude = np.broadcast_arrays(_as_array(x), _as_array(amplitude))
        theta = np.arcsin(np.clip(np.abs(x), 0.0, 1.0))
        return np.sign(x) * self._integrate(self._phase_integrand, np.zeros_like(theta), theta, amplitude)

    def _integral_inner(self, magnitude: FloatArray, amplitude: FloatArray) -> FloatArray:
        theta = np.arcsin(np.minimum(magnitude, self._SPLIT))
        return self._integrate(self._integral_integrand, np.zeros_like(theta), theta, amplitude)

    def _rate_positive(self, magnitude: FloatArray, amplitude: FloatArray) -> FloatArray:
        """:math:`C` on :math:`(0, 1]`."""
        split = np.full_like(magnitude, self._SPLIT)
        inner = np.minimum(magnitude, split)
        with np.errstate(divide="ignore", invalid="ignore"):
            at_inner = self._integral_inner(inner, amplitude) - 2.0 / (
                self.slope(inner, amplitude) * np.sqrt(self.kinetic_fraction(inner, amplitude))
            )
        lower = np.arcsin(split)
        upper = np.arcsin(np.maximum(magnitude, split))
        return at_inner + self._integrate(self._rate_integrand, lower, upper, amplitude)

    def rate_function(self, x, amplitude=1.0):  # type: ignore[no-untyped-def]
        """:math:`C` of eq. (28) by quadrature (odd)."""
        x, amplitude = np.broadcast_arrays(_as_array(x), _as_array(amplitude))
        magnitude = np.clip(np.abs(x), 0.0, 1.0)
        safe = np.where(magnitude == 0.0, 0.5, magnitude)
        return np.sign(x) * np.where(magnitude == 0.0, -np.inf, self._rate_positive(safe, amplitude))

    def scaled_integral(self, x, amplitude=1.0):  # type: ignore[no-untyped-def]
        """:math:`sI`: :math:`s` times the quadrature of :math:`I` inside, :math:`sC + 2/p'` beyond 0.75."""
        x, amplitude = np.broadcast_arrays(_as_array(x), _as_array(amplitude))
        magnitude = np.clip(np.abs(x), 0.0, 1.0)
        speed = np.sqrt(self.kinetic_fraction(magnitude, amplitude))
        inner = speed * self._integral_inner(magnitude, amplitude)
        safe = np.where(magnitude == 0.0, 0.5, magnitude)
        outer = speed * self._rate_positive(safe, amplitude) + 2.0 / self.slope(safe, amplitude)
        return np.sign(x) * np.where(magnitude <= self._SPLIT, inner, outer)

    def turning_jump(self, amplitude=1.0):  # type: ignore[no-untyped-def]
        """:math:`2C(1)`."""
        amplitude = _as_array(amplitude)
        return 2.0 * self._rate_positive(np.ones_like(amplitude), amplitude)


def kernel_for(profile: SpringProfile, method: str = "gauss") -> ArcKernel:
    """The closed-form kernel of a power profile, else a :class:`QuadratureKernel`."""
    if isinstance(profile, PowerSpring):
        if profile.exponent == 1:
            return LinearKernel()
        if profile.exponent == 3:
            return CubicKernel()
        return PowerKernel(profile.exponent)
    return QuadratureKernel(profile, method=method)


# ---------------------------------------------------------------------- costate <-> arc boundary values
def arc_costate(kernel: ArcKernel, x, direction, costate, scaled_rate, amplitude=1.0):  # type: ignore[no-untyped-def]
    r"""The boundary values :math:`(\lambda_{20}, \lambda'_{20})` of an arc from the costate at one point.

    Inverts eq. (26) and (28) at the normalised deflection ``x`` (moving in ``direction`` = sign of
    :math:`\dot\phi`), given :math:`\lambda_2` (``costate``) and
    :math:`\mu = (\phi_{max}/\dot\phi_{max})\dot\lambda_2` (``scaled_rate``):

    .. math::

        \lambda'_{20} = s\,\mathrm{sgn}(\dot\phi)\,\mu + \tfrac12 p'\lambda_2, \qquad
        \lambda_{20} = \lambda_2/s - \lambda'_{20}I = -2\,\mathrm{sgn}(\dot\phi)\mu/p' - \lambda'_{20}C,

    the first form of :math:`\lambda_{20}` near the origin, the second near the turning points.
    """
    x = _as_array(x)
    speed = np.sqrt(kernel.kinetic_fraction(x, amplitude))
    slope = kernel.slope(x, amplitude)
    slope_value = speed * direction * scaled_rate + 0.5 * slope * costate
    slope = np.where(slope == 0.0, 1.0, slope)  # only the inner form is used where p' vanishes (|x| <= 0.5)
    near = np.abs(x) <= 0.5
    with np.errstate(divide="ignore", invalid="ignore"):
        inner = costate / speed - slope_value * kernel.integral(np.where(near, x, 0.0), amplitude)
        outer = -2.0 * direction * scaled_rate / slope - slope_value * kernel.rate_function(np.where(near, 0.5, x), amplitude)
    return np.where(near, inner, outer), slope_value


def costate_on_arc(kernel: ArcKernel, x, direction, offset, slope_value, amplitude=1.0):  # type: ignore[no-untyped-def]
    r""":math:`(\lambda_2, \mu)` at ``x`` from the arc's :math:`(\lambda_{20}, \lambda'_{20})`: eq. (26) and (28).

    :math:`\mu = (\phi_{max}/\dot\phi_{max})\dot\lambda_2`; written with :math:`sI` and, near the
    turning points, with :math:`C`, so that it is finite on the whole closed interval.
    """
    x = _as_array(x)
    fraction = kernel.kinetic_fraction(x, amplitude)
    speed = np.sqrt(fraction)
    scaled = kernel.scaled_integral(x, amplitude)
    slope = kernel.slope(x, amplitude)
    costate = speed * offset + scaled * slope_value
    near = np.abs(x) <= 0.5
    with np.errstate(divide="ignore", invalid="ignore"):
        inner = direction * (slope_value / speed - 0.5 * slope * (offset + slope_value * scaled / speed))
        outer = -direction * 0.5 * slope * (offset + slope_value * kernel.rate_function(np.where(near, 0.5, x), amplitude))
    return costate, np.where(near, inner, outer)


# ---------------------------------------------------------------------- the paper's jump conditions
def offset_after_turning_point(offset, slope_value, delta, side):  # type: ignore[no-untyped-def]
    r"""Eq. (29): :math:`\lambda_{20+} = -\lambda_{20-} \mp \Delta\lambda'_{20}` at :math:`\bar x = \pm1` (``side`` = ±1).

    (:math:`\lambda'_{20}` is unchanged, eq. (27).) From the continuity of :math:`\dot\lambda_2` in
    (28), whose factor :math:`\mathrm{sgn}(\dot\phi)` flips at the turning point.
    """
    return -offset - side * delta * slope_value


def ratio_after_zero_crossing(ratio, amplitude_before, amplitude_after):  # type: ignore[no-untyped-def]
    r"""Eq. (35): :math:`{}^{i+1}r = ({}^i\phi_{max}/{}^{i+1}\phi_{max})\,{}^ir` at a switching at :math:`\bar x = 0`."""
    return amplitude_before / amplitude_after * ratio


def slope_after_zero_crossing(slope_value, amplitude_before, amplitude_after):  # type: ignore[no-untyped-def]
    r"""Eq. (34): :math:`{}^{i+1}\lambda'_{20} = ({}^{i+1}\phi_{max}/{}^i\phi_{max})\,{}^i\lambda'_{20}`.

    And (33): :math:`\lambda_{20}` is unchanged (:math:`\lambda_2` and :math:`\dot\phi` are continuous).
    """
    return amplitude_after / amplitude_before * slope_value


def ratio_after_interior_switch(kernel_after: ArcKernel, x_after, amplitude_after=1.0):  # type: ignore[no-untyped-def]
    r"""Eq. (37): :math:`{}^{i+1}r = -I({}^{i+1}\bar x_{10})`.

    With :math:`{}^{i+1}\bar x_{10} = {}^i\bar x^*\,{}^i\phi_{max}/{}^{i+1}\phi_{max}` of (32).
    """
    return -kernel_after.integral(x_after, amplitude_after)


def slope_after_interior_switch(slope_value, amplitude_before, amplitude_after, energy_before, energy_after):  # type: ignore[no-untyped-def]
    r"""Eq. (38): :math:`{}^{i+1}\lambda'_{20} = ({}^{i+1}\phi_{max}/{}^i\phi_{max})({}^iE/{}^{i+1}E)\,{}^i\lambda'_{20}`.

    There :math:`\lambda_2 = 0`, so :math:`\dot\lambda_2 = \dot\phi\lambda'_{20}/(\phi_{max}s^2)`
    and the kinetic energy :math:`Es^2` is continuous: :math:`\lambda'_{20}E/\phi_{max}` is too.
    """
    return amplitude_after / amplitude_before * energy_before / energy_after * slope_value


def offset_after_turning_switch(offset, energy_before, energy_after, torque_before, torque_after):  # type: ignore[no-untyped-def]
    r"""Eq. (40), a switching at :math:`\bar x = \pm1` when :math:`\lambda'_{20} = 0` (39).

    .. math::

        {}^{i+1}\lambda_{20} = -\sqrt{\frac{{}^{i+1}E}{{}^iE}}\;
        \frac{{}^i\tau({}^i\phi_{max})}{{}^{i+1}\tau({}^i\phi_{max})}\;{}^i\lambda_{20}.
    """
    return -np.sqrt(energy_after / energy_before) * torque_before / torque_after * offset
