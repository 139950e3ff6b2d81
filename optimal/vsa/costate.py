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

import numpy as np
import numpy.typing as npt

from envs.models.vsa import PowerSpring, SpringProfile
from optimal.vsa.closed_forms import CubicKernel, LinearKernel, PowerKernel, power_turning_jump
from optimal.vsa.kernel import ArcKernel, _as_array
from optimal.vsa.quadrature import QuadratureKernel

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
