r"""Newton's method on the switching times of the rest-to-rest problem (seed 000).

- :meth:`_Newton.newton_three`: damped Newton on the two conditions (22),
  :math:`\phi(t_f) = \dot\phi(t_f) = 0`, of the three-switching law in logit coordinates (the rigid
  body's conditions hold for every admissible :math:`(\alpha, \beta)` by eq. (24)-(27)), with the
  analytic Jacobian of :mod:`optimal.rest_to_rest.structures`;
- :meth:`_Newton.levenberg_marquardt_three`: the same equations by Levenberg-Marquardt, where Newton's
  steps are too poorly conditioned (strongly overdamped joints);
- :meth:`_Newton.newton_general`: Newton on the square system of any number of switchings,
  :math:`(x(t_f) - x_f)/s = 0`, :math:`\sigma(t_i) = 0`, :math:`H(t_f) = 0`, in the switching times,
  the final time and the costate.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from optimal.rest_to_rest.structures import _Candidate, _SolverBase

FloatArray = npt.NDArray[np.float64]


class _Newton(_SolverBase):
    """Newton (and Levenberg-Marquardt) on the switching times."""

    def newton_three(self, y0: FloatArray, max_iterations: int = 60) -> tuple[FloatArray, bool]:
        """Damped Newton on eq. (22) from logit coordinates ``y0`` (the Jacobian only at accepted points)."""
        y = np.array(y0, dtype=np.float64)
        residual, _, _ = self._three_residual(y, jacobian=False)
        norm = float(np.max(np.abs(residual)))
        for _ in range(max_iterations):
            self.nit += 1
            if norm < 1e-14:
                return y, True
            if not math.isfinite(norm):
                return y, False
            jac = self._three_jacobian(y)
            if jac is None or not np.all(np.isfinite(jac)):
                return y, False
            try:
                step = -np.linalg.solve(jac, residual)
            except np.linalg.LinAlgError:
                step = -np.linalg.lstsq(jac, residual, rcond=None)[0]
            if not np.all(np.isfinite(step)):
                return y, False
            step *= min(1.0, 4.0 / max(1e-300, float(np.max(np.abs(step)))))
            scale = 1.0
            while scale > 1e-4:
                trial = y + scale * step
                trial_residual, _, final_time = self._three_residual(trial, jacobian=False)
                trial_norm = float(np.max(np.abs(trial_residual)))
                if math.isfinite(final_time) and trial_norm < (1.0 - 1e-4 * scale) * norm:
                    break
                scale *= 0.5
            else:
                return y, norm < 1e-11
            y, residual, norm = trial, trial_residual, trial_norm
            if np.max(np.abs(scale * step)) < 1e-15 * (1.0 + np.max(np.abs(y))):
                return y, norm < 1e-11
        return y, norm < 1e-11

    def levenberg_marquardt_three(self, y0: FloatArray) -> FloatArray | None:
        """Levenberg-Marquardt on (22) from ``y0``; returns the end point if it solves (22) to 1e-12."""
        from scipy.optimize import least_squares

        def residual(y: FloatArray) -> FloatArray:
            value = self._three_residual(y, jacobian=False)[0]
            return value if np.all(np.isfinite(value)) else np.full(2, 1e3)

        def jacobian(y: FloatArray) -> FloatArray:
            jac = self._three_residual(y)[1]
            return jac if jac is not None and np.all(np.isfinite(jac)) else np.eye(2)

        try:
            fit = least_squares(residual, y0, jac=jacobian, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=300)
        except (ValueError, FloatingPointError):
            return None
        self.nit += int(fit.nfev)
        return fit.x if np.max(np.abs(fit.fun)) < 1e-12 and np.all(np.abs(fit.x) < 60.0) else None

    # ------------------------------------------------------------------ general structure (any n)
    def newton_general(self, candidate: _Candidate, max_iterations: int = 60) -> _Candidate | None:
        r"""Newton on the square system in :math:`(t_1, \dots, t_n, t_f, \lambda_f)`.

        Equations: :math:`(x(t_f) - x_f)/s = 0` (4), :math:`\sigma(t_i) = 0` (n), :math:`H(t_f) = 0` (1).
        """
        signs = candidate.signs
        n = candidate.times.size
        jump = np.diff(signs)  # u_i - u_{i-1} at each switching time
        costate = self.costate(candidate) if candidate.costate is None else candidate.costate
        column = np.concatenate([np.full(n + 1, self.T), np.maximum(np.abs(costate), 1e-300)])
        z = np.concatenate([candidate.times, [candidate.final_time], costate]) / column
        A = self.joint.state_matrix

        def system(z: FloatArray) -> tuple[FloatArray, FloatArray] | None:
            v = z * column
            times, final_time, lam = v[:n], v[n], v[n + 1 :]
            if np.any(np.diff(np.concatenate([[0.0], times, [final_time]])) <= 0.0):
                return None
            back = final_time - np.concatenate([[0.0], times])
            _, gamma = self.joint.transition(back)
            response = self.joint.input_response(back)
            coefficients = np.concatenate([[signs[0]], jump])
            x = coefficients @ gamma
            f = np.empty(n + 5)
            f[:4] = (x - self.x_f) / self.scales
            sw = response[1:]
            f[4 : 4 + n] = sw @ lam
            f[4 + n] = 1.0 + signs[-1] * (lam @ self.B)
            jac = np.zeros((n + 5, n + 5))
            # d x / d t_i = -(u_i - u_{i-1}) e^{A (t_f - t_i)} B ; d x / d t_f = sum_i c_i e^{A(t_f - t_i)} B
            jac[:4, :n] = (-(jump[:, None] * sw)).T / self.scales[:, None]
            jac[:4, n] = (coefficients @ response) / self.scales
            d_sw = sw @ A.T  # d/ds e^{As}B = A e^{As} B
            jac[4 : 4 + n, :n] = np.diag(-(d_sw @ lam))
            jac[4 : 4 + n, n] = d_sw @ lam
            jac[4 : 4 + n, n + 1 :] = sw
            jac[4 + n, n + 1 :] = signs[-1] * self.B
            return f, jac * column[None, :]

        evaluated = system(z)
        if evaluated is None:
            return None
        f, jac = evaluated
        norm = float(np.max(np.abs(f)))
        for _ in range(max_iterations):
            self.nit += 1
            if norm < 1e-13:
                break
            step = -np.linalg.lstsq(jac, f, rcond=None)[0]
            if not np.all(np.isfinite(step)):
                return None
            scale = 1.0
            while scale > 1e-6:
                trial = z + scale * step
                evaluated = system(trial)
                if evaluated is not None and float(np.max(np.abs(evaluated[0]))) < (1.0 - 1e-4 * scale) * norm:
                    break
                scale *= 0.5
            else:
                break
            z = trial
            f, jac = evaluated  # type: ignore[misc]
            norm = float(np.max(np.abs(f)))
        if norm > 1e-10:
            return None
        v = z * column
        return _Candidate(signs, v[:n], float(v[n]), 0, "n-switching", costate=v[n + 1 :])
