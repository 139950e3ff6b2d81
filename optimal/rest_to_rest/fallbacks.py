r"""The fallback strategies of the rest-to-rest solver, for joints where three switchings do not certify.

- :meth:`_Fallbacks.continuation_in_damping`: strongly overdamped joints, followed in :math:`\log d` from a
  damping ratio of 2;
- :meth:`_Fallbacks.lp_guess`: the structure (1, 5, 7, ... switchings) and switching times from the dual of
  a discretised LP, refined by :meth:`_Newton.newton_general`;
- :meth:`_Fallbacks.insert_switchings`: two more switchings where the sign condition of a failed extremal
  is violated;
- :meth:`_Fallbacks.two_switching`: the reduced two-switching control of an extremely overdamped joint.

Every answer they produce is certified by :mod:`optimal.rest_to_rest.certificate` or rejected.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import numpy.typing as npt

from envs.models.numerics import steps_covering
from optimal.rest_to_rest.certificate import _Certificate
from optimal.rest_to_rest.discrete import box_inflation_lp
from optimal.rest_to_rest.newton import _Newton
from optimal.rest_to_rest.structures import _alternating, _Candidate

FloatArray = npt.NDArray[np.float64]


class _Fallbacks(_Newton, _Certificate):
    """The strategies tried after the scans of (22)."""

    def insert_switchings(self, candidate: _Candidate, costate: FloatArray) -> _Candidate | None:
        """A guess with two more switchings: a pair at the worst violation of the sign condition."""
        final_time = candidate.final_time
        grid = np.linspace(0.0, final_time, 20001)[1:-1]
        arc = np.searchsorted(candidate.times, grid, side="right")
        sigma = self.joint.input_response(final_time - grid) @ costate
        value = -candidate.signs[arc] * sigma
        worst = int(np.argmin(value))
        if value[worst] >= 0.0:
            return None
        # The violating stretch around the worst point.
        lo = worst
        while lo > 0 and value[lo - 1] < 0.0 and arc[lo - 1] == arc[worst]:
            lo -= 1
        hi = worst
        while hi < grid.size - 1 and value[hi + 1] < 0.0 and arc[hi + 1] == arc[worst]:
            hi += 1
        times = np.sort(np.concatenate([candidate.times, [grid[lo], grid[hi]]]))
        signs = _alternating(candidate.signs[0], times.size + 1)
        return _Candidate(signs, times, final_time, 0, "n-switching")

    # ------------------------------------------------------------------ a direct guess: the dual of a discretised LP
    def lp_guess(self, per_horizon: int = 300, max_steps: int = 6000) -> _Candidate | None:
        r"""Structure and switching times from the dual of a coarse discretised problem (Neustadt's view).

        For :math:`N` zero-order-hold steps of ``dt`` the least box inflation :math:`s` with
        :math:`|x_N - x_f| \le s\,\text{scales}` is a linear program; at the largest infeasible
        :math:`N` its dual multipliers :math:`\eta` separate :math:`x_f` from the reachable set, and
        :math:`\eta^T e^{A s} B` approximates the switching function. Its zeros seed Newton; the
        certificate alone decides. Used only when the scans of (22) do not certify.
        """
        joint = self.joint
        zeta, omega = joint.damping_rate, joint.natural_frequency
        resolution = 2.0 * math.pi / math.sqrt(max(omega * omega - zeta * zeta, 1e-300)) / 16.0 if zeta < omega else math.inf
        horizon = 2.0 * self.T

        def lp(steps: int, dt: float):  # type: ignore[no-untyped-def]
            edges = (steps - np.arange(steps + 1)) * dt
            _, gamma = joint.transition(edges)
            columns = (gamma[:-1] - gamma[1:]).T / self.scales[:, None]  # x_N = sum_k columns_k u_k
            return box_inflation_lp(columns, -self.x_f / self.scales)

        for _ in range(3):
            dt = min(horizon / per_horizon, resolution)
            steps_hi = max(2, steps_covering(horizon, dt))
            if steps_hi > max(max_steps, 8 * per_horizon):
                return None  # a period too short for an LP grid of bounded size over the motion
            result = lp(steps_hi, dt)
            while result.status == 0 and result.fun > 1e-7:
                steps_hi *= 2
                if steps_hi > max(max_steps, 8 * per_horizon):
                    return None
                result = lp(steps_hi, dt)
            if result.status != 0:
                return None
            steps_lo = 1
            while steps_hi - steps_lo > 1:
                middle = (steps_lo + steps_hi) // 2
                trial = lp(middle, dt)
                if trial.status == 0 and trial.fun <= 1e-7:
                    steps_hi = middle
                else:
                    steps_lo = middle
            if steps_hi * dt < 0.5 * horizon or steps_hi < 200:
                break
            if steps_hi <= 4 * per_horizon or dt <= resolution:
                break
            horizon = steps_hi * dt  # too coarse a guess of t_f: redo at ~300 steps over it
        infeasible = lp(steps_lo, dt)
        if infeasible.status != 0:
            return None
        marginals = infeasible.ineqlin.marginals
        eta = (marginals[:4] - marginals[4:]) / self.scales
        final_time = steps_hi * dt
        s = np.linspace(0.0, final_time, 20001)
        sigma = joint.input_response(s) @ eta
        crossings = np.flatnonzero(np.sign(sigma[1:]) * np.sign(sigma[:-1]) < 0)
        if crossings.size == 0:
            return None
        times = np.sort(final_time - 0.5 * (s[crossings] + s[crossings + 1]))
        first = np.sign(sigma[-1])
        # Orient by the LP control on the first steps.
        controls = infeasible.x[:-1]
        if controls.size and np.sign(np.mean(controls[: max(1, controls.size // 20)])) == -first:
            first = -first
        signs = _alternating(float(first), times.size + 1)
        return _Candidate(signs, times, final_time, 0, "n-switching")

    @staticmethod
    def without_close_pairs(guess: _Candidate, pairs: int = 3) -> list[_Candidate]:
        """The guess, then the guess without each of its ``pairs`` closest pairs of adjacent switchings.

        A coarse grid turns a near-tangency of the switching function into a spurious pulse pair.
        """
        out = [guess]
        if guess.times.size < 3:
            return out
        gaps = np.diff(guess.times)
        for i in np.argsort(gaps)[:pairs]:
            times = np.delete(guess.times, [i, i + 1])
            out.append(_Candidate(_alternating(guess.signs[0], times.size + 1), times, guess.final_time, 0, guess.structure))
        return out

    def quick_three(self) -> FloatArray | None:
        """Logit coordinates of a certified three-switching answer from the small scans alone, or ``None``."""
        for y0 in self.quick_starts():
            y, converged = self.newton_three(y0)
            if converged and self.accept(self.three_candidate(y)) is not None:
                return y
        return None

    def continuation_in_damping(
        self, anchor_ratios: tuple[float, ...] = (2.0, 0.5), max_halvings: int = 8
    ) -> FloatArray | None:
        r"""Follow the root of (22) in :math:`\log d` from a joint with a moderate damping ratio :math:`\zeta/\omega`.

        For strongly overdamped joints the slow eigenvalue :math:`\approx\omega^2/(2\zeta)` makes the
        optimum a long motion (the spring's creep has to be cancelled) whose basin is tiny in the
        :math:`(\alpha, \beta)` plane; the optimum depends continuously on :math:`d`, so it is followed
        from the first anchor ratio whose joint the small scans solve, with Newton (Levenberg-Marquardt
        if needed) at each step and the step halved where a step fails. Only the end point is certified.
        """
        joint = self.joint
        ratio = joint.damping_rate / joint.natural_frequency
        distance = self.problem.distance
        for anchor_ratio in anchor_ratios:
            if ratio <= 1.25 * anchor_ratio:
                continue
            d_anchor = joint.d * anchor_ratio / ratio
            anchor = type(self)(replace(self.problem, joint=replace(joint, d=d_anchor), target=distance), 3)
            y = anchor.quick_three()
            self.nit += anchor.nit
            if y is None:
                continue
            y = self._march_damping(y, math.log(d_anchor), math.log(joint.d), max_halvings)
            if y is not None:
                return y
        return None

    def _march_damping(self, y: FloatArray, position: float, end: float, max_halvings: int) -> FloatArray | None:
        joint, distance = self.joint, self.problem.distance
        step = (end - position) / 24.0
        halvings = 0
        while position < end:
            trial = min(end, position + step)
            damped = replace(joint, d=math.exp(trial) if trial < end else joint.d)
            solver = type(self)(replace(self.problem, joint=damped, target=distance), 3)
            y_new, converged = solver.newton_three(y)
            if not converged:
                refined = solver.levenberg_marquardt_three(y)
                converged, y_new = refined is not None, refined if refined is not None else y_new
            self.nit += solver.nit
            if converged:
                position, y = trial, y_new
                step *= 1.5 if halvings == 0 else 1.0
            else:
                halvings += 1
                if halvings > max_halvings:
                    return None
                step *= 0.5
        return y

    # ------------------------------------------------------------------ two switchings (extremely overdamped joints)
    def two_switching(self, guess: _Candidate) -> _Candidate | None:
        r"""The two-switching control that best reaches :math:`x_f` (Gauss-Newton on the times).

        Two switchings cannot reach an arbitrary :math:`x_f` (three unknowns, four conditions), but
        when the slow eigenvalue :math:`\omega^2/(\zeta + \sqrt{\zeta^2 - \omega^2})` is tiny against
        :math:`1/T` the deflection left by the spring's creep is far below the residual tolerance
        (it scales like :math:`(\lambda_{slow} T)^2` static deflections), and the exact optimum would be a
        much slower motion that cancels that creep. Accepted only with residual <= 1e-9 and a certificate
        for the endpoint it reaches.
        """
        from scipy.optimize import least_squares

        signs = guess.signs
        jump = np.diff(signs)

        def residual(z: FloatArray) -> FloatArray:
            times, final_time = z[:2] * self.T, z[2] * self.T
            if not 0.0 < times[0] < times[1] < final_time:
                return np.full(4, 1e3)
            return (self.final_state(signs, times, final_time) - self.x_f) / self.scales

        def jacobian(z: FloatArray) -> FloatArray:
            times, final_time = z[:2] * self.T, z[2] * self.T
            back = final_time - np.concatenate([[0.0], times])
            response = self.joint.input_response(np.maximum(back, 0.0))
            coefficients = np.concatenate([[signs[0]], jump])
            jac = np.empty((4, 3))
            jac[:, :2] = (-(jump[:, None] * response[1:])).T
            jac[:, 2] = coefficients @ response
            return jac * self.T / self.scales[:, None]

        z0 = np.concatenate([guess.times, [guess.final_time]]) / self.T
        fit = least_squares(residual, z0, jac=jacobian, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=400)
        self.nit += int(fit.nfev)
        times, final_time = fit.x[:2] * self.T, float(fit.x[2] * self.T)
        if not 0.0 < times[0] < times[1] < final_time:
            return None
        return _Candidate(signs.copy(), times, final_time, 0, "two-switching")

    def two_switching_costates(self, candidate: _Candidate) -> list[FloatArray]:
        r"""Costates with :math:`\sigma(t_1) = \sigma(t_2) = 0`, :math:`H = 0` and one more condition.

        First the costate without the slow mode (for real eigenvalues :math:`-\eta_s, -\eta_f`,
        :math:`\lambda_\phi = \eta_s\lambda_{\dot\phi}` leaves :math:`\sigma = c_0 + c_1 s + c_2 e^{-\eta_f s}`,
        an extended Chebyshev system with at most two zeros), then ones with a third zero before :math:`t = 0`.
        """
        joint = self.joint
        zeta, omega = joint.damping_rate, joint.natural_frequency
        extra_rows = []
        if zeta > omega:
            slow = omega * omega / (zeta + math.sqrt((zeta - omega) * (zeta + omega)))
            extra_rows.append(np.array([0.0, 1.0, 0.0, -slow]))
        for virtual in (0.01, 0.1, 1.0, 10.0):
            extra_rows.append(joint.input_response(candidate.final_time * (1.0 + virtual)))
        out = []
        for extra in extra_rows:
            rows = np.vstack(
                [joint.input_response(candidate.final_time - candidate.times), extra, candidate.signs[-1] * self.B]
            )
            column = np.max(np.abs(rows), axis=0)
            column[column == 0.0] = 1.0
            try:
                costate = np.linalg.solve(rows / column, np.array([0.0, 0.0, 0.0, -1.0])) / column
            except np.linalg.LinAlgError:
                continue
            if np.all(np.isfinite(costate)):
                out.append(self.normalise_costate(costate, candidate.signs[-1]))
        return out
