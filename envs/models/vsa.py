r"""The variable-stiffness joint of seed 001, written once for the environment and the solvers.

A link of inertia :math:`M` is joined to a fixed motor (:math:`\theta = 0`) by a spring whose
torque is blended between a soft profile :math:`\tau_1` and a stiff one :math:`\tau_2` by the control
:math:`u \in [-1, 1]` (eq. (1)-(3) of seed 001):

.. math::

    \tau_J(\phi, u) = \tfrac12(\tau_2(\phi) + \tau_1(\phi)) + \tfrac{u}{2}(\tau_2(\phi) - \tau_1(\phi)),
    \qquad M \ddot q = \tau_J(\phi, u), \qquad \phi = \theta - q = -q .

The state used here is ``(phi, phi_dot)`` (deflection and its rate; the link velocity is
:math:`\dot q = -\dot\phi`), so :math:`M\ddot\phi = -\tau_J(\phi, u)` (eq. (14)). At constant
``u`` the motion conserves the energy of eq. (15),
:math:`E = \tfrac12 M\dot\phi^2 + V_u(\phi)` with :math:`V_u(\phi) = \int_0^\phi \tau_J(\xi, u)d\xi`.

Stepping at constant ``u`` is exact for two linear springs (a harmonic oscillator) and for two pure
cubic springs (the quartic oscillator, solved by the Jacobi function
:math:`\phi = A\,\mathrm{cn}(A\sqrt{a}\,t + s_0 \mid m = 1/2)` with :math:`a = c_u / M`); any other
pair of profiles is integrated with ``scipy.integrate.solve_ivp`` (DOP853) at a tolerance that is an
argument of the joint.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
from scipy import integrate

from envs.models import numerics, validation
from envs.models.numerics import sqrt
from envs.models.vsa_steps import harmonic_step, power_spring_step, quartic_step

FloatArray = npt.NDArray[np.float64]

# Doublings of the bracket of V(A) = E from A = 1 rad (2^200 rad: beyond any energy a double can hold for a profile
# that grows at least linearly, as a strictly increasing odd torque does).
_AMPLITUDE_DOUBLINGS = 200

SPRING_PRESETS: dict[str, tuple[float, float]] = {
    # Sect. 4.4 of seed 001: k_l = (2, 8) Nm/rad, k_c = (4, 16) Nm/rad^3, matched so that the
    # storable energies at |phi| = 1 rad are equal (k_l / 2 = k_c / 4).
    "linear": (2.0, 8.0),
    "cubic": (4.0, 16.0),
}
"""Soft and stiff constants of the presets ``'linear'`` (k in Nm/rad) and ``'cubic'`` (c in Nm/rad^3)."""

DEFAULT_INITIAL_STATE: tuple[float, float] = (0.0, 1.0)
r"""The start of Sect. 4.4 of seed 001: :math:`(\phi(0), \dot\phi(0)) = (0\ \mathrm{rad}, 1\ \mathrm{rad/s})`."""


class SpringProfile(ABC):
    r"""A deflection-torque profile :math:`\tau(\phi)`: odd, strictly increasing, continuously differentiable."""

    name: str = "profile"

    @abstractmethod
    def torque(self, deflection: npt.ArrayLike) -> FloatArray:
        r"""Spring torque :math:`\tau(\phi)` in N m."""

    @abstractmethod
    def potential(self, deflection: npt.ArrayLike) -> FloatArray:
        r"""Stored energy :math:`\int_0^\phi \tau(\xi)d\xi` in J."""

    @abstractmethod
    def stiffness(self, deflection: npt.ArrayLike) -> FloatArray:
        r"""Instantaneous stiffness :math:`d\tau/d\phi` in N m/rad."""

    def amplitude(self, energy: npt.ArrayLike) -> FloatArray:
        r"""Deflection :math:`\phi_{max} \ge 0` at which the profile stores ``energy``: :math:`V(\phi_{max}) = E` (eq. (17)).

        Vectorised Newton's method (:math:`V' = \tau > 0`) inside a bracket found by doubling, with
        bisection where a Newton step leaves the bracket; converged to a relative step of 1e-15.
        """
        energies = np.asarray(energy, dtype=np.float64)
        positive = energies > 0.0
        target = np.where(positive, energies, 1.0)
        high = np.ones_like(target)
        for _ in range(_AMPLITUDE_DOUBLINGS):
            short = np.asarray(self.potential(high)) < target
            if not np.any(short):
                break
            high = np.where(short, 2.0 * high, high)
        else:
            worst = float(np.max(np.where(short, target, -np.inf)))
            raise ValueError(f"{self.name}: no deflection stores an energy of {worst!r} J")
        low = np.zeros_like(target)
        amplitude = 0.5 * high
        for _ in range(100):
            residual = np.asarray(self.potential(amplitude)) - target
            low = np.where(residual < 0.0, amplitude, low)
            high = np.where(residual > 0.0, amplitude, high)
            step = residual / np.maximum(np.asarray(self.torque(amplitude)), 1e-300)
            candidate = amplitude - step
            candidate = np.where((candidate <= low) | (candidate >= high), 0.5 * (low + high), candidate)
            if np.all(np.abs(candidate - amplitude) <= 1e-15 * np.maximum(amplitude, 1e-300)):
                amplitude = candidate
                break
            amplitude = candidate
        return np.where(positive, amplitude, 0.0)


@dataclass(frozen=True)
class PowerSpring(SpringProfile):
    r"""The profile :math:`\tau(\phi) = c\,\phi^n` for an odd exponent :math:`n` (linear, cubic, quintic...)."""

    coefficient: float
    """Spring constant :math:`c` in N m/rad^n, ``> 0``."""
    exponent: int = 1
    """Odd positive exponent :math:`n`: 1 linear, 3 cubic, 5 quintic."""

    def __post_init__(self) -> None:
        """Validate the constant and the exponent."""
        object.__setattr__(self, "coefficient", validation.positive("coefficient", self.coefficient))
        if (
            isinstance(self.exponent, bool)
            or not isinstance(self.exponent, int | np.integer)
            or self.exponent < 1
            or self.exponent % 2 == 0
        ):
            raise ValueError(f"exponent must be an odd positive integer (1, 3, 5, ...), got {self.exponent!r}")
        object.__setattr__(self, "exponent", int(self.exponent))

    @property
    def name(self) -> str:  # type: ignore[override]
        """A readable description, e.g. ``'8 phi^3'``."""
        return f"{self.coefficient:g} phi" if self.exponent == 1 else f"{self.coefficient:g} phi^{self.exponent}"

    def torque(self, deflection: npt.ArrayLike) -> FloatArray:
        r""":math:`c\phi^n`."""
        phi = deflection if isinstance(deflection, float) else np.asarray(deflection, dtype=np.float64)
        return self.coefficient * numerics.integer_power(phi, self.exponent)  # same bits on every machine

    def potential(self, deflection: npt.ArrayLike) -> FloatArray:
        r""":math:`c\phi^{n+1}/(n+1)`."""
        n = self.exponent
        phi = deflection if isinstance(deflection, float) else np.asarray(deflection, dtype=np.float64)
        return self.coefficient * numerics.integer_power(phi, n + 1) / (n + 1)  # same bits for floats and arrays

    def stiffness(self, deflection: npt.ArrayLike) -> FloatArray:
        r""":math:`n c\phi^{n-1}`."""
        n = self.exponent
        phi = np.asarray(deflection, dtype=np.float64)
        return n * self.coefficient * numerics.integer_power(phi, n - 1) if n > 1 else np.full_like(phi, self.coefficient)

    def amplitude(self, energy: npt.ArrayLike) -> FloatArray:
        """Closed form :math:`((n+1)E/c)^{1/(n+1)}`."""
        n = self.exponent
        energies = np.maximum(np.asarray(energy, dtype=np.float64), 0.0)
        scaled = (n + 1) * energies / self.coefficient
        if n == 1:
            return np.sqrt(scaled)
        if n == 3:
            return np.sqrt(np.sqrt(scaled))
        # A float's ``**`` is C's pow, an array's NumPy's vectorised power, and they differ in the last bit
        # on some machines (AVX-512): the same array operation for a float as for an array.
        return (np.atleast_1d(scaled) ** (1.0 / (n + 1))).reshape(np.shape(scaled))[()]


def linear_spring(k: float) -> PowerSpring:
    r"""The linear profile :math:`k\phi` (N m/rad)."""
    return PowerSpring(k, 1)


def cubic_spring(c: float) -> PowerSpring:
    r"""The pure cubic profile :math:`c\phi^3` (N m/rad^3), as in Sect. 4.4 of seed 001."""
    return PowerSpring(c, 3)


@dataclass(frozen=True)
class CallableSpring(SpringProfile):
    """A user-supplied profile given by a vectorised function ``torque(phi)``.

    Two profiles are equal (and hash alike) when they hold the same functions (compared by identity,
    as Python compares functions) and the same label.

    ``potential`` and ``stiffness`` may be supplied too; otherwise the potential is integrated by
    adaptive quadrature and the stiffness by a central difference. The profile must be odd,
    strictly increasing and continuously differentiable; :func:`validate_spring_pair` checks this
    on a grid.
    """

    torque_function: Callable[[FloatArray], npt.ArrayLike]
    """``phi -> tau(phi)``, accepting and returning NumPy arrays."""
    potential_function: Callable[[FloatArray], npt.ArrayLike] | None = None
    """Optional ``phi -> int_0^phi tau``."""
    stiffness_function: Callable[[FloatArray], npt.ArrayLike] | None = None
    """Optional ``phi -> dtau/dphi``."""
    label: str = "callable"
    """Name used in messages and reports."""

    def __post_init__(self) -> None:
        """Check that the torque function is callable."""
        if not callable(self.torque_function):
            raise ValueError(f"torque_function must be callable, got {self.torque_function!r}")

    @property
    def name(self) -> str:  # type: ignore[override]
        """The label given at construction."""
        return self.label

    def torque(self, deflection: npt.ArrayLike) -> FloatArray:
        """The user's torque function."""
        phi = np.asarray(deflection, dtype=np.float64)
        return np.asarray(self.torque_function(phi), dtype=np.float64).reshape(phi.shape)

    def potential(self, deflection: npt.ArrayLike) -> FloatArray:
        """The user's potential, or adaptive quadrature of the torque."""
        phi = np.asarray(deflection, dtype=np.float64)
        if self.potential_function is not None:
            return np.asarray(self.potential_function(phi), dtype=np.float64).reshape(phi.shape)
        flat = phi.reshape(-1)
        values = np.array(
            [integrate.quad(lambda x: float(self.torque(x)), 0.0, x1, epsabs=0.0, epsrel=1e-13, limit=200)[0] for x1 in flat]
        )
        return values.reshape(phi.shape)

    def stiffness(self, deflection: npt.ArrayLike) -> FloatArray:
        """The user's stiffness, or a central difference of the torque."""
        phi = np.asarray(deflection, dtype=np.float64)
        if self.stiffness_function is not None:
            return np.asarray(self.stiffness_function(phi), dtype=np.float64).reshape(phi.shape)
        step = 6e-6 * np.maximum(1.0, np.abs(phi))
        return (self.torque(phi + step) - self.torque(phi - step)) / (2.0 * step)


def as_spring(profile: SpringProfile | Callable[[FloatArray], npt.ArrayLike], label: str) -> SpringProfile:
    """Accept a :class:`SpringProfile` or a bare torque function."""
    if isinstance(profile, SpringProfile):
        return profile
    if callable(profile):
        return CallableSpring(profile, label=label)
    raise ValueError(f"{label} must be a SpringProfile or a callable phi -> torque, got {profile!r}")


def validate_spring_pair(soft: SpringProfile, stiff: SpringProfile, check_range: float = 10.0, points: int = 2001) -> None:
    r"""Raise ``ValueError`` unless the pair satisfies the assumptions of seed 001, Sect. 2.

    Both profiles odd and strictly increasing, and :math:`\tau_1(\phi) < \tau_2(\phi)` for
    :math:`\phi > 0`. Two power springs with the same exponent are checked exactly
    (:math:`c_1 < c_2`); any other pair on a grid of ``points`` deflections in
    ``(0, check_range]`` rad (a check, not a proof, for general functions).
    """
    if isinstance(soft, PowerSpring) and isinstance(stiff, PowerSpring) and soft.exponent == stiff.exponent:
        if not soft.coefficient < stiff.coefficient:
            raise ValueError(
                "the soft profile must be softer than the stiff one (tau_1(phi) < tau_2(phi) for phi > 0): "
                f"need soft constant < stiff constant, got {soft.coefficient:g} >= {stiff.coefficient:g}"
            )
        return
    check_range = validation.positive("check_range", check_range)
    grid = np.linspace(0.0, check_range, points)[1:]
    both = np.concatenate([-grid[::-1], [0.0], grid])
    for role, profile in (("soft", soft), ("stiff", stiff)):
        try:
            values = profile.torque(both)
        except Exception as error:  # a user function that fails on arrays
            raise ValueError(
                f"the {role} profile {profile.name!r} could not be evaluated on an array of deflections: {error}"
            ) from error
        if not np.all(np.isfinite(values)):
            raise ValueError(f"the {role} profile {profile.name!r} is not finite on [-{check_range:g}, {check_range:g}] rad")
        positive_side = values[points:]
        negative_side = values[: points - 1][::-1]
        scale = np.maximum(np.abs(positive_side), 1e-300)
        if abs(values[points - 1]) > 0.0 or np.any(np.abs(positive_side + negative_side) > 1e-9 * scale):
            raise ValueError(f"the {role} profile {profile.name!r} must be odd: tau(-phi) = -tau(phi)")
        if np.any(np.diff(values) <= 0.0):
            raise ValueError(f"the {role} profile {profile.name!r} must be strictly increasing in phi")
    if np.any(soft.torque(grid) >= stiff.torque(grid)):
        raise ValueError("the soft profile must be softer than the stiff one: tau_1(phi) < tau_2(phi) for every phi > 0")


ExactKind = Literal["linear", "cubic"] | None


@dataclass(frozen=True)
class VariableStiffnessJoint:
    """Physical parameters of the VSA joint of seed 001 (SI units); defaults are its linear springs.

    Joints compare and hash by value (inertia, profiles, tolerance), so a solution cached for one joint
    is found again for an equal joint built later (another environment, the same preset).
    """

    inertia: float = 1.0
    """Link inertia :math:`M` in kg m^2, ``> 0``."""
    soft: SpringProfile = field(default_factory=lambda: linear_spring(2.0))
    """Soft profile :math:`\\tau_1`, selected by ``u = -1``."""
    stiff: SpringProfile = field(default_factory=lambda: linear_spring(8.0))
    """Stiff profile :math:`\\tau_2`, selected by ``u = +1``."""
    rtol: float = 1e-10
    """Relative tolerance of the integrator used for profiles without an exact solution."""

    def __post_init__(self) -> None:
        """Validate the inertia, the profiles and the tolerance."""
        object.__setattr__(self, "inertia", validation.positive("inertia", self.inertia))
        object.__setattr__(self, "soft", as_spring(self.soft, "soft"))
        object.__setattr__(self, "stiff", as_spring(self.stiff, "stiff"))
        rtol = validation.positive("rtol", self.rtol)
        if not 1e-14 <= rtol <= 1e-2:
            raise ValueError(f"rtol must lie in [1e-14, 1e-2], got {rtol!r}")
        object.__setattr__(self, "rtol", rtol)
        validate_spring_pair(self.soft, self.stiff)

    @property
    def exact_kind(self) -> ExactKind:
        """``'linear'`` or ``'cubic'`` when constant-``u`` motion has a closed form, else ``None``."""
        soft, stiff = self.soft, self.stiff
        if isinstance(soft, PowerSpring) and isinstance(stiff, PowerSpring) and soft.exponent == stiff.exponent:
            return {1: "linear", 3: "cubic"}.get(soft.exponent)  # type: ignore[return-value]
        return None

    def perturbed(self, inertia: float, soft: float, stiff: float) -> VariableStiffnessJoint:
        """The joint with its inertia and its two spring constants multiplied by these factors (two power springs).

        The plant of a mismatched episode, or a corner of the box of plants; the profiles stay power springs.
        """
        soft_profile, stiff_profile = self.soft, self.stiff
        if not (isinstance(soft_profile, PowerSpring) and isinstance(stiff_profile, PowerSpring)):
            raise ValueError("only a joint of two power springs has spring constants to perturb")
        return replace(
            self,
            inertia=self.inertia * inertia,
            soft=replace(soft_profile, coefficient=soft_profile.coefficient * soft),
            stiff=replace(stiff_profile, coefficient=stiff_profile.coefficient * stiff),
        )

    def peak_rate(self, energy: Any) -> Any:
        r"""The rate :math:`\sqrt{2E/M}` in rad/s at which the energy ``E`` (J; floats or arrays) is all kinetic."""
        return sqrt(2.0 * energy / self.inertia)

    # ------------------------------------------------------------------ torque and energy (eq. (1), (15))
    def torque(self, deflection: npt.ArrayLike, u: npt.ArrayLike) -> FloatArray:
        r"""Joint torque :math:`\tau_J(\phi, u)` of eq. (1)."""
        u = np.asarray(u, dtype=np.float64)
        return 0.5 * (1.0 + u) * self.stiff.torque(deflection) + 0.5 * (1.0 - u) * self.soft.torque(deflection)

    def potential(self, deflection: npt.ArrayLike, u: npt.ArrayLike) -> FloatArray:
        r"""Energy stored in the blended spring, :math:`\int_0^\phi \tau_J(\xi, u)d\xi`."""
        u = np.asarray(u, dtype=np.float64)
        return 0.5 * (1.0 + u) * self.stiff.potential(deflection) + 0.5 * (1.0 - u) * self.soft.potential(deflection)

    def stiffness(self, deflection: npt.ArrayLike, u: npt.ArrayLike) -> FloatArray:
        r"""Instantaneous stiffness :math:`\partial\tau_J/\partial\phi` (the spring of the costate, eq. (10))."""
        u = np.asarray(u, dtype=np.float64)
        return 0.5 * (1.0 + u) * self.stiff.stiffness(deflection) + 0.5 * (1.0 - u) * self.soft.stiffness(deflection)

    def energy(self, state: npt.ArrayLike, u: npt.ArrayLike) -> FloatArray:
        """Total energy of eq. (15) for states ``(..., 2)`` under the profile selected by ``u``."""
        state = np.asarray(state, dtype=np.float64)
        return 0.5 * self.inertia * state[..., 1] ** 2 + self.potential(state[..., 0], u)

    def blended_constant(self, u):  # type: ignore[no-untyped-def]
        """Constant of the blended power spring ``((1+u) c_2 + (1-u) c_1) / 2`` (exact kinds only)."""
        if self.exact_kind is None:
            raise ValueError("blended_constant is defined only for two power springs of the same exponent")
        return 0.5 * (1.0 + u) * self.stiff.coefficient + 0.5 * (1.0 - u) * self.soft.coefficient  # type: ignore[attr-defined,operator]

    # ------------------------------------------------------------------ propagation at constant u
    def propagate(self, state: npt.ArrayLike, u: npt.ArrayLike, duration: npt.ArrayLike) -> FloatArray:
        """Advance states ``(..., 2)`` by ``duration`` (``>= 0``) under constant inputs ``u``.

        Exact for linear and pure cubic pairs (``duration`` may then be an array broadcast against
        the states); otherwise integrated with DOP853 at :attr:`rtol` (``duration`` a scalar).
        """
        state = np.asarray(state, dtype=np.float64)
        duration_array = np.asarray(duration, dtype=np.float64)
        if np.any(duration_array < 0.0) or not np.all(np.isfinite(duration_array)):
            raise ValueError("duration must be finite and >= 0")
        if self.exact_kind is None:
            if duration_array.ndim != 0:
                raise ValueError("general profiles are integrated over one scalar duration at a time")
            return self._integrate(state, np.asarray(u, dtype=np.float64), float(duration_array))
        phi, rate = self.propagate_components(state[..., 0], state[..., 1], np.asarray(u, dtype=np.float64), duration_array)
        return np.stack(np.broadcast_arrays(phi, rate), axis=-1)

    def propagate_components(self, deflection, rate, u, duration):  # type: ignore[no-untyped-def]
        """:meth:`propagate` on separate deflections and rates, for the exact kinds.

        Written with arithmetic only, so it runs on Python floats (the single environment, at
        scalar speed) as well as on NumPy arrays (the vector environment and the solvers).
        """
        kind = self.exact_kind
        if kind == "linear":
            return harmonic_step(deflection, rate, self.blended_constant(u) / self.inertia, duration)
        if kind == "cubic":
            return quartic_step(deflection, rate, self.blended_constant(u) / self.inertia, duration)
        result = self._integrate(np.stack([deflection, rate], axis=-1), np.asarray(u, dtype=np.float64), float(duration))
        return result[..., 0], result[..., 1]

    def step(self, state: npt.ArrayLike, u: npt.ArrayLike, dt: float) -> FloatArray:
        """One environment step: :meth:`propagate` over ``dt``."""
        return self.propagate(state, u, dt)

    def propagate_disturbed(self, deflection, rate, u, duration, torque):  # type: ignore[no-untyped-def]
        r"""Advance under constant ``u`` and a constant extra torque ``torque`` (N m) on the link.

        The link obeys :math:`M\ddot q = \tau_J(\phi, u) + \tau_d`, so
        :math:`M\ddot\phi = -\tau_J(\phi, u) - \tau_d`. For two linear springs the constant torque
        only shifts the equilibrium to :math:`\phi_e = -\tau_d/k_u` (:math:`k_u` the blended constant),
        and the step stays exact: the harmonic step of :math:`\phi - \phi_e` (floats or arrays, the
        same operations on both). For any other pair -- the pure cubic springs included, whose
        Jacobi-function solution does not hold with an offset torque -- the step is **integrated**
        with DOP853 at :attr:`rtol`, one state at a time (floats in, floats out).
        """
        if self.exact_kind == "linear":
            return power_spring_step(
                "linear",
                deflection,
                rate,
                u,
                duration,
                self.soft.coefficient,
                self.stiff.coefficient,
                self.inertia,
                torque,  # type: ignore[attr-defined]
            )
        state = self._integrate(
            np.array([deflection, rate], dtype=np.float64), np.asarray(u, dtype=np.float64), float(duration), torque
        )
        return float(state[0]), float(state[1])

    def _integrate(self, state: FloatArray, u: FloatArray, duration: float, torque: float = 0.0) -> FloatArray:
        if duration == 0.0:
            return state.copy()
        flat_state = state.reshape(-1, 2)
        flat_u = np.broadcast_to(u, state.shape[:-1]).reshape(-1)
        count = flat_state.shape[0]

        def rhs(_t: float, y: FloatArray) -> FloatArray:
            y = y.reshape(count, 2)
            spring = self.torque(y[:, 0], flat_u)
            if torque != 0.0:
                spring = spring + torque
            return np.stack([y[:, 1], -spring / self.inertia], axis=1).reshape(-1)

        scale = max(float(np.max(np.abs(flat_state))), 1e-3)
        solution = integrate.solve_ivp(
            rhs, (0.0, duration), flat_state.reshape(-1), method="DOP853", rtol=self.rtol, atol=self.rtol * scale
        )
        if not solution.success:
            raise RuntimeError(f"the integrator failed: {solution.message}")
        return solution.y[:, -1].reshape(state.shape)


def preset_joint(
    spring: str = "linear",
    k_soft: float | None = None,
    k_stiff: float | None = None,
    inertia: float = 1.0,
    rtol: float = 1e-10,
) -> VariableStiffnessJoint:
    """The joint of Sect. 4.4 of seed 001: ``'linear'`` (k = 2, 8 Nm/rad) or ``'cubic'`` (c = 4, 16 Nm/rad^3).

    ``k_soft`` and ``k_stiff`` override the preset's constants (:data:`SPRING_PRESETS`).
    """
    if spring not in SPRING_PRESETS:
        raise ValueError(f"spring must be one of {sorted(SPRING_PRESETS)}, got {spring!r}")
    soft_default, stiff_default = SPRING_PRESETS[spring]
    make = linear_spring if spring == "linear" else cubic_spring
    soft = make(validation.positive("k_soft", soft_default if k_soft is None else k_soft))
    stiff = make(validation.positive("k_stiff", stiff_default if k_stiff is None else k_stiff))
    return VariableStiffnessJoint(inertia=validation.positive("inertia", inertia), soft=soft, stiff=stiff, rtol=rtol)
