r"""The two-mass visco-elastic joint of seed 000, written once for the environment and the solvers.

A motor of mass :math:`b` and a link of mass :math:`m` are joined by a spring :math:`k` and a
viscous damper :math:`d`; a force :math:`F = u_{max} u`, :math:`|u| \le 1`, acts on the motor
(eq. (1) of seed 000):

.. math::

    m \ddot q + d(\dot q - \dot\theta) + k(q - \theta) = 0, \qquad
    b \ddot\theta + d(\dot\theta - \dot q) + k(\theta - q) = u_{max} u .

The coordinates of eq. (2), the centre of mass :math:`r = (m q + b\theta)/M` and the deflection
:math:`\phi = \theta - q`, decouple it into a double integrator and a damped oscillator
(eq. (3)-(5)), :math:`M\ddot r = u_{max} u` and
:math:`\ddot\phi + 2\zeta\dot\phi + \omega^2\phi = u_{max} u / b`, with :math:`M = m + b`,
:math:`\mu = m b / M`, :math:`\omega^2 = k/\mu` and :math:`\zeta = d/(2\mu)` (seed 000 prints
:math:`\zeta = d/2\mu`; it is a rate in 1/s, not the dimensionless damping ratio). The decoupled
state :math:`x = (r, \phi, \dot r, \dot\phi)` obeys :math:`\dot x = A x + B u` (eq. (6)), where the
input is the *normalised* force :math:`u`, so :math:`B` carries :math:`u_{max}`.

Propagation is exact: for a constant input over a duration :math:`t`,
:math:`x(t) = \Phi(t) x(0) + \Gamma(t) u` with :math:`\Phi = e^{A t}` and
:math:`\Gamma = \int_0^t e^{A s} B\,ds`, evaluated in closed form (vectorised over ``t``) with
formulas that stay accurate from the undamped to the strongly overdamped joint. The environment's
zero-order hold uses :meth:`ViscoElasticJoint.zoh`, computed once per time step and cached, and
:func:`zoh_step`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any, Literal, NamedTuple

import numpy as np
import numpy.typing as npt

from envs.models import validation
from envs.models.oscillator import oscillator_transition

FloatArray = npt.NDArray[np.float64]

EigenvalueCase = Literal["real-distinct", "coincident", "complex"]

PARAMETER_NAMES: tuple[str, ...] = ("m", "b", "k", "d", "u_max")
"""The parameters of :class:`ViscoElasticJoint`, in the order of its fields (and of ``info["parameters"]``)."""


@dataclass(frozen=True)
class ViscoElasticJoint:
    """Physical parameters of the visco-elastic joint of seed 000 (SI units).

    The defaults are case A of Sect. V of seed 000.
    """

    m: float = 0.5
    """Link mass :math:`m` in kg, ``> 0``."""
    b: float = 0.5
    """Motor mass :math:`b` in kg, ``> 0``."""
    k: float = 0.5
    """Joint stiffness :math:`k` in N/m, ``> 0``."""
    d: float = 1.0
    """Joint viscous damping :math:`d` in N s/m, ``>= 0`` (``0`` is the purely elastic joint)."""
    u_max: float = 1.0
    """Bound on the motor force in N, ``> 0``; the control input is the fraction ``u = F/u_max``."""

    def __post_init__(self) -> None:
        """Validate the parameters and store them as floats."""
        object.__setattr__(self, "m", validation.positive("m", self.m))
        object.__setattr__(self, "b", validation.positive("b", self.b))
        object.__setattr__(self, "k", validation.positive("k", self.k))
        object.__setattr__(self, "d", validation.non_negative("d", self.d))
        object.__setattr__(self, "u_max", validation.positive("u_max", self.u_max))

    # ------------------------------------------------------------------ derived quantities
    @property
    def total_mass(self) -> float:
        """Total mass :math:`M = m + b` in kg."""
        return self.m + self.b

    @property
    def reduced_mass(self) -> float:
        r"""Reduced mass :math:`\mu = m b / M` in kg."""
        return self.m * self.b / (self.m + self.b)

    @property
    def mass_ratio(self) -> float:
        r"""Input gain of eq. (4), :math:`\nu = m / M`."""
        return self.m / (self.m + self.b)

    @property
    def natural_frequency(self) -> float:
        r"""Natural angular frequency :math:`\omega = \sqrt{k/\mu}` in rad/s (eq. (5))."""
        return math.sqrt(self.k / self.reduced_mass)

    @property
    def damping_rate(self) -> float:
        r"""Damping rate :math:`\zeta = d / (2\mu)` in 1/s (the :math:`\zeta` of eq. (5))."""
        return self.d / (2.0 * self.reduced_mass)

    @property
    def deflection_gain(self) -> float:
        r"""Gain of the normalised input on the deflection, :math:`g = u_{max}/b` in m/s^2."""
        return self.u_max / self.b

    @property
    def eigenvalue_case(self) -> EigenvalueCase:
        r"""Which of the three cases of Sect. IV the eigenvalues (9) fall in.

        ``"coincident"`` is reported when :math:`|\zeta - \omega| \le 10^{-12}\,\omega`, so that the
        paper's case B (``zeta == omega`` in exact arithmetic) is recognised in floating point.
        """
        zeta, omega = self.damping_rate, self.natural_frequency
        if abs(zeta - omega) <= 1e-12 * omega:
            return "coincident"
        return "real-distinct" if zeta > omega else "complex"

    @property
    def eigenvalues(self) -> npt.NDArray[np.complex128]:
        r"""The spectrum (9) of :math:`A`: :math:`0, 0, -\zeta \pm \sqrt{\zeta^2 - \omega^2}`."""
        zeta, omega = self.damping_rate, self.natural_frequency
        root = np.sqrt(complex((zeta - omega) * (zeta + omega)))
        return np.array([0.0, 0.0, -zeta + root, -zeta - root], dtype=np.complex128)

    @property
    def damped_frequency(self) -> float:
        r"""Angular frequency :math:`\sqrt{\omega^2 - \zeta^2}` in rad/s of the free oscillation (complex case; 0 otherwise).

        Formed as :math:`\sqrt{(\omega - \zeta)(\omega + \zeta)}`, the imaginary part of :attr:`eigenvalues`.
        """
        zeta, omega = self.damping_rate, self.natural_frequency
        return math.sqrt(max((omega - zeta) * (omega + zeta), 0.0))

    @property
    def decay_rates(self) -> tuple[float, float]:
        r"""The real case's decay rates ``(slow, fast)`` in 1/s: :math:`\omega^2/(\zeta + \kappa)` and :math:`\zeta + \kappa`.

        :math:`\kappa = \sqrt{(\zeta - \omega)(\zeta + \omega)}`, so that ``-slow`` and ``-fast`` are the nonzero
        :attr:`eigenvalues`; the slow one is formed without cancellation. Otherwise (:math:`\zeta \le \omega`) both are
        :math:`\zeta`, the decay rate of the envelope.
        """
        zeta, omega = self.damping_rate, self.natural_frequency
        if zeta <= omega:
            return zeta, zeta
        fast = zeta + math.sqrt((zeta - omega) * (zeta + omega))
        return omega * omega / fast, fast

    def parameters(self) -> dict[str, float]:
        """The parameters by name (:data:`PARAMETER_NAMES`), as ``info["parameters"]`` carries them."""
        return {name: getattr(self, name) for name in PARAMETER_NAMES}

    def scaled(self, factors: Sequence[float]) -> ViscoElasticJoint:
        """The joint with ``m, b, k, d`` multiplied by the four ``factors`` (a randomised or mismatched joint)."""
        return replace(self, m=self.m * factors[0], b=self.b * factors[1], k=self.k * factors[2], d=self.d * factors[3])

    @property
    def static_deflection(self) -> float:
        r"""Deflection held by the full force :math:`u_{max}` at constant acceleration, in m.

        :math:`\phi_s = u_{max} m / (M k) = u_{max} / (b\,\omega^2)`: the natural scale of the
        deflection.
        """
        return self.u_max * self.m / (self.total_mass * self.k)

    @property
    def state_matrix(self) -> FloatArray:
        """The matrix :math:`A` of eq. (6) in the decoupled state ``(r, phi, r', phi')``."""
        omega, zeta = self.natural_frequency, self.damping_rate
        return np.array(
            [
                [0.0, 0.0, 1.0, 0.0],
                [0.0, 0.0, 0.0, 1.0],
                [0.0, 0.0, 0.0, 0.0],
                [0.0, -(omega**2), 0.0, -2.0 * zeta],
            ]
        )

    @property
    def input_matrix(self) -> FloatArray:
        r"""The vector :math:`B = u_{max}(0, 0, 1/M, 1/b)` of eq. (6) for the normalised input."""
        return self.u_max * np.array([0.0, 0.0, 1.0 / self.total_mass, 1.0 / self.b])

    def rigid_body_time(self, distance: float) -> float:
        r"""Minimum time of the rigid double integrator over ``distance``: :math:`2\sqrt{M|r_f|/u_{max}}`.

        This is the optimum of Sect. III with one switching at half time, the time-optimal motion
        of a joint that ignores its spring, and a lower bound on the time of the elastic joint.
        """
        distance = validation.real_number("distance", distance)
        return 2.0 * math.sqrt(self.total_mass * abs(distance) / self.u_max)

    def time_scale(self, target: float) -> float:
        r"""Time scale :math:`T = \sqrt{M |r_f| / u_{max}}` of a motion over ``target`` m, in s.

        Half the rigid-body minimum time; the rest-to-rest problem depends on the parameters only
        through :math:`\omega T` and :math:`\zeta T` (time in units of :math:`T`).
        """
        return math.sqrt(self.total_mass * abs(validation.real_number("target", target)) / self.u_max)

    def scales(self, target: float) -> FloatArray:
        r"""Natural scales of the decoupled state ``(r, phi, r', phi')`` for a motion over ``target`` m.

        :math:`|r_f|`, the static deflection :math:`\phi_s`, the peak speed of the rigid bang-bang
        motion :math:`\sqrt{u_{max}|r_f|/M}` and :math:`\omega\phi_s`: the scales of the
        rest-to-rest task's observation and goal box, and of the solvers' residuals.
        """
        distance = abs(validation.real_number("target", target))
        return np.array(
            [
                distance,
                self.static_deflection,
                math.sqrt(self.u_max * distance / self.total_mass),
                self.natural_frequency * self.static_deflection,
            ]
        )

    # ------------------------------------------------------------------ coordinates (eq. (2))
    @property
    def physical_to_decoupled(self) -> FloatArray:
        r"""Matrix :math:`T` with ``decoupled = T @ physical``; physical is ``(q, theta, q', theta')``."""
        nu = self.mass_ratio
        position = np.array([[nu, 1.0 - nu], [-1.0, 1.0]])
        transform = np.zeros((4, 4))
        transform[:2, :2] = position
        transform[2:, 2:] = position
        return transform

    @property
    def decoupled_to_physical(self) -> FloatArray:
        r"""Inverse of :attr:`physical_to_decoupled`: :math:`q = r - (b/M)\phi`, :math:`\theta = r + (m/M)\phi`."""
        nu = self.mass_ratio
        position = np.array([[1.0, -(1.0 - nu)], [1.0, nu]])
        transform = np.zeros((4, 4))
        transform[:2, :2] = position
        transform[2:, 2:] = position
        return transform

    def to_decoupled(self, physical_state: npt.ArrayLike) -> FloatArray:
        """Map physical states ``(..., 4)`` = ``(q, theta, q', theta')`` to ``(r, phi, r', phi')``."""
        return np.asarray(physical_state, dtype=np.float64) @ self.physical_to_decoupled.T

    def to_physical(self, decoupled_state: npt.ArrayLike) -> FloatArray:
        """Map decoupled states ``(..., 4)`` = ``(r, phi, r', phi')`` to ``(q, theta, q', theta')``."""
        return np.asarray(decoupled_state, dtype=np.float64) @ self.decoupled_to_physical.T

    # ------------------------------------------------------------------ exact propagation
    def transition(self, times: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        r"""Exact transition over ``times`` (any shape, ``>= 0``) under a constant input.

        Returns ``(Phi, Gamma)`` with shapes ``times.shape + (4, 4)`` and ``times.shape + (4,)`` such
        that :math:`x(t) = \Phi(t) x(0) + \Gamma(t) u` for constant ``u``:
        :math:`\Phi(t) = e^{At}` and :math:`\Gamma(t) = \int_0^t e^{As} B\,ds`.
        """
        t = np.asarray(times, dtype=np.float64)
        if not np.all(np.isfinite(t)) or np.any(t < 0.0):
            raise ValueError("times must be finite and >= 0")
        osc11, osc12, osc21, osc22, impulse_integral = oscillator_transition(self.damping_rate, self.natural_frequency, t)
        phi = np.zeros((*t.shape, 4, 4))
        phi[..., 0, 0] = 1.0
        phi[..., 0, 2] = t
        phi[..., 2, 2] = 1.0
        phi[..., 1, 1] = osc11
        phi[..., 1, 3] = osc12
        phi[..., 3, 1] = osc21
        phi[..., 3, 3] = osc22
        rigid_gain = self.u_max / self.total_mass
        gain = self.deflection_gain
        gamma = np.empty((*t.shape, 4))
        gamma[..., 0] = 0.5 * rigid_gain * t * t
        gamma[..., 1] = gain * impulse_integral
        gamma[..., 2] = rigid_gain * t
        gamma[..., 3] = gain * osc12
        return phi, gamma

    def input_response(self, times: npt.ArrayLike) -> FloatArray:
        r"""The columns :math:`e^{At} B` for ``times`` (shape ``times.shape + (4,)``).

        The switching function of Pontryagin's principle is
        :math:`\lambda(t)^T B = \lambda(t_f)^T e^{A(t_f - t)} B`, so this is what a certificate
        samples on a fine grid.
        """
        t = np.asarray(times, dtype=np.float64)
        _, osc12, _, osc22, _ = oscillator_transition(self.damping_rate, self.natural_frequency, t, with_integral=False)
        rigid_gain = self.u_max / self.total_mass
        response = np.empty((*t.shape, 4))
        response[..., 0] = rigid_gain * t
        response[..., 1] = self.deflection_gain * osc12
        response[..., 2] = rigid_gain
        response[..., 3] = self.deflection_gain * osc22
        return response

    def zoh(self, dt: float) -> ZohCoefficients:
        """Zero-order-hold coefficients for a time step ``dt``, computed once and cached.

        See :class:`ZohCoefficients`; :func:`zoh_step` applies them.
        """
        return _cached_zoh(self, validation.positive("dt", dt))

    def step(self, state: npt.ArrayLike, u: npt.ArrayLike, dt: float) -> FloatArray:
        """Advance decoupled states ``(..., 4)`` by ``dt`` under constant inputs ``u`` ``(...)``."""
        x = np.asarray(state, dtype=np.float64)
        r, phi, v, w = zoh_step(x[..., 0], x[..., 1], x[..., 2], x[..., 3], np.asarray(u, dtype=np.float64), self.zoh(dt))
        return np.stack(np.broadcast_arrays(r, phi, v, w), axis=-1)

    def propagate(self, state: npt.ArrayLike, controls: npt.ArrayLike, durations: npt.ArrayLike) -> FloatArray:
        """Propagate a decoupled state through consecutive arcs of constant input, exactly.

        ``controls[i]`` is held for ``durations[i]``; returns the states at the end of every arc,
        shape ``(len(durations), 4)``.
        """
        controls = np.asarray(controls, dtype=np.float64).reshape(-1)
        durations = np.asarray(durations, dtype=np.float64).reshape(-1)
        if controls.shape != durations.shape:
            raise ValueError("controls and durations must have the same length")
        phi, gamma = self.transition(durations)
        out = np.empty((durations.size, 4))
        x = np.asarray(state, dtype=np.float64).reshape(4)
        for i in range(durations.size):
            x = phi[i] @ x + gamma[i] * controls[i]
            out[i] = x
        return out

    def sample_piecewise_constant(
        self,
        state: npt.ArrayLike,
        breakpoints: npt.ArrayLike,
        controls: npt.ArrayLike,
        times: npt.ArrayLike,
    ) -> FloatArray:
        """Exact states at ``times`` under a piecewise-constant input.

        ``controls[i]`` acts on ``[breakpoints[i], breakpoints[i+1])`` with ``breakpoints[0] = 0``;
        the last control is held beyond the last breakpoint. ``times`` must be ``>= 0``.
        """
        breakpoints = np.asarray(breakpoints, dtype=np.float64).reshape(-1)
        controls = np.asarray(controls, dtype=np.float64).reshape(-1)
        times = np.asarray(times, dtype=np.float64).reshape(-1)
        if breakpoints.size != controls.size or breakpoints[0] != 0.0 or np.any(np.diff(breakpoints) < 0):
            raise ValueError("breakpoints must start at 0, be non-decreasing and match controls")
        arc_states = np.vstack(
            [np.asarray(state, dtype=np.float64).reshape(1, 4), self.propagate(state, controls[:-1], np.diff(breakpoints))]
        )
        arc = np.clip(np.searchsorted(breakpoints, times, side="right") - 1, 0, breakpoints.size - 1)
        phi, gamma = self.transition(times - breakpoints[arc])
        return np.einsum("nij,nj->ni", phi, arc_states[arc]) + gamma * controls[arc, None]


class ZohCoefficients(NamedTuple):
    r"""The nonzero entries of the zero-order hold :math:`x^+ = \Phi(dt)x + \Gamma(dt)u`.

    :math:`\Phi` is block diagonal in ``(r, r')`` and ``(phi, phi')``: the rigid block is
    ``[[1, dt], [0, 1]]`` and the deflection block ``[[p11, p12], [p21, p22]]``. Fields may be
    floats (one joint) or arrays (one joint per copy of a vector environment).
    """

    dt: Any
    p11: Any
    p12: Any
    p21: Any
    p22: Any
    gamma_r: Any
    gamma_phi: Any
    gamma_v: Any
    gamma_w: Any

    def matrices(self) -> tuple[FloatArray, FloatArray]:
        """The full ``(Phi, Gamma)``, 4x4 and 4, of one joint (for linear programs over many steps)."""
        phi = np.array(
            [[1.0, 0.0, self.dt, 0.0], [0.0, self.p11, 0.0, self.p12], [0.0, 0.0, 1.0, 0.0], [0.0, self.p21, 0.0, self.p22]]
        )
        return phi, np.array([self.gamma_r, self.gamma_phi, self.gamma_v, self.gamma_w])

    @classmethod
    def stack(cls, coefficients: Sequence[ZohCoefficients]) -> ZohCoefficients:
        """One array per field from the coefficients of several joints."""
        return cls(*(np.array(values) for values in zip(*coefficients, strict=True)))


def zoh_step(r: Any, phi: Any, v: Any, w: Any, u: Any, c: ZohCoefficients) -> tuple[Any, Any, Any, Any]:
    """One exact zero-order-hold step of the decoupled state ``(r, phi, r', phi')``.

    Written with arithmetic only, so the single environment runs it on Python floats (at scalar
    speed) and the vector environment on arrays, with the same operations in the same order: the
    two produce bit-for-bit the same trajectories.
    """
    return (
        r + c.dt * v + c.gamma_r * u,
        c.p11 * phi + c.p12 * w + c.gamma_phi * u,
        v + c.gamma_v * u,
        c.p21 * phi + c.p22 * w + c.gamma_w * u,
    )


def zoh_step_batch(state: FloatArray, u: FloatArray, c: ZohCoefficients, out: FloatArray, work: FloatArray) -> None:
    r"""The step of :func:`zoh_step` for ``n`` copies at once, from ``state`` into ``out`` (both ``(4, n)``).

    The same floating-point operations in the same order as :func:`zoh_step` on each copy, so the
    vector environment equals the single one bit for bit (a matrix product :math:`\Phi x` would
    not: BLAS may fuse and reorder the sums), but into preallocated rows, with the output passed by
    position: sixteen NumPy calls on contiguous rows and no allocation. (Fewer, larger calls on
    ``(4, n)`` arrays of coefficients measured slower: they double the memory traffic.) ``c`` holds
    floats (one joint) or arrays of shape ``(n,)`` (one joint per copy); ``u`` and ``work`` have
    shape ``(n,)``; ``out`` must not share memory with ``state``.
    """
    multiply, add = np.multiply, np.add
    r, phi, v, w = state
    r_next, phi_next, v_next, w_next = out
    # r+ = (r + dt r') + g_r u
    multiply(c.dt, v, r_next)
    add(r, r_next, r_next)
    multiply(c.gamma_r, u, work)
    add(r_next, work, r_next)
    # phi+ = (p11 phi + p12 phi') + g_phi u
    multiply(c.p11, phi, phi_next)
    multiply(c.p12, w, work)
    add(phi_next, work, phi_next)
    multiply(c.gamma_phi, u, work)
    add(phi_next, work, phi_next)
    # r'+ = r' + g_v u
    multiply(c.gamma_v, u, v_next)
    add(v, v_next, v_next)
    # phi'+ = (p21 phi + p22 phi') + g_w u
    multiply(c.p21, phi, w_next)
    multiply(c.p22, w, work)
    add(w_next, work, w_next)
    multiply(c.gamma_w, u, work)
    add(w_next, work, w_next)


@functools.lru_cache(maxsize=256)
def _cached_zoh(joint: ViscoElasticJoint, dt: float) -> ZohCoefficients:
    phi, gamma = joint.transition(dt)
    return ZohCoefficients(
        dt,
        float(phi[1, 1]),
        float(phi[1, 3]),
        float(phi[3, 1]),
        float(phi[3, 3]),
        float(gamma[0]),
        float(gamma[1]),
        float(gamma[2]),
        float(gamma[3]),
    )
