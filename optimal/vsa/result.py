r"""The result types of the VSA solvers: one :class:`PumpingSolution` whatever the method, and the curve of Fig. 6.

Method-specific diagnostics live in a typed sub-object, :attr:`PumpingSolution.diagnostics`:
:class:`IndirectDiagnostics` (the costate of the extremal, its re-simulation check, its arcs) for the indirect method of
:mod:`optimal.vsa.indirect`, :class:`DirectDiagnostics` for the direct method of :mod:`optimal.vsa.direct`, or
``None`` when no candidate was found.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from envs.models import validation
from envs.models.numerics import whole_steps
from envs.models.vsa import VariableStiffnessJoint

FloatArray = npt.NDArray[np.float64]

__all__ = ["ArcRecord", "DirectDiagnostics", "IndirectDiagnostics", "PumpingCurve", "PumpingSolution"]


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
class IndirectDiagnostics:
    """What the indirect method knows about its answer: the extremal, the candidates, the re-simulation check."""

    costate_angle: float
    r""":math:`\psi_0` of the optimal extremal (rad)."""
    initial_ratio: float
    r""":math:`r(0) = \lambda_{20}/\lambda'_{20}` of the first arc (:math:`\pm\infty` when :math:`\lambda'_{20} = 0`)."""
    slope_sign: int
    r""":math:`\mathrm{sgn}\,\lambda'_{20}` (constant along the extremal: (34), (38) scale it by positive factors)."""
    candidate_label: int
    r"""Which zero of :math:`\lambda_2` (or :math:`\dot\lambda_2`) ends the trajectory (its Sturm index)."""
    candidates: int
    """Number of candidate trajectories (all labels) ending at :math:`T` found by the bracketing."""
    resimulation_residual: float
    r""":math:`\|x_{walk}(T) - x_{model}(T)\|_\infty / \|x_{walk}(T)\|_\infty`: the extremal walked with eq. (18) and
    (26)-(40) against its switching schedule re-simulated with ``VariableStiffnessJoint.propagate``."""
    time_residual: float
    r""":math:`|t_L(\psi_0) - T|`, s, of the root found."""
    arcs: tuple[ArcRecord, ...] = ()
    """The arcs of the optimal extremal (for Fig. 7)."""


@dataclass(frozen=True)
class DirectDiagnostics:
    """What the direct method knows about its answer: the search it made."""

    polished_starts: int
    """Schedules polished by L-BFGS-B."""
    max_switches: int
    """The largest number of switchings searched."""
    simulated_schedules: int
    """Schedules simulated with the shared model (screening and polishing)."""
    cleaning_change: float
    """Relative change of the objective by removing cancelling switchings from the best schedule."""


@dataclass(frozen=True)
class PumpingSolution:
    """The optimum of a :class:`optimal.vsa.problem.PumpingProblem` by any method, re-simulated with the shared model."""

    success: bool
    """True when the method found an answer that passes its checks (see ``message``; a check, not a proof of optimality)."""
    message: str
    """What happened, in words."""
    nit: int
    """Iterations: of the root finder (indirect), or of L-BFGS-B summed over the polished starts (direct)."""
    fun: float
    r"""The objective value, :math:`|\phi(T)|` or :math:`|\dot\phi(T)|` (NaN only when ``success`` is False)."""
    method: str
    """``'indirect'`` or ``'direct'``."""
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
    diagnostics: IndirectDiagnostics | DirectDiagnostics | None = None
    """The method's own diagnostics (``None`` when no candidate was found)."""
    joint: VariableStiffnessJoint | None = field(default=None, repr=False, compare=False)
    """The joint, for :meth:`sample` and :meth:`env_actions`."""

    @classmethod
    def from_final_state(  # type: ignore[no-untyped-def]
        cls, *, joint: VariableStiffnessJoint, final_state, control_signs, **fields
    ) -> PumpingSolution:
        """A solution whose physical fields are derived from the re-simulated final state ``(phi(T), phi'(T))``."""
        deflection, rate = float(final_state[0]), float(final_state[1])
        value = abs(deflection) if fields["objective"] == "deflection" else abs(rate)
        return cls(
            fun=value,
            max_deflection=abs(deflection),
            final_deflection=deflection,
            final_rate=rate,
            max_link_velocity=abs(rate),
            control_signs=tuple(control_signs),
            potential_energy_soft=float(joint.soft.potential(deflection)),
            potential_energy_stiff=float(joint.stiff.potential(deflection)),
            final_energy=float(joint.energy(np.array([deflection, rate]), float(control_signs[-1]))),
            joint=joint,
            **fields,
        )

    @classmethod
    def failure(  # type: ignore[no-untyped-def]
        cls, *, joint: VariableStiffnessJoint, message: str, nit: int = 0, **fields
    ) -> PumpingSolution:
        """An unsuccessful answer: ``success=False``, the reason in ``message``, no schedule."""
        nan = math.nan
        return cls(
            success=False, message=message, nit=nit, fun=nan, max_deflection=nan, final_deflection=nan, final_rate=nan,
            max_link_velocity=nan, switching_times=(), control_signs=(), potential_energy_soft=nan,
            potential_energy_stiff=nan, final_energy=nan, diagnostics=None, joint=joint, **fields,
        )  # fmt: skip

    # ------------------------------------------------------------------ as a policy
    @property
    def objective_value(self) -> float:
        r""":math:`|\phi(T)|` or :math:`|\dot\phi(T)|`, whichever is maximised (the same as :attr:`fun`)."""
        return self.fun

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
            steps = whole_steps(self.final_time, dt)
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
        """A JSON-ready dictionary (no joint, no arcs); the diagnostics as a nested dictionary."""
        out: dict[str, Any] = {}
        for name in self.__dataclass_fields__:
            if name == "joint":
                continue
            value = getattr(self, name)
            if name == "diagnostics":
                value = None if value is None else _json_ready(value, skip=("arcs",))
            out[name] = _json_value(value)
        return out


def _json_value(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None if math.isnan(value) else ("inf" if value > 0 else "-inf")
    return list(value) if isinstance(value, tuple) else value


def _json_ready(record: Any, skip: tuple[str, ...] = ()) -> dict[str, Any]:
    return {name: _json_value(getattr(record, name)) for name in record.__dataclass_fields__ if name not in skip}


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
    """Per final time (an array, unlike scipy's single flag: a curve is many solves)."""
    objective: str
    """``'deflection'`` or ``'link_velocity'``."""
    message: str = ""
    """What happened, in words (how many final times were solved)."""
    nit: int = 0
    """Iterations of the root finder (regula falsi), over all final times."""

    @property
    def fun(self) -> FloatArray:
        """The objective at each final time (scipy's name; NaN where ``success`` is False)."""
        return self.objective_values
