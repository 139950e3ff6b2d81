r"""The switching structure of seed 001, eq. (29)-(40): where the next event of an extremal lies, and the jumps there.

Per half-swing between turning points an extremal meets at most three events (Sect. 4.3):

* the zero of :math:`\lambda_2` at :math:`I(\bar x^*) = -r` (30), if it lies ahead: a switching, with the
  jumps (32), (37), (38) (:func:`interior_switch`);
* the zero crossing :math:`\bar x = 0`: a switching (:math:`x_1` changes sign, :math:`\lambda_2` does not),
  with (33)-(35) (:func:`zero_crossing_switch`);
* the turning point :math:`\bar x = \pm1`: :math:`r \to -r \mp \Delta` (29) if :math:`\lambda'_{20} \ne 0`
  (:func:`turning_point`); a switching with (39)-(40) if :math:`\lambda'_{20} = 0`
  (:func:`turning_switch`).

Every function works on a batch of extremals (:class:`WalkState`, one entry per initial costate
direction) and changes only the entries selected by a mask, so that the walk of
:mod:`optimal.vsa.walk` stays vectorised.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
import numpy.typing as npt

from optimal.vsa.costate import offset_after_turning_switch, slope_after_interior_switch
from optimal.vsa.profiles import ProfilePair

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

__all__ = ["CROSS", "TURN", "ZERO", "NextEvent", "WalkState", "next_event"]

ZERO, CROSS, TURN = 0, 1, 2
"""Kinds of event: the zero of lambda_2 (30), the zero crossing of the deflection, the turning point."""

PHASE_RESOLUTION = 1e-13
"""A zero of lambda_2 closer than this fraction of a quarter period to a turning point is taken at the turning point."""


@dataclass
class WalkState:
    r"""A batch of extremals on their current arc: the state in arc coordinates and the costate boundary values."""

    u: FloatArray
    """Control of the arc (-1 soft, +1 stiff)."""
    energy: FloatArray
    """Energy (15) of the arc, J."""
    amplitude: FloatArray
    r""":math:`\phi_{max}` (17), rad."""
    peak: FloatArray
    r""":math:`\dot\phi_{max} = \sqrt{2E/M}`, rad/s."""
    x: FloatArray
    r"""Normalised deflection :math:`\bar x`."""
    fraction: FloatArray
    r""":math:`s = |\dot\phi|/\dot\phi_{max}` (carried with :math:`\bar x` for precision at the turning points)."""
    direction: FloatArray
    r""":math:`\mathrm{sgn}\,\dot\phi`."""
    offset: FloatArray
    r""":math:`\lambda_{20}` of the half-swing (scaled: only the ratio to the slope matters)."""
    slope: FloatArray
    r""":math:`\lambda'_{20}`."""
    phase: FloatArray
    r""":math:`\Theta(\bar x)` of eq. (18)."""
    time: FloatArray
    """s."""
    zero_done: BoolArray
    r"""The zero of :math:`\lambda_2` of this half-swing is behind."""
    label2: FloatArray
    r"""Sturm index of the next zero of :math:`\lambda_2`."""
    label1: FloatArray
    r"""Sturm index of the next zero of :math:`\dot\lambda_2`."""

    def copy(self) -> WalkState:
        """An independent copy of every array."""
        return WalkState(**{f.name: getattr(self, f.name).copy() for f in fields(self)})


@dataclass
class NextEvent:
    """Where the next event of every extremal lies (eq. (30) and the order of the three kinds)."""

    kind: npt.NDArray[np.int64]
    """:data:`ZERO`, :data:`CROSS` or :data:`TURN`."""
    target: FloatArray
    r""":math:`\bar x` at the event."""
    target_speed: FloatArray
    """:math:`s` at the event."""
    target_phase: FloatArray
    r""":math:`\Theta` at the event."""
    time: FloatArray
    """Time of the event, s."""
    arc_time: FloatArray
    r""":math:`\phi_{max}/\dot\phi_{max}`: time per unit of phase."""
    ratio: FloatArray
    r""":math:`r = \lambda_{20}/\lambda'_{20}` (:math:`\infty` where :math:`\lambda'_{20} = 0`)."""
    has_slope: BoolArray
    r""":math:`\lambda'_{20} \ne 0`."""
    zero_speed: FloatArray
    r""":math:`s` at the zero of :math:`\lambda_2` of this half-swing (where looked for)."""
    quarter: FloatArray
    r""":math:`\Theta(1)`."""
    resolution: FloatArray
    """Phase resolution next to a turning point."""
    near_end: BoolArray
    r"""The zero of :math:`\lambda_2` lies ahead but within the resolution of the turning point."""


def next_event(profiles: ProfilePair, state: WalkState, active: BoolArray) -> NextEvent:
    r"""The next event of every extremal: the zero of :math:`\lambda_2` (30), the zero crossing or the turning point.

    Distances along the motion are measured in units of phase (eq. (18)), precise next to the turning
    points too; a zero closer to the turning point ahead than the phase resolves is a switching at the
    turning point.
    """
    k, s = profiles.kernel_call, state
    has_slope = s.slope != 0.0
    # eq. (30): the zero of lambda_2 on this half-swing, I(x*) = -r
    ratio = np.where(has_slope, s.offset / np.where(has_slope, s.slope, 1.0), np.inf)
    look = active & has_slope & ~s.zero_done
    zero, zero_speed, zero_phase = np.zeros_like(s.x), np.zeros_like(s.x), np.zeros_like(s.x)
    if np.any(look):
        zero[look], zero_speed[look] = k("integral_inverse_at", s.u[look], -ratio[look], s.amplitude[look])
        zero_phase[look] = k("phase_at", s.u[look], zero[look], zero_speed[look], s.amplitude[look])
    quarter = k("quarter", s.u, s.amplitude)
    ahead = look & (s.direction * (zero_phase - s.phase) > 0.0)
    resolution = PHASE_RESOLUTION * quarter
    near_end = ahead & (s.direction * zero_phase >= quarter - resolution)
    ahead &= ~near_end
    distance_zero = np.where(ahead, s.direction * (zero_phase - s.phase), np.inf)
    distance_cross = np.where(s.direction * s.x < 0.0, -s.direction * s.phase, np.inf)
    distance_turn = quarter - s.direction * s.phase
    kind = np.where(
        (distance_zero <= distance_cross) & (distance_zero <= distance_turn),
        ZERO,
        np.where(distance_cross <= distance_turn, CROSS, TURN),
    )
    target = np.where(kind == ZERO, zero, np.where(kind == CROSS, 0.0, s.direction))
    target_speed = np.where(kind == ZERO, zero_speed, np.where(kind == CROSS, 1.0, 0.0))
    target_phase = np.where(kind == ZERO, zero_phase, np.where(kind == CROSS, 0.0, s.direction * quarter))
    arc_time = s.amplitude / s.peak
    time = s.time + arc_time * s.direction * (target_phase - s.phase)
    return NextEvent(
        kind, target, target_speed, target_phase, time, arc_time, ratio, has_slope, zero_speed, quarter, resolution,
        near_end,
    )  # fmt: skip


def zero_unresolved_after_turn(profiles: ProfilePair, state: WalkState, event: NextEvent, mask: BoolArray) -> BoolArray:
    r"""After the jump (29): whether the next half-swing's zero of :math:`\lambda_2` is unresolvably close to the turn."""
    k, s, m = profiles.kernel_call, state, mask
    out = np.zeros_like(mask)
    if np.any(m):
        next_ratio = event.ratio[m] + s.direction[m] * k("turning_jump", s.u[m], s.amplitude[m])
        following, following_speed = k("integral_inverse_at", s.u[m], next_ratio, s.amplitude[m])
        following_phase = k("phase_at", s.u[m], following, following_speed, s.amplitude[m])
        out[m] = s.direction[m] * following_phase >= event.quarter[m] - event.resolution[m]
    return out


def interior_switch(
    profiles: ProfilePair, state: WalkState, event: NextEvent, after: WalkState, mask: BoolArray, flip_now: BoolArray
) -> None:
    r"""Switching at the zero of :math:`\lambda_2` inside a half-swing, eq. (32), (37), (38), into ``after``.

    The kinetic energy :math:`E s^2` is continuous. Within rounding of the turning point (only with the
    :math:`\bar x`-based inverses of a general profile) the limit is a switching at the turning point:
    eq. (40) for :math:`\lambda_{20}` with (38) for :math:`\lambda'_{20}`, and ``flip_now`` is set there.
    """
    k, s, m = profiles.kernel_call, state, mask
    deflection = event.target[m] * s.amplitude[m]
    flipped = -s.u[m]
    zero_speed = event.zero_speed[m]
    energy_after = s.energy[m] * zero_speed**2 + profiles.potential(flipped, deflection)
    amplitude_after = profiles.amplitude(flipped, energy_after)
    x_after = np.clip(deflection / amplitude_after, -1.0, 1.0)
    speed_after = zero_speed * np.sqrt(s.energy[m] / energy_after)
    slope_after = slope_after_interior_switch(s.slope[m], s.amplitude[m], amplitude_after, s.energy[m], energy_after)
    at_end = speed_after == 0.0
    integral_after = k("integral_at", flipped, x_after, np.where(at_end, 1.0, speed_after), amplitude_after)
    offset_after = -slope_after * integral_after  # (37): r = -I
    if np.any(at_end):
        torque_before = profiles.torque(s.u[m][at_end], deflection[at_end])
        torque_after = profiles.torque(flipped[at_end], deflection[at_end])
        offset_after[at_end] = offset_after_turning_switch(  # (40), the limit at the turning point
            s.offset[m][at_end], s.energy[m][at_end], energy_after[at_end], torque_before, torque_after
        )
        flip_now[np.flatnonzero(m)[at_end]] = True
    after.u[m], after.energy[m], after.amplitude[m] = flipped, energy_after, amplitude_after
    after.x[m], after.fraction[m] = x_after, speed_after
    after.slope[m], after.offset[m] = slope_after, offset_after
    after.phase[m] = k("phase_at", flipped, x_after, speed_after, amplitude_after)
    after.zero_done[m] = ~at_end


def zero_crossing_switch(profiles: ProfilePair, state: WalkState, after: WalkState, mask: BoolArray) -> None:
    r"""Switching at the zero crossing, eq. (33)-(35): :math:`\lambda_{20}` unchanged, :math:`\lambda'_{20}` scaled."""
    s, m = state, mask
    flipped = -s.u[m]
    amplitude_after = profiles.amplitude(flipped, s.energy[m])
    after.slope[m] = amplitude_after / s.amplitude[m] * s.slope[m]
    after.u[m], after.amplitude[m] = flipped, amplitude_after


def turning_point(profiles: ProfilePair, state: WalkState, after: WalkState, mask: BoolArray) -> None:
    r"""Turning point without switching, eq. (29): :math:`\lambda_{20} \to -\lambda_{20} \mp \Delta\lambda'_{20}`."""
    s, m = state, mask
    delta = profiles.kernel_call("turning_jump", s.u[m], s.amplitude[m])
    after.offset[m] = -s.offset[m] - s.direction[m] * delta * s.slope[m]


def turning_switch(profiles: ProfilePair, state: WalkState, after: WalkState, mask: BoolArray) -> None:
    r"""Switching at the turning point when :math:`\lambda'_{20} = 0`, eq. (39)-(40)."""
    s, m = state, mask
    flipped = -s.u[m]
    energy_after = profiles.potential(flipped, s.amplitude[m])
    torque_before = profiles.torque(s.u[m], s.amplitude[m])
    torque_after = profiles.torque(flipped, s.amplitude[m])
    after.offset[m] = offset_after_turning_switch(s.offset[m], s.energy[m], energy_after, torque_before, torque_after)
    after.slope[m] = s.energy[m] / energy_after * s.slope[m]  # (38) at the same amplitude; 0 stays 0 (39)
    after.u[m], after.energy[m] = flipped, energy_after
    after.phase[m] = s.direction[m] * profiles.kernel_call("quarter", flipped, s.amplitude[m])
