r"""The costate functions of any spring profile by quadrature: :class:`QuadratureKernel`.

With :math:`h(\xi) = s^2(\xi)/(1-\xi^2)` (smooth and positive on :math:`[-1, 1]`) and :math:`\xi = \sin\theta`,
:math:`d\xi/s = d\theta/\sqrt{h}` has no singularity at the turning points, and :math:`h` is computed from an
integral of the torque rather than from a difference of potentials (no cancellation near the turning point).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from scipy import integrate

from envs.models.vsa import SpringProfile
from optimal.vsa.kernel import ArcKernel, _as_array, _unit_interval

FloatArray = npt.NDArray[np.float64]

__all__ = ["QuadratureKernel"]

# Gauss-Legendre nodes on [0, 1] for the inner integral of the torque in h(xi).
_INNER_NODES, _INNER_WEIGHTS = np.polynomial.legendre.leggauss(24)
_INNER_NODES = 0.5 * (_INNER_NODES + 1.0)
_INNER_WEIGHTS = 0.5 * _INNER_WEIGHTS
# Composite Gauss-Legendre rule (panels x nodes) on [0, 1] for the vectorised quadrature.
_OUTER_NODES, _OUTER_WEIGHTS = np.polynomial.legendre.leggauss(20)
_OUTER_PANELS = 4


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
