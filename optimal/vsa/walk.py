r"""The costate walk of seed 001: extremals followed event by event along the deflection, vectorised over :math:`\psi_0`.

An extremal is fixed by its initial costate direction, the Prüfer angle
:math:`\psi_0 = \operatorname{atan2}(\lambda_2(0), t_s\lambda_1(0))` (see :mod:`optimal.vsa`). The walk
starts every extremal on its first arc (:meth:`ExtremalWalk.start`: eq. (26), (28) inverted at the
initial state), then repeatedly finds the next event and applies its jump
(:mod:`optimal.vsa.switching`, eq. (29)-(40)); the time between events is eq. (18) in closed form.
It records the candidate end points it meets: zeros of :math:`\lambda_2` left by a soft arc (the
deflection), or zeros of :math:`\dot\lambda_2` (the link velocity), each with its Sturm ``label``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from optimal.vsa.costate import arc_costate
from optimal.vsa.problem import Objective
from optimal.vsa.profiles import ProfilePair
from optimal.vsa.switching import (
    CROSS,
    TURN,
    ZERO,
    NextEvent,
    WalkState,
    interior_switch,
    next_event,
    turning_point,
    turning_switch,
    zero_crossing_switch,
    zero_unresolved_after_turn,
)

FloatArray = npt.NDArray[np.float64]

__all__ = ["ENERGY_LIMIT", "Candidates", "Event", "ExtremalWalk"]

ENERGY_LIMIT = 1e30
"""An extremal whose energy passes this multiple of the initial energy is stopped. For power springs with an
exponent above 1 pumping blows up in finite time (each cycle multiplies the energy by c_2/c_1 while the period
shrinks like E^(-(n-1)/(2(n+1)))): for the cubic preset at about 5.6 s. With linear springs the energy grows
geometrically instead, and passes the limit for the presets at about 78 s. Either way the solver answers
``success=False`` for a final time after the limit is reached, and says which case it is."""

_STATE_FIELDS = ("u", "energy", "amplitude", "x", "fraction", "direction", "offset", "slope", "phase", "zero_done")


@dataclass
class Candidates:
    """Candidate end points met by a walk, one row per event step: arrays of shape (steps, samples)."""

    label: FloatArray
    time: FloatArray
    deflection: FloatArray
    rate: FloatArray
    valid: npt.NDArray[np.bool_]
    blow_up: FloatArray = field(default_factory=lambda: np.empty(0))
    """Per sample: the time at which the energy passed ``ENERGY_LIMIT`` times the initial energy (inf if never)."""


@dataclass
class Event:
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


def _ratio(offset: float, slope: float) -> float:
    return float(offset / slope) if slope != 0.0 else math.copysign(math.inf, offset)


class _Rows:
    """The candidate rows met so far (one row per event step)."""

    def __init__(self) -> None:
        self.data: dict[str, list[FloatArray]] = {"label": [], "time": [], "deflection": [], "rate": [], "valid": []}

    def append(self, mask, label, time, deflection, rate, valid) -> None:  # type: ignore[no-untyped-def]
        rows = self.data
        rows["label"].append(np.where(mask, label, np.nan))
        rows["time"].append(np.where(mask, time, np.nan))
        rows["deflection"].append(np.where(mask, deflection, np.nan))
        rows["rate"].append(np.where(mask, rate, np.nan))
        rows["valid"].append(mask & valid)

    def candidates(self, samples: int, blow_up: FloatArray) -> Candidates:
        arrays = {key: (np.array(value) if value else np.empty((0, samples))) for key, value in self.data.items()}
        result = Candidates(**arrays)  # type: ignore[arg-type]
        result.valid = result.valid.astype(bool)
        result.blow_up = blow_up
        return result


class ExtremalWalk:
    """Walks extremals of the costate along the deflection (eq. (26)-(40)), vectorised over ``psi0``."""

    def __init__(self, profiles: ProfilePair, initial_state: tuple[float, float], objective: Objective) -> None:
        self.profiles = profiles
        self.initial_state = initial_state
        self.objective = objective
        self.inertia = profiles.inertia
        soft = -np.ones(1)
        energy = float(profiles.joint.energy(np.array(initial_state), soft)[0])  # eq. (15)
        amplitude = float(profiles.amplitude(soft, np.array([energy]))[0])
        self.time_scale = amplitude / profiles.joint.peak_rate(energy)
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
            peak = self.profiles.joint.peak_rate(energy)
            x = np.clip(phi0 / amplitude, -1.0, 1.0)
            direction = math.copysign(1.0, rate0) if rate0 != 0.0 else -math.copysign(1.0, phi0)
            alpha = float((abs(rate0) / peak * direction * amplitude / peak / self.time_scale)[0])
            beta = float(0.5 * self._k("slope", first, x, amplitude)[0])
            for angle in (math.atan2(-alpha, beta), math.atan2(alpha, -beta)):
                angle %= 2.0 * math.pi
                if -math.copysign(1.0, math.sin(angle) * lead) == u:
                    out.append(angle)
        return np.array(out)

    def start(self, psi0: FloatArray) -> WalkState:
        r"""Initial arc and its boundary values :math:`(\lambda_{20}, \lambda'_{20})` for each ``psi0``."""
        phi0, rate0 = self.initial_state
        costate = np.sin(psi0)
        scaled_rate0 = np.cos(psi0) / self.time_scale  # lambda_1(0)
        lead = phi0 if phi0 != 0.0 else rate0  # sign of x_1 just after t = 0
        u = -np.sign(costate * lead)
        u = np.where(u == 0.0, -1.0, u)
        energy = self.profiles.joint.energy(np.array([phi0, rate0]), u)
        amplitude = self.profiles.amplitude(u, energy)
        speed = self.profiles.joint.peak_rate(energy)
        x = np.clip(phi0 / amplitude, -1.0, 1.0)
        direction = np.full_like(psi0, math.copysign(1.0, rate0) if rate0 != 0.0 else -math.copysign(1.0, phi0))
        mu = amplitude / speed * scaled_rate0
        offset, slope = self._arc_costate(u, x, direction, costate, mu, amplitude)
        fraction = np.full_like(psi0, abs(rate0)) / speed  # s = |phi_dot| / phi_dot_max
        return WalkState(
            u=u,
            energy=energy,
            amplitude=amplitude,
            peak=speed,
            x=x,
            fraction=fraction,
            direction=direction,
            offset=offset,
            slope=slope,
            phase=self._k("phase_at", u, x, fraction, amplitude),
            time=np.zeros_like(psi0),
            zero_done=np.zeros(psi0.shape, dtype=bool),
            label2=np.floor(psi0 / math.pi) + 1.0,
            label1=np.floor(psi0 / math.pi - 0.5) + 1.0,
        )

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
    ) -> tuple[Candidates, list[Event]]:
        r"""Walk every extremal past ``horizon`` (see :class:`_Progress`), or until candidate ``stop_label``.

        Returns the candidates met and, with ``record``, the events of the first sample. The position on
        an arc is carried as the pair :math:`(\bar x, s)` with :math:`s = |\dot\phi|/\dot\phi_{max}`, and
        events are ordered by the phase :math:`\Theta` of eq. (18), so that a zero of :math:`\lambda_2`
        next to a turning point (the limit :math:`\lambda'_{20} \to 0`, on either side of it) is placed
        as accurately as elsewhere.
        """
        psi0 = np.atleast_1d(np.asarray(psi0, dtype=np.float64))
        # Extremals that have passed the energy limit, or whose arcs underflow at extreme parameters, stay in the
        # arrays (masked out of every event) and may overflow there; what is kept is checked for finiteness later.
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            return self._run(psi0, float(horizon), stop_label, record, max_steps, extra_labels)

    def _run(self, psi0, horizon, stop_label, record, max_steps, extra_labels):  # type: ignore[no-untyped-def]
        state = self.start(psi0)
        progress = _Progress(horizon, stop_label, extra_labels, 40.0 * self.time_scale, ENERGY_LIMIT * state.energy)
        rows, events = _Rows(), []
        for _ in range(max_steps):
            active = progress.active(state, rows, self.objective == "link_velocity")
            if not np.any(active):
                break
            # only the ratio lambda_20 / lambda'_20 matters: keep both of order one
            scale = np.maximum(np.abs(state.offset), np.abs(state.slope))
            scale = np.where(scale > 0.0, scale, 1.0)
            state.offset, state.slope = state.offset / scale, state.slope / scale
            event = next_event(self.profiles, state, active)
            if self.objective == "link_velocity":
                self._link_velocity_candidates(rows, active, state, event)
            after = self._events(rows, active, state, event)
            if record and active[0]:
                events.append(self._record(state, event, after))
            self._advance(state, after, active, event.time)
        else:  # a safeguard: the walk stops, the samples still active are marked as not complete
            progress.blow_up = np.where(active & np.isinf(progress.blow_up), state.time, progress.blow_up)
        return rows.candidates(psi0.size, progress.blow_up), events

    def _events(self, rows: _Rows, active, state: WalkState, event: NextEvent) -> WalkState:  # type: ignore[no-untyped-def]
        """The state after each active extremal's next event (eq. (29)-(40)); records the zeros of lambda_2."""
        after = state.copy()
        after.x, after.fraction, after.phase = event.target.copy(), event.target_speed.copy(), event.target_phase.copy()
        flip_now = event.kind == TURN
        is_zero = active & (event.kind == ZERO)
        is_cross = active & (event.kind == CROSS)
        is_turn = active & (event.kind == TURN)
        # after the jump (29) the next half-swing's zero may sit just after this turning point, unresolved too
        just_after = zero_unresolved_after_turn(self.profiles, state, event, is_turn & event.has_slope & ~event.near_end)
        # lambda'_20 = 0: lambda_2 = s lambda_20 vanishes at the turning points; or a zero unresolved from one
        turn_switch = is_turn & (~event.has_slope | event.near_end | just_after)
        turn_plain = is_turn & ~turn_switch
        lambda2_zero = is_zero | turn_switch
        if self.objective != "link_velocity" and np.any(lambda2_zero):
            deflection = event.target * state.amplitude
            rate = state.direction * state.peak * event.target_speed
            rows.append(lambda2_zero, state.label2, event.time, deflection, rate, state.u < 0.0)
        if np.any(is_zero):
            interior_switch(self.profiles, state, event, after, is_zero, flip_now)
        if np.any(is_cross):
            zero_crossing_switch(self.profiles, state, after, is_cross)
        if np.any(turn_plain):
            turning_point(self.profiles, state, after, turn_plain)
        if np.any(turn_switch):
            turning_switch(self.profiles, state, after, turn_switch)
        after.direction = np.where(flip_now, -state.direction, state.direction)
        # a new half-swing starts with its zero to come, unless the switching just taken was that zero (C)
        after.zero_done = np.where(is_turn, just_after, after.zero_done)
        state.label2 = np.where(lambda2_zero, state.label2 + 1.0, state.label2)
        return after

    @staticmethod
    def _record(state: WalkState, event: NextEvent, after: WalkState) -> Event:
        """The first sample's event, for the arcs of a solution."""
        return Event(
            kind=int(event.kind[0]),
            time=float(event.time[0]),
            control_before=float(state.u[0]),
            control_after=float(after.u[0]),
            deflection=float(event.target[0] * state.amplitude[0]),
            rate=float(state.direction[0] * state.peak[0] * event.target_speed[0]),
            normalised_before=float(event.target[0]),
            normalised_after=float(after.x[0]),
            ratio_before=_ratio(state.offset[0], state.slope[0]),
            ratio_after=_ratio(after.offset[0], after.slope[0]),
            slope_sign=float(np.sign(state.slope[0])),
            energy_after=float(after.energy[0]),
            amplitude_after=float(after.amplitude[0]),
        )

    def _advance(self, state: WalkState, after: WalkState, active, time: FloatArray) -> None:  # type: ignore[no-untyped-def]
        """Move the active extremals to the state after their event."""
        for name in _STATE_FIELDS:
            setattr(state, name, np.where(active, getattr(after, name), getattr(state, name)))
        state.peak = self.profiles.joint.peak_rate(state.energy)
        state.time = np.where(active, time, state.time)

    def _link_velocity_candidates(self, rows: _Rows, active, state: WalkState, event: NextEvent) -> None:  # type: ignore[no-untyped-def]
        r"""Zeros of :math:`\dot\lambda_2` between ``x`` and the event: :math:`\lambda_{20} + C\lambda'_{20} = 0` (28).

        :math:`C` is monotone on each side of the origin and the segment never crosses it, so there
        is at most one; with :math:`\lambda'_{20} = 0` the zero sits at the zero crossing.
        """
        s, k, kind = state, self._k, event.kind
        u, x, amplitude, direction, offset, slope = s.u, s.x, s.amplitude, s.direction, s.offset, s.slope
        side = np.where(x != 0.0, np.sign(x), direction)
        with np.errstate(invalid="ignore"):
            start_rate = np.where(
                x == 0.0, -side * np.inf, k("rate_at", u, np.where(x == 0.0, side, x), s.fraction, amplitude)
            )
            end_rate = np.where(
                kind == CROSS,
                -side * np.inf,
                k("rate_at", u, np.where(kind == CROSS, side, event.target), event.target_speed, amplitude),
            )
            start_sign = np.sign(np.where(np.isinf(start_rate), np.sign(start_rate) * slope, offset + slope * start_rate))
            end_sign = np.sign(np.where(np.isinf(end_rate), np.sign(end_rate) * slope, offset + slope * end_rate))
        inside = active & event.has_slope & (start_sign * end_sign < 0.0)
        at_cross = active & ~event.has_slope & (kind == CROSS)
        point, speed = np.full_like(x, np.nan), np.full_like(x, np.nan)
        if np.any(inside):
            point[inside], speed[inside] = k(
                "rate_inverse_at", u[inside], -event.ratio[inside], side[inside], amplitude[inside]
            )
        point = np.where(at_cross, 0.0, point)
        speed = np.where(at_cross, 1.0, speed)
        found = (inside | at_cross) & np.isfinite(point)
        if not np.any(found):
            return
        safe, safe_speed = np.where(found, point, 0.0), np.where(found, speed, 1.0)
        point_time = s.time + event.arc_time * direction * (k("phase_at", u, safe, safe_speed, amplitude) - s.phase)
        rate = direction * s.peak * safe_speed
        costate = safe_speed * offset + safe_speed * k("integral_at", u, safe, safe_speed, amplitude) * slope
        rows.append(found, s.label1, point_time, safe * amplitude, rate, np.sign(costate) == direction)
        s.label1[:] = np.where(found, s.label1 + 1.0, s.label1)


class _Progress:
    """Which extremals still walk, and when each passed the energy limit.

    With ``stop_label``, a sample walks until it meets that candidate (or the horizon). Without it,
    every sample walks past the horizon until it has met every label that any sample meets before the
    horizon (a root of :math:`t_L = T` between two samples needs :math:`t_L` on both sides, one beyond
    :math:`T`), but at most three labels past its own last one before the horizon: neighbouring samples
    differ by a few labels at :math:`T`, while a sample close to blowing up meets hundreds. Once an
    extremal's energy has passed the limit at :math:`t_b` < horizon, every final time after
    :math:`t_b` is refused (solve, curve), so the others walk only as far as :math:`t_b`.
    """

    def __init__(self, horizon, stop_label, extra_labels, extra_time, limit) -> None:  # type: ignore[no-untyped-def]
        self.horizon, self.stop_label, self.extra_labels = horizon, stop_label, extra_labels
        self.extra_time, self.limit = extra_time, limit
        self.blow_up = np.full(limit.shape, np.inf)
        self.needed = -np.inf
        self.label_at_horizon = np.full(limit.shape, np.inf)

    def active(self, state: WalkState, rows: _Rows, throwing: bool) -> npt.NDArray[np.bool_]:
        """The samples that take another event step."""
        time = state.time
        exploded = ~(state.energy < self.limit)
        self.blow_up = np.where(exploded & np.isinf(self.blow_up), time, self.blow_up)
        label = state.label1 if throwing else state.label2
        if self.stop_label is not None:
            return (label <= self.stop_label) & (time < self.horizon) & ~exploded
        reach = min(self.horizon, float(np.min(self.blow_up)))
        last = rows.data
        if last["label"]:
            early = np.array(last["time"][-1]) <= reach
            if np.any(early & np.isfinite(last["label"][-1])):
                self.needed = max(self.needed, float(np.nanmax(np.where(early, last["label"][-1], np.nan))))
        self.label_at_horizon = np.where((time >= reach) & np.isinf(self.label_at_horizon), label, self.label_at_horizon)
        wanted = np.minimum(self.needed, self.label_at_horizon + 2.0)
        if self.extra_labels is not None:
            wanted = wanted + self.extra_labels
        return ((time < reach) | (label <= wanted)) & (time < 4.0 * reach + self.extra_time) & ~exploded
