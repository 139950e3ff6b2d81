r"""The soft and stiff profiles of one VSA joint, selected elementwise by the control ``u`` (-1 soft, +1 stiff)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from envs.models.vsa import PowerSpring, SpringProfile, VariableStiffnessJoint
from optimal.vsa.costate import kernel_for
from optimal.vsa.kernel import ArcKernel

FloatArray = npt.NDArray[np.float64]

__all__ = ["ProfilePair"]


class ProfilePair:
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
