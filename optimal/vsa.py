r"""Optimal energy pumping in the VSA of seed 001: the indirect method of Sect. 4, certified.

The problem (Sect. 4.4 of seed 001): the joint :math:`M\ddot\phi = -\tau_J(\phi, u)` of
:class:`envs.models.vsa.VariableStiffnessJoint`, from :math:`(\phi(0), \dot\phi(0))`, with
:math:`u(t) \in [-1, 1]`; maximise :math:`|\phi(T)|` at a fixed final time (``objective="deflection"``,
the potential energy in a fixed profile) or :math:`|\dot q(T)| = |\dot\phi(T)|` (``"link_velocity"``,
the throwing task the paper names in its abstract).

The method
----------
Pontryagin's principle gives the bang-bang law :math:`u^* = -\mathrm{sgn}(\lambda_2^* x_1^*)`
(eq. (13)); the costate is written along the deflection, arc by arc, with :math:`I`, :math:`C` and
:math:`\Delta` of eq. (26)-(29) (:mod:`optimal.vsa_costate`). An extremal is fixed by the initial
costate direction, which this module parameterises by the Prüfer angle

.. math::

    \psi_0 = \operatorname{atan2}\bigl(\lambda_2(0),\ t_s\lambda_1(0)\bigr), \qquad
    \dot\psi = t_s\,\frac{\lambda_1^2 + \partial_\phi\tau_J\,\lambda_2^2/M}{\lambda_2^2 + t_s^2\lambda_1^2} > 0

(:math:`t_s` a fixed time scale, :math:`\lambda_1 = \dot\lambda_2`). This is the paper's pair
:math:`(\mathrm{sgn}\,\lambda'_{20},\ r(0))` on one circle, with :math:`\lambda'_{20} = 0` (the
limit :math:`r \to \pm\infty`) included. :math:`\psi` increases along every extremal (Sturm), so
the zeros of :math:`\lambda_2` are where :math:`\psi` crosses a multiple of :math:`\pi`: the
:math:`L`-th zero depends continuously on :math:`\psi_0`, and ``label = L`` names it across the
whole family.

Walking an extremal (:class:`_ExtremalWalk`, vectorised over many :math:`\psi_0`) visits, per
half-swing between turning points, at most three events (eq. (30)-(40)):

* the zero of :math:`\lambda_2` at :math:`I(\bar x^*) = -r` (30), if it lies ahead: a switching,
  with the jumps (32), (37), (38);
* the zero crossing :math:`\bar x = 0`: a switching (:math:`x_1` changes sign, :math:`\lambda_2`
  does not), with (33)-(35);
* the turning point :math:`\bar x = \pm1`: :math:`r \to -r \mp \Delta` (29) if
  :math:`\lambda'_{20} \ne 0`; a switching with (39)-(40) if :math:`\lambda'_{20} = 0`.

The time between events is eq. (18) in closed form (:meth:`ArcKernel.phase`).

Candidates (Sect. 4.4): the terminal condition of (11)-(12) is :math:`\lambda_2(T) = 0`,
:math:`\lambda_1(T) = \mp1` for the deflection, so a candidate end point is a zero of
:math:`\lambda_2` that is left by a soft arc (:math:`\lambda_1(T) = -\mathrm{sgn}\,\phi(T)` makes
:math:`u = -1` just before :math:`T`); for the link velocity, :math:`\lambda_1(T) = 0` and
:math:`\mathrm{sgn}\,\lambda_2(T) = \mathrm{sgn}\,\dot\phi(T)`, i.e. a zero of
:math:`a + bC(\bar x)` of (28). Each candidate ``label`` traces a continuous curve
:math:`(t_L(\psi_0), \phi_L(\psi_0))`; for a final time :math:`T` the solver brackets every root of
:math:`t_L(\psi_0) = T` on a grid of :math:`\psi_0` (refined at the folds of :math:`t_L`, where two
roots could hide between nodes), pins the promising ones down by regula falsi, and returns the
candidate with the largest objective. Every answer is re-simulated with the shared model
(``VariableStiffnessJoint.propagate``), the certificate the result carries.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from envs.models import validation
from envs.models.vsa import (
    DEFAULT_INITIAL_STATE,
    SPRING_PRESETS,
    PowerSpring,
    SpringProfile,
    VariableStiffnessJoint,
    preset_joint,
)
from optimal.vsa_costate import ArcKernel, arc_costate, kernel_for

FloatArray = npt.NDArray[np.float64]
Objective = Literal["deflection", "link_velocity"]

__all__ = [
    "ENERGY_LIMIT",
    "MAX_GRID_POINTS",
    "PRESETS",
    "ArcRecord",
    "IndirectSolver",
    "PumpingCurve",
    "PumpingProblem",
    "PumpingSolution",
    "optimal_curve",
    "preset_joint",
    "solve_indirect",
]

PRESETS = SPRING_PRESETS
"""The presets of Sect. 4.4 (:data:`envs.models.vsa.SPRING_PRESETS`), by their old name."""

_ZERO, _CROSS, _TURN = 0, 1, 2

_PHASE_RESOLUTION = 1e-13
"""A zero of lambda_2 closer than this fraction of a quarter period to a turning point is taken at the turning point."""

MAX_GRID_POINTS = 65536
"""Upper bound of ``grid_points``: the candidate table holds (labels x nodes) entries, and 2^16 nodes are already
256 times the default (the answers agree with the default to 1e-13 long before)."""

ENERGY_LIMIT = 1e30
"""An extremal whose energy passes this multiple of the initial energy is stopped. For power springs with an
exponent above 1 pumping blows up in finite time (each cycle multiplies the energy by c_2/c_1 while the period
shrinks like E^(-(n-1)/(2(n+1)))): for the cubic preset at about 5.6 s. Reaching the limit before T means the
stored energy is unbounded at T, and the solver says so."""


@dataclass(frozen=True)
class PumpingProblem:
    r"""Maximise :math:`|\phi(T)|` or :math:`|\dot\phi(T)|` of the VSA joint at a fixed final time."""

    joint: VariableStiffnessJoint
    """Inertia and the two profiles (validated by the model: odd, increasing, soft < stiff)."""
    final_time: float
    """:math:`T` in s, ``> 0``."""
    initial_state: tuple[float, float] = DEFAULT_INITIAL_STATE
    r""":math:`(\phi(0), \dot\phi(0))` in rad and rad/s, not both zero."""
    objective: Objective = "deflection"
    """``'deflection'`` (stored energy, Sect. 4.4) or ``'link_velocity'`` (throwing)."""

    def __post_init__(self) -> None:
        """Validate the final time, the initial state and the objective."""
        if not isinstance(self.joint, VariableStiffnessJoint):
            raise ValueError(f"joint must be a VariableStiffnessJoint, got {self.joint!r}")
        object.__setattr__(self, "final_time", validation.positive("final_time", self.final_time))
        state = validation.finite_vector("initial_state", self.initial_state, 2)
        if np.all(state == 0.0):
            raise ValueError(
                "initial_state must not be (0, 0): at rest at zero deflection the spring exerts no torque "
                "whatever its stiffness, so no energy can be pumped"
            )
        energy = float(self.joint.energy(state, -1.0))
        if not (math.isfinite(energy) and energy > 0.0):
            raise ValueError(
                f"initial_state {tuple(state.tolist())} carries no usable energy (E = {energy!r} J under the soft profile): "
                "at rest at zero deflection, or so close to it that the energy underflows"
            )
        object.__setattr__(self, "initial_state", (float(state[0]), float(state[1])))
        if self.objective not in ("deflection", "link_velocity"):
            raise ValueError(f"objective must be 'deflection' or 'link_velocity', got {self.objective!r}")


# ---------------------------------------------------------------------- the two profiles of one joint
class _Profiles:
    """Kernels, potentials and amplitudes of the soft (``u = -1``) and stiff (``u = +1``) profiles, selected by ``u``."""

    def __init__(self, joint: VariableStiffnessJoint) -> None:
        self.joint = joint
        self.inertia = joint.inertia
        self.profiles = (joint.soft, joint.stiff)
        self.kernels: tuple[ArcKernel, ArcKernel] = (kernel_for(joint.soft), kernel_for(joint.stiff))
        soft, stiff = joint.soft, joint.stiff
        # Two power profiles of one exponent share every normalised function.
        self.shared = isinstance(soft, PowerSpring) and isinstance(stiff, PowerSpring) and soft.exponent == stiff.exponent

    def kernel_call(self, name: str, u: FloatArray, *args: FloatArray) -> FloatArray:
        """``kernel.name(*args)`` with the kernel of the profile selected by ``u`` (elementwise)."""
        if self.shared:
            return getattr(self.kernels[0], name)(*args)
        shape = np.broadcast_shapes(u.shape, *(np.shape(a) for a in args))
        u = np.broadcast_to(u, shape)
        outputs: list[FloatArray] | None = None
        for index, mask in ((0, u < 0.0), (1, u > 0.0)):
            if np.any(mask):
                result = getattr(self.kernels[index], name)(*(np.broadcast_to(a, shape)[mask] for a in args))
                parts = result if isinstance(result, tuple) else (result,)
                if outputs is None:
                    outputs = [np.full(shape, np.nan) for _ in parts]
                for output, part in zip(outputs, parts, strict=True):
                    output[mask] = part
        if outputs is None:
            return np.full(shape, np.nan)
        return tuple(outputs) if len(outputs) > 1 else outputs[0]  # type: ignore[return-value]

    def _each(self, method: str, u: FloatArray, values: FloatArray) -> FloatArray:
        u, values = np.broadcast_arrays(u, values)
        out = np.empty(values.shape)
        for index, mask in ((0, u < 0.0), (1, u > 0.0)):
            if np.any(mask):
                out[mask] = getattr(self, method)(self.profiles[index], values[mask])
        return out

    @staticmethod
    def _potential(profile: SpringProfile, deflection: FloatArray) -> FloatArray:
        return np.asarray(profile.potential(deflection), dtype=np.float64)

    @staticmethod
    def _torque(profile: SpringProfile, deflection: FloatArray) -> FloatArray:
        return np.asarray(profile.torque(deflection), dtype=np.float64)

    @staticmethod
    def _amplitude(profile: SpringProfile, energy: FloatArray) -> FloatArray:
        return np.asarray(profile.amplitude(energy), dtype=np.float64)

    def potential(self, u: FloatArray, deflection: FloatArray) -> FloatArray:
        """Potential of the profile selected by ``u``."""
        return self._each("_potential", u, deflection)

    def torque(self, u: FloatArray, deflection: FloatArray) -> FloatArray:
        """Torque of the profile selected by ``u``."""
        return self._each("_torque", u, deflection)

    def amplitude(self, u: FloatArray, energy: FloatArray) -> FloatArray:
        """Amplitude (eq. (17)) of the profile selected by ``u`` at ``energy``."""
        return self._each("_amplitude", u, energy)


# ---------------------------------------------------------------------- walking extremals
@dataclass
class _Candidates:
    """Candidate end points met by a walk, one row per event step: arrays of shape (steps, samples)."""

    label: FloatArray
    time: FloatArray
    deflection: FloatArray
    rate: FloatArray
    valid: npt.NDArray[np.bool_]
    blow_up: FloatArray = field(default_factory=lambda: np.empty(0))
    """Per sample: the time at which the energy passed ``ENERGY_LIMIT`` times the initial energy (inf if never)."""


@dataclass
class _Event:
    """One event of a recorded (single-sample) walk."""

    kind: int
    time: float
    control_before: float
    control_after: float
    deflection: float
    rate: float
    normalised_before: float
    normalised_after: float
    ratio_before: float
    ratio_after: float
    slope_sign: float
    energy_after: float
    amplitude_after: float


class _ExtremalWalk:
    """Walks extremals of the costate along the deflection (eq. (26)-(40)), vectorised over ``psi0``."""

    def __init__(self, profiles: _Profiles, initial_state: tuple[float, float], objective: Objective) -> None:
        self.profiles = profiles
        self.initial_state = initial_state
        self.objective = objective
        self.inertia = profiles.inertia
        soft = -np.ones(1)
        energy = float(profiles.joint.energy(np.array(initial_state), soft)[0])  # eq. (15)
        amplitude = float(profiles.amplitude(soft, np.array([energy]))[0])
        self.time_scale = amplitude / math.sqrt(2.0 * energy / self.inertia)
        """:math:`t_s` of the Prüfer angle: a quarter-period-like time of the soft arc at the initial energy."""

    def _k(self, name: str, u: FloatArray, *args: FloatArray) -> FloatArray:
        return self.profiles.kernel_call(name, u, *args)

    def free_slope_directions(self) -> FloatArray:
        r"""The :math:`\psi_0` at which :math:`\lambda'_{20} = 0` on the first arc, for either first profile.

        From :meth:`start`, :math:`\lambda'_{20} = s\,\mathrm{sgn}(\dot\phi)\mu + p'\lambda_2/2` with
        :math:`\lambda_2 = \sin\psi_0` and :math:`\mu = (\phi_{max}/\dot\phi_{max})\cos\psi_0/t_s`; kept
        where the first profile it assumes is the one selected at that :math:`\psi_0`.
        """
        phi0, rate0 = self.initial_state
        lead = phi0 if phi0 != 0.0 else rate0
        out = []
        for u in (-1.0, 1.0):
            first = np.array([u])
            energy = self.profiles.joint.energy(np.array([phi0, rate0]), first)
            amplitude = self.profiles.amplitude(first, energy)
            peak = np.sqrt(2.0 * energy / self.inertia)
            x = np.clip(phi0 / amplitude, -1.0, 1.0)
            direction = math.copysign(1.0, rate0) if rate0 != 0.0 else -math.copysign(1.0, phi0)
            alpha = float((abs(rate0) / peak * direction * amplitude / peak / self.time_scale)[0])
            beta = float(0.5 * self._k("slope", first, x, amplitude)[0])
            for angle in (math.atan2(-alpha, beta), math.atan2(alpha, -beta)):
                angle %= 2.0 * math.pi
                if -math.copysign(1.0, math.sin(angle) * lead) == u:
                    out.append(angle)
        return np.array(out)

    def start(self, psi0: FloatArray) -> dict[str, Any]:
        r"""Initial arc and its boundary values :math:`(\lambda_{20}, \lambda'_{20})` for each ``psi0``."""
        phi0, rate0 = self.initial_state
        costate = np.sin(psi0)
        scaled_rate0 = np.cos(psi0) / self.time_scale  # lambda_1(0)
        lead = phi0 if phi0 != 0.0 else rate0  # sign of x_1 just after t = 0
        u = -np.sign(costate * lead)
        u = np.where(u == 0.0, -1.0, u)
        energy = self.profiles.joint.energy(np.array([phi0, rate0]), u)
        amplitude = self.profiles.amplitude(u, energy)
        speed = np.sqrt(2.0 * energy / self.inertia)
        x = np.clip(phi0 / amplitude, -1.0, 1.0)
        direction = np.full_like(psi0, math.copysign(1.0, rate0) if rate0 != 0.0 else -math.copysign(1.0, phi0))
        mu = amplitude / speed * scaled_rate0
        offset, slope = self._arc_costate(u, x, direction, costate, mu, amplitude)
        fraction = np.full_like(psi0, abs(rate0)) / speed  # s = |phi_dot| / phi_dot_max
        return {
            "u": u,
            "energy": energy,
            "amplitude": amplitude,
            "speed": speed,
            "x": x,
            "direction": direction,
            "offset": offset,
            "slope": slope,
            "fraction": fraction,
            "phase": self._k("phase_at", u, x, fraction, amplitude),
            "time": np.zeros_like(psi0),
            "zero_done": np.zeros(psi0.shape, dtype=bool),
            "label2": np.floor(psi0 / math.pi) + 1.0,
            "label1": np.floor(psi0 / math.pi - 0.5) + 1.0,
        }

    def _arc_costate(self, u, x, direction, costate, mu, amplitude):  # type: ignore[no-untyped-def]
        if self.profiles.shared:
            return arc_costate(self.profiles.kernels[0], x, direction, costate, mu, amplitude)
        offset, slope = np.empty_like(x), np.empty_like(x)
        for index, mask in ((0, u < 0.0), (1, u > 0.0)):
            if np.any(mask):
                offset[mask], slope[mask] = arc_costate(
                    self.profiles.kernels[index], x[mask], direction[mask], costate[mask], mu[mask], amplitude[mask]
                )
        return offset, slope

    def run(
        self,
        psi0: npt.ArrayLike,
        horizon: float,
        *,
        stop_label: FloatArray | None = None,
        record: bool = False,
        max_steps: int = 100_000,
        extra_labels: FloatArray | None = None,
    ) -> tuple[_Candidates, list[_Event]]:
        r"""Walk every extremal past ``horizon`` (see below), or until candidate ``stop_label``; return the candidates met.

        The position on an arc is carried as the pair :math:`(\bar x, s)` with
        :math:`s = |\dot\phi|/\dot\phi_{max}`, and events are ordered by the phase :math:`\Theta` of
        eq. (18), so that a zero of :math:`\lambda_2` next to a turning point (the limit
        :math:`\lambda'_{20} \to 0`, on either side of it) is placed as accurately as elsewhere.
        """
        psi0 = np.atleast_1d(np.asarray(psi0, dtype=np.float64))
        horizon = float(horizon)
        s = self.start(psi0)
        u, energy, amplitude, peak = s["u"], s["energy"], s["amplitude"], s["speed"]
        x, fraction, direction, offset, slope, phase = (
            s["x"],
            s["fraction"],
            s["direction"],
            s["offset"],
            s["slope"],
            s["phase"],
        )
        time, zero_done, label2, label1 = s["time"], s["zero_done"], s["label2"], s["label1"]
        throwing = self.objective == "link_velocity"
        rows: dict[str, list[FloatArray]] = {"label": [], "time": [], "deflection": [], "rate": [], "valid": []}
        events: list[_Event] = []
        # Without stop_label, every sample walks past the horizon until it has met every label that any sample
        # meets before the horizon: a root of t_L = T between two samples needs t_L on both sides, one beyond T.
        needed = -np.inf
        extra_time = 40.0 * self.time_scale
        limit = ENERGY_LIMIT * energy
        blow_up = np.full(psi0.shape, np.inf)
        label_at_horizon = np.full(psi0.shape, np.inf)
        for _ in range(max_steps):
            exploded = ~(energy < limit)
            blow_up = np.where(exploded & np.isinf(blow_up), time, blow_up)
            label = label1 if throwing else label2
            if stop_label is not None:
                active = (label <= stop_label) & (time < horizon) & ~exploded
            else:
                # once an extremal's energy has passed the limit at t_b < horizon, every final time after t_b is
                # refused (solve, curve): walk the others only as far as t_b
                reach = min(horizon, float(np.min(blow_up)))
                if rows["label"]:
                    early = np.array(rows["time"][-1]) <= reach
                    if np.any(early & np.isfinite(rows["label"][-1])):
                        needed = max(needed, float(np.nanmax(np.where(early, rows["label"][-1], np.nan))))
                # ... but at most three labels past a sample's own last one before the horizon: neighbouring samples
                # differ by a few labels at T, while a sample close to blowing up meets hundreds
                label_at_horizon = np.where((time >= reach) & np.isinf(label_at_horizon), label, label_at_horizon)
                wanted = np.minimum(needed, label_at_horizon + 2.0)
                if extra_labels is not None:
                    wanted = wanted + extra_labels
                active = ((time < reach) | (label <= wanted)) & (time < 4.0 * reach + extra_time) & ~exploded
            if not np.any(active):
                break
            scale = np.maximum(np.abs(offset), np.abs(slope))
            scale = np.where(scale > 0.0, scale, 1.0)
            offset, slope = offset / scale, slope / scale
            has_slope = slope != 0.0
            # eq. (30): the zero of lambda_2 on this half-swing, I(x*) = -r
            ratio = np.where(has_slope, offset / np.where(has_slope, slope, 1.0), np.inf)
            look = active & has_slope & ~zero_done
            zero, zero_speed, zero_phase = np.zeros_like(x), np.zeros_like(x), np.zeros_like(x)
            if np.any(look):
                zero[look], zero_speed[look] = self._k("integral_inverse_at", u[look], -ratio[look], amplitude[look])
                zero_phase[look] = self._k("phase_at", u[look], zero[look], zero_speed[look], amplitude[look])
            quarter = self._k("quarter", u, amplitude)
            # distances along the motion in units of phase (eq. (18)): precise next to the turning points too
            ahead = look & (direction * (zero_phase - phase) > 0.0)
            # a zero closer to the turning point ahead than the phase can resolve is a switching at the turning point
            resolution = _PHASE_RESOLUTION * quarter
            near_end = ahead & (direction * zero_phase >= quarter - resolution)
            ahead &= ~near_end
            distance_zero = np.where(ahead, direction * (zero_phase - phase), np.inf)
            distance_cross = np.where(direction * x < 0.0, -direction * phase, np.inf)
            distance_turn = quarter - direction * phase
            kind = np.where(
                (distance_zero <= distance_cross) & (distance_zero <= distance_turn),
                _ZERO,
                np.where(distance_cross <= distance_turn, _CROSS, _TURN),
            )
            target = np.where(kind == _ZERO, zero, np.where(kind == _CROSS, 0.0, direction))
            target_speed = np.where(kind == _ZERO, zero_speed, np.where(kind == _CROSS, 1.0, 0.0))
            target_phase = np.where(kind == _ZERO, zero_phase, np.where(kind == _CROSS, 0.0, direction * quarter))
            arc_time = amplitude / peak
            event_time = time + arc_time * direction * (target_phase - phase)
            if throwing:
                self._link_velocity_candidates(
                    rows, active, u, x, fraction, target, target_speed, kind, direction, offset, slope, ratio, has_slope,
                    amplitude, peak, phase, time, arc_time, label1,
                )  # fmt: skip
            # ---------------------------------------------------- the events
            u_after = u.copy()
            new_energy, new_amplitude = energy.copy(), amplitude.copy()
            new_x, new_fraction, new_direction = target.copy(), target_speed.copy(), direction.copy()
            new_offset, new_slope = offset.copy(), slope.copy()
            new_phase = target_phase.copy()
            new_zero_done = zero_done.copy()
            flip_now = kind == _TURN
            is_zero = active & (kind == _ZERO)
            is_cross = active & (kind == _CROSS)
            is_turn = active & (kind == _TURN)
            # after the jump (29) the next half-swing's zero may sit just after this turning point, unresolved too
            just_after = np.zeros_like(active)
            candidates_after = is_turn & has_slope & ~near_end
            if np.any(candidates_after):
                m = candidates_after
                next_ratio = ratio[m] + direction[m] * self._k("turning_jump", u[m], amplitude[m])
                following, following_speed = self._k("integral_inverse_at", u[m], next_ratio, amplitude[m])
                following_phase = self._k("phase_at", u[m], following, following_speed, amplitude[m])
                just_after[m] = direction[m] * following_phase >= quarter[m] - resolution[m]
            # lambda'_20 = 0: lambda_2 = s lambda_20 vanishes at the turning points; or a zero unresolved from one
            turn_switch = is_turn & (~has_slope | near_end | just_after)
            turn_plain = is_turn & ~turn_switch
            lambda2_zero = is_zero | turn_switch
            if not throwing and np.any(lambda2_zero):
                self._append(
                    rows, lambda2_zero, label2, event_time, target * amplitude, direction * peak * target_speed, u < 0.0
                )
            if np.any(is_zero):
                # interior switching, eq. (32), (37), (38); the kinetic energy E s^2 is continuous
                m = is_zero
                deflection = target[m] * amplitude[m]
                flipped = -u[m]
                energy_after = energy[m] * zero_speed[m] ** 2 + self.profiles.potential(flipped, deflection)
                amplitude_after = self.profiles.amplitude(flipped, energy_after)
                x_after = np.clip(deflection / amplitude_after, -1.0, 1.0)
                speed_after = zero_speed[m] * np.sqrt(energy[m] / energy_after)
                slope_after = amplitude_after / amplitude[m] * energy[m] / energy_after * slope[m]  # (38)
                at_end = speed_after == 0.0
                integral_after = self._k("integral_at", flipped, x_after, np.where(at_end, 1.0, speed_after), amplitude_after)
                offset_after = -slope_after * integral_after  # (37): r = -I
                if np.any(at_end):
                    # within rounding of the turning point (only with the x-based inverses of a general profile): the
                    # limit is a switching at the turning point, eq. (40) for lambda_20 with (38) for lambda'_20
                    ratio_energy = energy_after[at_end] / energy[m][at_end]
                    torque_before = self.profiles.torque(u[m][at_end], deflection[at_end])
                    torque_after = self.profiles.torque(flipped[at_end], deflection[at_end])
                    offset_after[at_end] = -np.sqrt(ratio_energy) * torque_before / torque_after * offset[m][at_end]
                    flip_now[np.flatnonzero(m)[at_end]] = True
                u_after[m], new_energy[m], new_amplitude[m] = flipped, energy_after, amplitude_after
                new_x[m], new_fraction[m] = x_after, speed_after
                new_slope[m], new_offset[m] = slope_after, offset_after
                new_phase[m] = self._k("phase_at", flipped, x_after, speed_after, amplitude_after)
                new_zero_done[m] = ~at_end
            if np.any(is_cross):
                # switching at the zero crossing, eq. (33)-(35): lambda_20 unchanged, lambda'_20 scaled
                m = is_cross
                flipped = -u[m]
                amplitude_after = self.profiles.amplitude(flipped, energy[m])
                new_slope[m] = amplitude_after / amplitude[m] * slope[m]
                u_after[m], new_amplitude[m] = flipped, amplitude_after
            if np.any(turn_plain):
                # turning point without switching, eq. (29)
                m = turn_plain
                delta = self._k("turning_jump", u[m], amplitude[m])
                new_offset[m] = -offset[m] - direction[m] * delta * slope[m]
            if np.any(turn_switch):
                # switching at the turning point when lambda'_20 = 0, eq. (39)-(40)
                m = turn_switch
                flipped = -u[m]
                energy_after = self.profiles.potential(flipped, amplitude[m])
                torque_before = self.profiles.torque(u[m], amplitude[m])
                torque_after = self.profiles.torque(flipped, amplitude[m])
                new_offset[m] = -np.sqrt(energy_after / energy[m]) * torque_before / torque_after * offset[m]
                new_slope[m] = energy[m] / energy_after * slope[m]  # (38) at the same amplitude; 0 stays 0 (39)
                u_after[m], new_energy[m] = flipped, energy_after
                new_phase[m] = direction[m] * self._k("quarter", flipped, amplitude[m])
            new_direction = np.where(flip_now, -direction, direction)
            # a new half-swing starts with its zero to come, unless the switching just taken was that zero (C)
            new_zero_done = np.where(is_turn, just_after, new_zero_done)
            label2 = np.where(lambda2_zero, label2 + 1.0, label2)
            if record and active[0]:
                events.append(
                    _Event(
                        kind=int(kind[0]),
                        time=float(event_time[0]),
                        control_before=float(u[0]),
                        control_after=float(u_after[0]),
                        deflection=float(target[0] * amplitude[0]),
                        rate=float(direction[0] * peak[0] * target_speed[0]),
                        normalised_before=float(target[0]),
                        normalised_after=float(new_x[0]),
                        ratio_before=float(offset[0] / slope[0]) if slope[0] != 0.0 else math.copysign(math.inf, offset[0]),
                        ratio_after=(
                            float(new_offset[0] / new_slope[0])
                            if new_slope[0] != 0.0
                            else math.copysign(math.inf, new_offset[0])
                        ),
                        slope_sign=float(np.sign(slope[0])),
                        energy_after=float(new_energy[0]),
                        amplitude_after=float(new_amplitude[0]),
                    )
                )
            # advance the active samples
            u = np.where(active, u_after, u)
            energy = np.where(active, new_energy, energy)
            amplitude = np.where(active, new_amplitude, amplitude)
            peak = np.sqrt(2.0 * energy / self.inertia)
            x = np.where(active, new_x, x)
            fraction = np.where(active, new_fraction, fraction)
            direction = np.where(active, new_direction, direction)
            offset = np.where(active, new_offset, offset)
            slope = np.where(active, new_slope, slope)
            phase = np.where(active, new_phase, phase)
            zero_done = np.where(active, new_zero_done, zero_done)
            time = np.where(active, event_time, time)
        else:  # a safeguard: the walk stops, the samples still active are marked as not complete
            blow_up = np.where(active & np.isinf(blow_up), time, blow_up)
        candidates = _Candidates(
            **{key: (np.array(value) if value else np.empty((0, psi0.size))) for key, value in rows.items()}  # type: ignore[arg-type]
        )
        candidates.valid = candidates.valid.astype(bool)
        candidates.blow_up = blow_up
        return candidates, events

    @staticmethod
    def _append(rows, mask, label, time, deflection, rate, valid):  # type: ignore[no-untyped-def]
        rows["label"].append(np.where(mask, label, np.nan))
        rows["time"].append(np.where(mask, time, np.nan))
        rows["deflection"].append(np.where(mask, deflection, np.nan))
        rows["rate"].append(np.where(mask, rate, np.nan))
        rows["valid"].append(mask & valid)

    def _link_velocity_candidates(  # type: ignore[no-untyped-def]
        self, rows, active, u, x, fraction, target, target_speed, kind, direction, offset, slope, ratio, has_slope,
        amplitude, peak, phase, time, arc_time, label1,
    ):  # fmt: skip
        r"""Zeros of :math:`\dot\lambda_2` between ``x`` and ``target``: :math:`\lambda_{20} + C\lambda'_{20} = 0` (28).

        :math:`C` is monotone on each side of the origin and the segment never crosses it, so there
        is at most one; with :math:`\lambda'_{20} = 0` the zero sits at the zero crossing.
        """
        side = np.where(x != 0.0, np.sign(x), direction)
        with np.errstate(invalid="ignore"):
            start_rate = np.where(
                x == 0.0, -side * np.inf, self._k("rate_at", u, np.where(x == 0.0, side, x), fraction, amplitude)
            )
            end_rate = np.where(
                kind == _CROSS,
                -side * np.inf,
                self._k("rate_at", u, np.where(kind == _CROSS, side, target), target_speed, amplitude),
            )
            start_sign = np.sign(np.where(np.isinf(start_rate), np.sign(start_rate) * slope, offset + slope * start_rate))
            end_sign = np.sign(np.where(np.isinf(end_rate), np.sign(end_rate) * slope, offset + slope * end_rate))
        inside = active & has_slope & (start_sign * end_sign < 0.0)
        at_cross = active & ~has_slope & (kind == _CROSS)
        point, speed = np.full_like(x, np.nan), np.full_like(x, np.nan)
        if np.any(inside):
            point[inside], speed[inside] = self._k(
                "rate_inverse_at", u[inside], -ratio[inside], side[inside], amplitude[inside]
            )
        point = np.where(at_cross, 0.0, point)
        speed = np.where(at_cross, 1.0, speed)
        found = (inside | at_cross) & np.isfinite(point)
        if not np.any(found):
            return
        safe, safe_speed = np.where(found, point, 0.0), np.where(found, speed, 1.0)
        point_time = time + arc_time * direction * (self._k("phase_at", u, safe, safe_speed, amplitude) - phase)
        rate = direction * peak * safe_speed
        costate = safe_speed * offset + safe_speed * self._k("integral_at", u, safe, safe_speed, amplitude) * slope
        self._append(rows, found, label1, point_time, safe * amplitude, rate, np.sign(costate) == direction)
        label1[:] = np.where(found, label1 + 1.0, label1)


# ---------------------------------------------------------------------- results
@dataclass(frozen=True)
class ArcRecord:
    """One arc of constant control between two events of the optimal extremal (for Fig. 7)."""

    start_time: float
    """s."""
    end_time: float
    """s."""
    control: int
    """-1 soft, +1 stiff."""
    energy: float
    """Energy (15) of the arc, J."""
    amplitude: float
    r""":math:`\phi_{max}` of the arc (17), rad."""
    start_normalised: float
    r""":math:`\bar x` at the start of the arc."""
    end_normalised: float
    r""":math:`\bar x` at the end of the arc."""
    ratio: float
    r""":math:`r = \lambda_{20}/\lambda'_{20}` on the arc (constant between events, eq. (30))."""


@dataclass(frozen=True)
class PumpingSolution:
    """The optimum of a :class:`PumpingProblem` by the indirect method (or the direct one), with its certificate."""

    success: bool
    """True when a candidate was found, converged and re-simulated within tolerance."""
    message: str
    """What happened, in words."""
    objective: str
    """``'deflection'`` or ``'link_velocity'``."""
    final_time: float
    """:math:`T`, s."""
    initial_state: tuple[float, float]
    r""":math:`(\phi(0), \dot\phi(0))`."""
    max_deflection: float
    r""":math:`|\phi(T)|`, rad (re-simulated with the shared model)."""
    final_deflection: float
    r""":math:`\phi(T)`, rad (signed)."""
    final_rate: float
    r""":math:`\dot\phi(T)`, rad/s."""
    max_link_velocity: float
    r""":math:`|\dot q(T)| = |\dot\phi(T)|`, rad/s."""
    switching_times: tuple[float, ...]
    """Instants where ``u`` flips, s, increasing, in ``(0, T)``."""
    control_signs: tuple[int, ...]
    """``u`` on each of the ``len(switching_times) + 1`` arcs."""
    potential_energy_soft: float
    r""":math:`V_1(\phi(T))`, J: the energy the soft profile stores at the final deflection."""
    potential_energy_stiff: float
    r""":math:`V_2(\phi(T))`, J."""
    final_energy: float
    """Total energy (15) at :math:`T` under the profile of the last arc, J."""
    costate_angle: float
    r""":math:`\psi_0` of the optimal extremal (rad)."""
    initial_ratio: float
    r""":math:`r(0) = \lambda_{20}/\lambda'_{20}` of the first arc (:math:`\pm\infty` when :math:`\lambda'_{20} = 0`)."""
    slope_sign: int
    r""":math:`\mathrm{sgn}\,\lambda'_{20}` (constant along the extremal: (34), (38) scale it by positive factors)."""
    candidate_label: int
    r"""Which zero of :math:`\lambda_2` (or :math:`\dot\lambda_2`) ends the trajectory (its Sturm index)."""
    candidates: int
    """Number of candidate trajectories (all labels) ending at :math:`T` found by the bracketing (direct method:
    the number of polished starts)."""
    resimulation_residual: float
    r""":math:`\|x_{walk}(T) - x_{model}(T)\|_\infty / \|x_{walk}(T)\|_\infty`: the extremal walked with eq. (18) and
    (26)-(40) against its switching schedule re-simulated with ``VariableStiffnessJoint.propagate``."""
    time_residual: float
    r""":math:`|t_L(\psi_0) - T|`, s, of the root found."""
    arcs: tuple[ArcRecord, ...] = ()
    """The arcs of the optimal extremal (empty for the direct method)."""
    method: str = "indirect"
    """``'indirect'`` (this module) or ``'direct'`` (:mod:`optimal.vsa_direct`)."""
    joint: VariableStiffnessJoint | None = field(default=None, repr=False, compare=False)
    """The joint, for :meth:`sample` and :meth:`env_actions`."""

    # ------------------------------------------------------------------ as a policy
    @property
    def objective_value(self) -> float:
        r""":math:`|\phi(T)|` or :math:`|\dot\phi(T)|`, whichever is maximised."""
        return self.max_deflection if self.objective == "deflection" else self.max_link_velocity

    def control(self, times: npt.ArrayLike) -> FloatArray:
        """The bang-bang control at ``times`` (right-continuous; the last arc's value at ``T``)."""
        times = np.asarray(times, dtype=np.float64)
        index = np.searchsorted(np.asarray(self.switching_times), times, side="right")
        return np.asarray(self.control_signs, dtype=np.float64)[index]

    def _segment_states(self) -> FloatArray:
        if self.joint is None:
            raise ValueError("this solution carries no joint to simulate with")
        states = [np.asarray(self.initial_state, dtype=np.float64)]
        edges = (0.0, *self.switching_times, self.final_time)
        for sign, start, end in zip(self.control_signs, edges[:-1], edges[1:], strict=True):
            states.append(self.joint.propagate(states[-1], float(sign), end - start))
        return np.array(states)

    def sample(self, times: npt.ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(t, x, u)``: the state ``(phi, phi_dot)`` and the control at ``times``, by the shared model."""
        times = np.atleast_1d(np.asarray(times, dtype=np.float64))
        if np.any(times < 0.0) or np.any(times > self.final_time * (1 + 1e-12)):
            raise ValueError(f"times must lie in [0, final_time = {self.final_time:g}]")
        starts = self._segment_states()
        edges = np.array((0.0, *self.switching_times, self.final_time))
        index = np.clip(np.searchsorted(edges, times, side="right") - 1, 0, len(self.control_signs) - 1)
        states = np.empty((times.size, 2))
        assert self.joint is not None
        for segment in np.unique(index):
            mask = index == segment
            sign = float(self.control_signs[segment])
            if self.joint.exact_kind is not None:
                states[mask] = self.joint.propagate(starts[segment], sign, times[mask] - edges[segment])
            else:
                states[mask] = [self.joint.propagate(starts[segment], sign, float(d)) for d in times[mask] - edges[segment]]
        return times, states, self.control(times)

    def env_actions(self, dt: float, steps: int | None = None, mode: str = "nearest") -> npt.NDArray[np.float32]:
        r"""Open-loop actions for an environment stepping every ``dt``: shape ``(steps, 1)``, float32.

        ``mode="nearest"`` (default): each step takes the sign that holds for most of the step, i.e.
        every switching moves to the nearest step boundary. ``mode="mean"``: the mean of the
        bang-bang control over the step (admissible: the env's ``u`` blends the torques linearly).

        Why nearest: near a switching at :math:`t_s` the switching function
        :math:`\sigma = \lambda_2(\tau_2 - \tau_1)/(2M)` of eq. (7) is :math:`\sigma'(t - t_s)`, and to
        first order a constant action :math:`\bar u` over a step that spends :math:`a` before and
        :math:`b` after the switching costs
        :math:`\delta J = \sigma'\,[\bar u(b^2 - a^2)/2 - (a^2 + b^2)/2]` (:math:`\delta J = \int
        \sigma(\bar u - u^*)dt`), linear in :math:`\bar u`: the best constant is a sign, the one of
        the longer part, losing :math:`\sigma'\min(a, b)^2`, while the mean loses
        :math:`\sigma' ab \ge \sigma'\min(a,b)^2`. (Measured at ``dt = 0.01``: nearest keeps
        >= 0.9997 of the optimum at T = 4 s for both springs and both tasks, the mean 0.9966.)
        """
        dt = validation.positive("dt", dt)
        if mode not in ("nearest", "mean"):
            raise ValueError(f"mode must be 'nearest' or 'mean', got {mode!r}")
        if steps is None:
            steps = round(self.final_time / dt)
        if isinstance(steps, bool) or not isinstance(steps, int | np.integer) or steps < 1:
            raise ValueError(f"steps must be an integer >= 1, got {steps!r}")
        starts = np.arange(steps) * dt
        edges = np.array((0.0, *self.switching_times, math.inf))
        signs = np.asarray(self.control_signs, dtype=np.float64)
        means = np.zeros(steps)
        for sign, low, high in zip(signs, edges[:-1], edges[1:], strict=True):
            overlap = np.clip(np.minimum(starts + dt, high) - np.maximum(starts, low), 0.0, None)
            means += sign * overlap
        means /= dt
        if mode == "nearest":
            # ties (a switching exactly mid-step) keep the control of the step's start
            means = np.where(means == 0.0, self.control(starts), np.sign(means))
        return np.clip(means, -1.0, 1.0).astype(np.float32).reshape(steps, 1)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dictionary (no joint, no arcs)."""
        out: dict[str, Any] = {}
        for name in self.__dataclass_fields__:
            if name in ("joint", "arcs"):
                continue
            value = getattr(self, name)
            if isinstance(value, float) and not math.isfinite(value):
                value = None if math.isnan(value) else ("inf" if value > 0 else "-inf")
            out[name] = list(value) if isinstance(value, tuple) else value
        return out


@dataclass(frozen=True)
class PumpingCurve:
    """The optimum as a function of the final time (Fig. 6 of seed 001)."""

    final_times: FloatArray
    """s."""
    objective_values: FloatArray
    r"""max :math:`|\phi(T)|` (rad) or max :math:`|\dot\phi(T)|` (rad/s) at each final time."""
    final_deflections: FloatArray
    r"""Signed :math:`\phi(T)` of the optimum."""
    final_rates: FloatArray
    r""":math:`\dot\phi(T)` of the optimum."""
    potential_energy_soft: FloatArray
    """J."""
    potential_energy_stiff: FloatArray
    """J."""
    labels: FloatArray
    """Candidate label of each optimum."""
    costate_angles: FloatArray
    r""":math:`\psi_0` of each optimum."""
    success: npt.NDArray[np.bool_]
    """Per final time."""
    objective: str
    """``'deflection'`` or ``'link_velocity'``."""


# ---------------------------------------------------------------------- the solver
class IndirectSolver:
    r"""The indirect method for one joint, initial state and objective; reusable over final times.

    ``grid_points`` samples of :math:`\psi_0` over :math:`(0, 2\pi)` (default 256, refined at the
    folds of every candidate curve); the walk is done once up to the largest final time asked for.
    """

    def __init__(
        self,
        joint: VariableStiffnessJoint,
        initial_state: Sequence[float] = DEFAULT_INITIAL_STATE,
        objective: Objective = "deflection",
        *,
        grid_points: int = 256,
        fold_refinements: int = 3,
    ) -> None:
        """Prepare the walk (validation as in :class:`PumpingProblem`)."""
        problem = PumpingProblem(joint, 1.0, tuple(initial_state), objective)  # type: ignore[arg-type]
        self.joint = joint
        self.initial_state = problem.initial_state
        self.objective: Objective = problem.objective
        if isinstance(grid_points, bool) or not isinstance(grid_points, int) or not 16 <= grid_points <= MAX_GRID_POINTS:
            raise ValueError(f"grid_points must be an integer in [16, {MAX_GRID_POINTS}], got {grid_points!r}")
        self.grid_points = grid_points
        self.fold_refinements = int(fold_refinements)
        self.profiles = _Profiles(joint)
        self.walk = _ExtremalWalk(self.profiles, self.initial_state, self.objective)
        self._table: dict[str, Any] | None = None
        self._horizon = 0.0
        self.evaluations = 0

    # ---- the candidate table on the grid of psi0
    def _tabulate(self, psi: FloatArray, horizon: float) -> dict[str, Any]:
        # the nodes next to psi_0 = 2 pi pair with those next to 0 two labels lower (the wrap in _brackets)
        extra = np.where(psi > 2.0 * math.pi * (1.0 - 2.0 / self.grid_points), 2.0, 0.0)
        candidates, _ = self.walk.run(psi, horizon * (1.0 + 1e-9) + 1e-12, extra_labels=extra)
        self.evaluations += psi.size
        return self._to_table(psi, candidates)

    def _to_table(self, psi: FloatArray, candidates: _Candidates) -> dict[str, Any]:
        labels = candidates.label[np.isfinite(candidates.label)]
        if labels.size == 0:
            low = high = 1
        else:
            low, high = int(labels.min()), int(labels.max())
        count = high - low + 1
        shape = (count, psi.size)
        time = np.full(shape, np.nan)
        deflection = np.full(shape, np.nan)
        rate = np.full(shape, np.nan)
        valid = np.zeros(shape, dtype=bool)
        present = np.isfinite(candidates.label)
        rows, columns = np.nonzero(present)
        index = candidates.label[rows, columns].astype(int) - low
        time[index, columns] = candidates.time[rows, columns]
        deflection[index, columns] = candidates.deflection[rows, columns]
        rate[index, columns] = candidates.rate[rows, columns]
        valid[index, columns] = candidates.valid[rows, columns]
        blow_up = float(np.min(candidates.blow_up)) if candidates.blow_up.size else math.inf
        return {
            "psi": psi, "low": low, "time": time, "deflection": deflection, "rate": rate, "valid": valid, "blow_up": blow_up,
        }  # fmt: skip

    @staticmethod
    def _merge(first: dict[str, Any], second: dict[str, Any]) -> dict[str, Any]:
        low = min(first["low"], second["low"])
        high = max(first["low"] + first["time"].shape[0], second["low"] + second["time"].shape[0])
        psi = np.concatenate([first["psi"], second["psi"]])
        order = np.argsort(psi, kind="stable")
        merged: dict[str, Any] = {"psi": psi[order], "low": low, "blow_up": min(first["blow_up"], second["blow_up"])}
        for key, fill in (("time", np.nan), ("deflection", np.nan), ("rate", np.nan), ("valid", False)):
            parts = []
            for table in (first, second):
                block = np.full((high - low, table["psi"].size), fill, dtype=table[key].dtype)
                offset = table["low"] - low
                block[offset : offset + table[key].shape[0]] = table[key]
                parts.append(block)
            merged[key] = np.concatenate(parts, axis=1)[:, order]
        return merged

    def _refine_folds(self, table: dict[str, Any], horizon: float) -> dict[str, Any]:
        r"""Add nodes at the extrema of every candidate curve :math:`t_L(\psi_0)` (parabolic vertices, iterated)."""
        for _ in range(self.fold_refinements):
            psi, time, valid = table["psi"], table["time"], table["valid"]
            left, middle, right = time[:, :-2], time[:, 1:-1], time[:, 2:]
            ok = valid[:, :-2] & valid[:, 1:-1] & valid[:, 2:]
            with np.errstate(invalid="ignore"):
                extremum = ok & (((middle < left) & (middle < right)) | ((middle > left) & (middle > right)))
                extremum &= middle <= horizon * 1.05
            rows, columns = np.nonzero(extremum)
            if rows.size == 0:
                break
            p0, p1, p2 = psi[columns], psi[columns + 1], psi[columns + 2]
            f0, f1, f2 = left[rows, columns], middle[rows, columns], right[rows, columns]
            numerator = (p1 - p0) ** 2 * (f1 - f2) - (p1 - p2) ** 2 * (f1 - f0)
            denominator = (p1 - p0) * (f1 - f2) - (p1 - p2) * (f1 - f0)
            with np.errstate(divide="ignore", invalid="ignore"):
                vertex = p1 - 0.5 * numerator / denominator
            vertex = np.where(np.isfinite(vertex), vertex, p1)
            vertex = np.clip(vertex, p0 + 0.05 * (p1 - p0), p2 - 0.05 * (p2 - p1))
            gap = np.minimum(np.abs(vertex - p1), np.minimum(vertex - p0, p2 - vertex))
            vertex = np.unique(vertex[gap > 1e-13])
            vertex = vertex[~np.isin(vertex, psi)]
            if vertex.size == 0:
                break
            table = self._merge(table, self._tabulate(vertex, horizon))
        return table

    def _ensure_table(self, horizon: float) -> dict[str, Any]:
        if self._table is None or horizon > self._horizon:
            psi = (np.arange(self.grid_points) + 0.5) * (2.0 * math.pi / self.grid_points)
            # Candidate curves follow power laws near special directions of psi_0, which a uniform grid does
            # not resolve: at the label boundaries (m pi / 2) a zero enters at t = 0, and where lambda'_20 = 0 on the
            # first arc the candidates of the throwing task approach the zero crossing like b^(1/n). Nodes
            # approach each special direction geometrically from both sides.
            # (no closer than 1e-11 pi: nearer, the zero entering at t = 0 lies within rounding of the start, and the
            # walk and the Pruefer label could disagree on which side of t = 0 it is)
            gaps = np.array([1e-11, 1e-9, 1e-7, 1e-5, 1e-4, 1e-3, 4e-3]) * math.pi
            special_directions = np.concatenate([0.5 * math.pi * np.arange(5.0), self.walk.free_slope_directions()])
            clustered = (special_directions[:, None] + np.concatenate([-gaps, gaps])[None, :]).ravel()
            clustered = clustered[(clustered > 0.0) & (clustered < 2.0 * math.pi)]
            psi = np.unique(np.concatenate([psi, clustered]))
            table = self._tabulate(psi, horizon)
            self._table = table if table["blow_up"] < horizon else self._refine_folds(table, horizon)
            self._horizon = horizon
        return self._table

    # ---- brackets and roots
    def _objective_of(self, deflection: FloatArray, rate: FloatArray) -> FloatArray:
        return np.abs(deflection) if self.objective == "deflection" else np.abs(rate)

    def _brackets(self, table: dict[str, Any], final_time: float) -> list[tuple[float, float, int, float, float]]:
        r"""Every sign change of :math:`t_L(\psi_0) - T` between neighbouring nodes, with bounds of the objective there.

        One valid end suffices: a candidate turns invalid (a stiff arc before the zero, or the wrong sign of
        :math:`\lambda_2`) only where its objective passes through 0, so between a valid and an invalid node the
        valid roots have objectives between 0 and the valid node's; validity is checked again at the root.
        """
        psi, time, valid, low = table["psi"], table["time"], table["valid"], table["low"]
        value = np.where(valid, self._objective_of(table["deflection"], table["rate"]), 0.0)
        out = []
        g = time - final_time
        with np.errstate(invalid="ignore"):
            change = (valid[:, :-1] | valid[:, 1:]) & (g[:, :-1] * g[:, 1:] <= 0.0)
        rows, columns = np.nonzero(change)
        for row, column in zip(rows, columns, strict=True):
            out.append((psi[column], psi[column + 1], row + low, value[row, column], value[row, column + 1]))
        # across psi0 = 2 pi: the node psi_0 + 2 pi carries the labels of psi_0 plus 2
        last, first = psi.size - 1, 0
        for row in range(time.shape[0]):
            partner = row - 2
            if 0 <= partner < time.shape[0] and (valid[row, last] or valid[partner, first]):
                if g[row, last] * g[partner, first] <= 0.0:
                    out.append((psi[last], psi[first] + 2.0 * math.pi, row + low, value[row, last], value[partner, first]))
        return out

    def _label_time(
        self, psi: FloatArray, labels: FloatArray, horizon: float
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        r""":math:`t_L(\psi_0)`, :math:`\phi_L`, :math:`\dot\phi_L` and validity for each pair (``psi``, ``label``)."""
        candidates, _ = self.walk.run(psi, horizon * 2.0 + 1.0, stop_label=labels)
        self.evaluations += psi.size
        if candidates.label.shape[0] == 0:
            return np.full(psi.size, np.inf), np.full(psi.size, np.nan), np.full(psi.size, np.nan), np.zeros(psi.size, bool)
        hit = candidates.label == labels[None, :]
        found = np.any(hit, axis=0)
        row = np.argmax(hit, axis=0)
        columns = np.arange(psi.size)
        time = np.where(found, candidates.time[row, columns], np.inf)
        deflection = np.where(found, candidates.deflection[row, columns], np.nan)
        rate = np.where(found, candidates.rate[row, columns], np.nan)
        valid = np.where(found, candidates.valid[row, columns], False)
        return time, deflection, rate, valid

    def _roots(self, brackets: list[tuple[float, float, int, float, float]], final_times: FloatArray, horizon: float):  # type: ignore[no-untyped-def]
        r"""Regula falsi (Illinois), vectorised over brackets: :math:`t_L(\psi_0) = T`."""
        low = np.array([b[0] for b in brackets])
        high = np.array([b[1] for b in brackets])
        labels = np.array([float(b[2]) for b in brackets])
        target = np.asarray(final_times, dtype=np.float64)
        g_low = self._label_time(low, labels, horizon)[0] - target
        g_high = self._label_time(high, labels, horizon)[0] - target
        side = np.zeros(low.size)
        converged = np.zeros(low.size, dtype=bool)
        psi = 0.5 * (low + high)
        for _ in range(80):
            with np.errstate(divide="ignore", invalid="ignore"):
                secant = (low * g_high - high * g_low) / (g_high - g_low)
            bad = ~np.isfinite(secant) | (secant <= np.minimum(low, high)) | (secant >= np.maximum(low, high))
            psi = np.where(converged, psi, np.where(bad, 0.5 * (low + high), secant))
            todo = ~converged
            g = np.zeros(low.size)
            g[todo] = self._label_time(psi[todo], labels[todo], horizon)[0] - target[todo]
            g = np.where(np.isfinite(g), g, np.inf)  # the label lies beyond the horizon walked: t_L > T
            same_as_low = np.sign(g) == np.sign(g_low)
            # Illinois: halve the retained end's value when the same end is kept twice
            new_low = np.where(same_as_low, psi, low)
            new_high = np.where(same_as_low, high, psi)
            new_g_low = np.where(same_as_low, g, np.where(side == -1, 0.5 * g_low, g_low))
            new_g_high = np.where(same_as_low, np.where(side == 1, 0.5 * g_high, g_high), g)
            side = np.where(same_as_low, 1.0, -1.0)
            low = np.where(todo, new_low, low)
            high = np.where(todo, new_high, high)
            g_low = np.where(todo, new_g_low, g_low)
            g_high = np.where(todo, new_g_high, g_high)
            converged |= todo & ((np.abs(g) <= 4e-15 * np.maximum(target, 1.0)) | (np.abs(high - low) <= 4e-16 * np.abs(psi)))
            if np.all(converged):
                break
        time, deflection, rate, valid = self._label_time(psi, labels, horizon)
        return psi, labels, time, deflection, rate, valid, converged

    # ---- public API
    def solve(self, final_time: float) -> PumpingSolution:
        """The optimum for one final time."""
        final_time = validation.positive("final_time", final_time)
        table = self._ensure_table(max(final_time, self._horizon))
        if table["blow_up"] < final_time:
            return self._failure(final_time, self._unbounded_message(table["blow_up"]))
        found = self._brackets(table, final_time)
        brackets = self._select(found)
        if not brackets:
            return self._failure(final_time, "no candidate trajectory ends at the final time (no bracket found)")
        psi, labels, time, deflection, rate, valid, converged = self._roots(
            brackets, np.full(len(brackets), final_time), final_time
        )
        return self._best(final_time, psi, labels, time, deflection, rate, valid, converged, len(found))

    def _select(self, brackets: list[tuple[float, float, int, float, float]]) -> list[tuple[float, float, int, float, float]]:
        """Keep the brackets whose objective can reach the best lower bound (monotone within a fine bracket)."""
        if not brackets:
            return []
        lower = max(min(b[3], b[4]) for b in brackets)
        spread = max(abs(b[3] - b[4]) for b in brackets)
        return [b for b in brackets if max(b[3], b[4]) >= lower - 0.05 * spread - 1e-12]

    def _best(self, final_time, psi, labels, time, deflection, rate, valid, converged, count) -> PumpingSolution:  # type: ignore[no-untyped-def]
        value = np.where(valid & converged, self._objective_of(deflection, rate), -np.inf)
        if not np.any(np.isfinite(value)):
            return self._failure(final_time, "no bracketed candidate converged to a valid end point")
        # the best candidate whose certificate holds (a root found at a discontinuity of t_L would not re-simulate)
        first_failure, skipped = None, 0
        for best in np.argsort(-value):
            if not np.isfinite(value[best]):
                break
            solution = self._solution(final_time, float(psi[best]), int(labels[best]), float(time[best]), count)
            if solution.success:
                if skipped:
                    note = f"; {skipped} better-looking candidate(s) failed their certificate and were skipped"
                    solution = dataclasses.replace(solution, message=solution.message + note)
                return solution
            first_failure = first_failure or solution
            skipped += 1
        assert first_failure is not None
        return first_failure

    def curve(self, final_times: npt.ArrayLike) -> PumpingCurve:
        """The optimal objective at every final time (Fig. 6), from one table of candidates."""
        final_times = np.asarray(final_times, dtype=np.float64).reshape(-1)
        if final_times.size == 0 or np.any(~np.isfinite(final_times)) or np.any(final_times <= 0.0):
            raise ValueError("final_times must be a non-empty sequence of positive final times (s)")
        horizon = float(final_times.max())
        table = self._ensure_table(max(horizon, self._horizon))
        all_brackets, owners = [], []
        for index, final_time in enumerate(final_times):
            chosen = self._select(self._brackets(table, float(final_time)))
            all_brackets.extend(chosen)
            owners.extend([index] * len(chosen))
        n = final_times.size
        values = np.full(n, np.nan)
        deflections, rates, labels_out, angles = (np.full(n, np.nan) for _ in range(4))
        success = np.zeros(n, dtype=bool)
        if all_brackets:
            owners_array = np.array(owners)
            psi, labels, _, deflection, rate, valid, converged = self._roots(all_brackets, final_times[owners_array], horizon)
            objective = np.where(valid & converged, self._objective_of(deflection, rate), -np.inf)
            for index in range(n):
                mine = np.nonzero(owners_array == index)[0]
                if mine.size == 0:
                    continue
                best = mine[int(np.argmax(objective[mine]))]
                if np.isfinite(objective[best]) and final_times[index] <= table["blow_up"]:
                    values[index], deflections[index], rates[index] = objective[best], deflection[best], rate[best]
                    labels_out[index], angles[index], success[index] = labels[best], psi[best], True
        return PumpingCurve(
            final_times=final_times,
            objective_values=values,
            final_deflections=deflections,
            final_rates=rates,
            potential_energy_soft=np.asarray(self.joint.soft.potential(np.nan_to_num(deflections)), dtype=np.float64),
            potential_energy_stiff=np.asarray(self.joint.stiff.potential(np.nan_to_num(deflections)), dtype=np.float64),
            labels=labels_out,
            costate_angles=angles,
            success=success,
            objective=self.objective,
        )

    # ---- building the result
    def _unbounded_message(self, blow_up: float) -> str:
        passed = f"an extremal's energy passes {ENERGY_LIMIT:.0e} times the initial energy at t = {blow_up:.6g} s < T"
        soft, stiff = self.joint.soft, self.joint.stiff
        exponents = {getattr(soft, "exponent", None), getattr(stiff, "exponent", None)}
        if None not in exponents and min(exponents) > 1:  # type: ignore[type-var]
            return (
                f"unbounded: {passed} (pumping a hardening spring blows up in finite time), "
                "so the stored energy has no maximum at T"
            )
        if exponents == {1}:
            return (
                f"out of range: {passed}. With linear springs the optimum exists at every T, but its energy grows "
                "geometrically (no finite-time blow-up); the solver does not follow extremals past that energy, "
                f"so it answers only for T <= {blow_up:.6g} s"
            )
        return f"out of range: {passed}; the solver does not follow extremals past that energy"

    def _failure(self, final_time: float, message: str) -> PumpingSolution:
        nan = math.nan
        return PumpingSolution(
            success=False,
            message=message,
            objective=self.objective,
            final_time=final_time,
            initial_state=self.initial_state,
            max_deflection=nan,
            final_deflection=nan,
            final_rate=nan,
            max_link_velocity=nan,
            switching_times=(),
            control_signs=(),
            potential_energy_soft=nan,
            potential_energy_stiff=nan,
            final_energy=nan,
            costate_angle=nan,
            initial_ratio=nan,
            slope_sign=0,
            candidate_label=0,
            candidates=0,
            resimulation_residual=nan,
            time_residual=nan,
            joint=self.joint,
        )

    def _solution(self, final_time: float, psi: float, label: int, time: float, count: int) -> PumpingSolution:
        candidates, events = self.walk.run(
            np.array([psi]), final_time * 2.0 + 1.0, stop_label=np.array([float(label)]), record=True
        )
        start = self.walk.start(np.array([psi]))
        switching_times: list[float] = []
        signs = [int(start["u"][0])]
        arcs: list[ArcRecord] = []
        previous_time, previous_x = 0.0, float(start["x"][0])
        energy, amplitude = float(start["energy"][0]), float(start["amplitude"][0])
        slope0 = float(start["slope"][0])
        ratio = float(start["offset"][0]) / slope0 if slope0 != 0.0 else math.copysign(math.inf, float(start["offset"][0]))
        initial_ratio = ratio
        control = signs[0]
        is_throw = self.objective == "link_velocity"
        for event in events:
            end = min(event.time, time)
            if event.time >= time - 1e-15 * max(1.0, time):
                # the candidate end point lies on this segment (pumping: it is this event)
                end_x = event.normalised_before if not is_throw else math.nan
                arcs.append(ArcRecord(previous_time, time, control, energy, amplitude, previous_x, end_x, ratio))
                break
            arcs.append(ArcRecord(previous_time, end, control, energy, amplitude, previous_x, event.normalised_before, ratio))
            if event.control_after != event.control_before:
                switching_times.append(event.time)
                signs.append(int(event.control_after))
                control = signs[-1]
            previous_time, previous_x = event.time, event.normalised_after
            energy, amplitude, ratio = event.energy_after, event.amplitude_after, event.ratio_after
        else:
            arcs.append(ArcRecord(previous_time, time, control, energy, amplitude, previous_x, math.nan, ratio))
        hit = np.nonzero(candidates.label[:, 0] == label)[0]
        walk_state = (
            np.array([candidates.deflection[hit[0], 0], candidates.rate[hit[0], 0]]) if hit.size else np.full(2, np.nan)
        )
        solution_signs = tuple(signs)
        switches = tuple(t for t in switching_times if 0.0 < t < final_time)
        if len(switches) != len(switching_times):
            solution_signs = solution_signs[: len(switches) + 1]
        # certificate: re-simulate the schedule with the shared model
        state = np.asarray(self.initial_state, dtype=np.float64)
        edges = (0.0, *switches, final_time)
        for sign, low, high in zip(solution_signs, edges[:-1], edges[1:], strict=True):
            state = self.joint.propagate(state, float(sign), high - low)
        residual = float(np.max(np.abs(state - walk_state)) / max(float(np.max(np.abs(walk_state))), 1e-300))
        time_residual = abs(time - final_time)
        success = bool(np.all(np.isfinite(walk_state)) and residual < 1e-7 and time_residual < 1e-9 * max(1.0, final_time))
        message = (
            f"optimum among {count} candidate(s): zero number {label} of "
            + ("lambda_2" if not is_throw else "dlambda_2/dt")
            + f" at T; re-simulated with the shared model to {residual:.1e}"
        )
        if not success:
            message = "FAILED: " + message + f" (time residual {time_residual:.1e} s)"
        deflection, rate = float(state[0]), float(state[1])
        last = float(solution_signs[-1])
        return PumpingSolution(
            success=success,
            message=message,
            objective=self.objective,
            final_time=final_time,
            initial_state=self.initial_state,
            max_deflection=abs(deflection),
            final_deflection=deflection,
            final_rate=rate,
            max_link_velocity=abs(rate),
            switching_times=switches,
            control_signs=solution_signs,
            potential_energy_soft=float(self.joint.soft.potential(deflection)),
            potential_energy_stiff=float(self.joint.stiff.potential(deflection)),
            final_energy=float(self.joint.energy(state, last)),
            costate_angle=psi,
            initial_ratio=initial_ratio,
            slope_sign=int(np.sign(slope0)),
            candidate_label=label,
            candidates=count,
            resimulation_residual=residual,
            time_residual=time_residual,
            arcs=tuple(arcs),
            joint=self.joint,
        )


def solve_indirect(problem: PumpingProblem, *, grid_points: int = 256) -> PumpingSolution:
    """Solve ``problem`` by the indirect method of seed 001 (see the module docstring)."""
    if not isinstance(problem, PumpingProblem):
        raise ValueError(f"problem must be a PumpingProblem, got {problem!r}")
    solver = IndirectSolver(problem.joint, problem.initial_state, problem.objective, grid_points=grid_points)
    return solver.solve(problem.final_time)


def optimal_curve(
    joint: VariableStiffnessJoint,
    final_times: npt.ArrayLike,
    initial_state: Sequence[float] = DEFAULT_INITIAL_STATE,
    objective: Objective = "deflection",
    *,
    grid_points: int = 256,
) -> PumpingCurve:
    r"""Max :math:`|\phi(T)|` (or :math:`|\dot\phi(T)|`) over ``final_times``: Fig. 6 of seed 001."""
    return IndirectSolver(joint, initial_state, objective, grid_points=grid_points).curve(final_times)
