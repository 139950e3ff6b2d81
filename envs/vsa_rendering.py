r"""The pygame renderer of the VSA environments (:mod:`envs.vsa_energy_pumping`).

The parts every renderer shares are in :mod:`envs.rendering`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from envs.rendering import (
    BLACK,
    GREY,
    LIGHT_GREY,
    LINK_COLOR,
    SOFT_COLOR,
    STIFF_COLOR,
    WHITE,
    PygameRenderer,
    blend,
    finite,
    pixel,
)


class VSARenderer(PygameRenderer):
    r"""Draw the variable-stiffness joint of the VSA energy-pumping environment.

    A 500 x 500 frame, seen from above: the motor, fixed at angle 0, is a grey disc with a black
    mark at angle 0 (pointing right; angles are counter-clockwise); the link is a red rod rotated to
    :math:`q = \theta - \phi = -\phi` rad about the same axis; a spiral (clock) spring joins the
    motor's shaft at angle 0 to the link, so that it winds up or unwinds as the link deflects. The
    spring's colour and thickness show the commanded stiffness: light blue and thin for
    ``u = -1`` (soft, :math:`\tau_1`), dark red and thick for ``u = +1`` (stiff, :math:`\tau_2`),
    blended in between as eq. (1) of seed 001 blends the profiles; an inset bar shows ``u`` too. An
    arc from the motor's mark to the link marks the deflection; the time, :math:`\phi`,
    :math:`\dot\phi`, ``u`` and the joint's instantaneous stiffness are printed.

    Parameters
    ----------
    render_mode : str
        ``"human"`` (a window, ``render`` returns ``None``) or ``"rgb_array"``.
    fps : int
        Frame rate of the ``"human"`` window (the clock is ticked at it).
    task : object
        The VSA task; only ``task.joint`` (an :class:`envs.models.vsa.VariableStiffnessJoint`) is
        used, for the printed stiffness.
    """

    caption = "VSAEnergyPumping-v0"
    screen_size = 500
    link_length = 190.0
    motor_radius = 28.0
    spiral_inner_radius = 34.0
    spiral_outer_radius = 78.0
    spiral_turns = 3

    def __init__(self, render_mode: str, fps: int, task: Any) -> None:
        super().__init__(render_mode, fps, (self.screen_size, self.screen_size))
        self.task = task
        self.joint = getattr(task, "joint", None)
        self.centre = (self.screen_size / 2, self.screen_size / 2 + 15)

    def _point(self, radius: float, angle: float) -> tuple[int, int]:
        """Screen pixel at ``radius`` px and counter-clockwise ``angle`` rad from the right."""
        cx, cy = self.centre
        return pixel(cx + radius * math.cos(angle), cy - radius * math.sin(angle))

    def _stiffness(self, deflection: float, u: float) -> float | None:
        """Return the joint's instantaneous stiffness in N m/rad, or ``None`` if it cannot be evaluated."""
        try:
            value = float(np.asarray(self.joint.stiffness(deflection, u)).reshape(-1)[0])  # type: ignore[union-attr]
        except Exception:  # an opaque task or a user profile that fails: the frame goes without it
            return None
        return value if math.isfinite(value) else None

    def render(self, state: npt.ArrayLike, u: Any, time: float) -> npt.NDArray[np.uint8] | None:
        r"""Draw one frame.

        Parameters
        ----------
        state : array_like
            ``(phi, phi_dot)``: the deflection (rad) and its rate (rad/s); the link is at ``-phi``.
        u : float or array_like or None
            The stiffness command in ``[-1, 1]`` (clipped); ``None`` (no action yet, e.g. after
            ``reset``) draws the spring in a neutral grey.
        time : float
            Elapsed time in s, printed on the frame.

        Returns
        -------
        numpy.ndarray or None
            The ``(500, 500, 3)`` ``uint8`` frame in ``"rgb_array"`` mode, ``None`` in ``"human"`` mode.
        """
        values = np.asarray(state, dtype=np.float64).reshape(-1)
        if values.size < 1:
            raise ValueError(f"state must be (phi, phi_dot), got shape {np.shape(state)}")
        raw_deflection = float(values[0])
        raw_rate = float(values[1]) if values.size > 1 else float("nan")
        deflection = finite(raw_deflection)
        command = None if u is None else float(np.clip(finite(u), -1.0, 1.0))
        # Angles are drawn modulo one turn; wrapping a huge angle first keeps cos and sin accurate enough to draw.
        link_angle = math.remainder(-deflection, 2.0 * math.pi)
        # Within a few turns the spiral and the arc follow the deflection itself, so they do not jump at +-pi.
        turns_shown = 2.0 * math.pi * (self.spiral_turns - 0.5)
        unwrapped = -deflection if abs(deflection) <= turns_shown else link_angle

        self.clear(WHITE)
        self._reference_and_arc(unwrapped)
        self._link(link_angle)
        self._spiral(unwrapped, command)
        self._motor()
        self._text(f"t = {float(time):.2f} s", (12, 10))
        self._text(f"phi = {raw_deflection:+.3f} rad", (self.width - 12, 10), anchor="topright")
        self._text(f"phi' = {raw_rate:+.3f} rad/s", (self.width - 12, 32), small=True, anchor="topright")
        if command is None:
            self._text("u: none yet", (12, 32), small=True)
        else:
            stiffness = self._stiffness(deflection, command) if self.joint is not None else None
            label = f"u = {command:+.2f}" + ("" if stiffness is None else f", stiffness {stiffness:.3g} N m/rad")
            self._text(label, (12, 32), small=True)
        self._stiffness_bar(command)
        return self._finish()

    def _reference_and_arc(self, angle: float) -> None:
        """Draw the motor's angle 0 as a dashed line and the deflection arc from it to the link at ``angle``."""
        for start in np.arange(self.motor_radius + 4.0, self.link_length + 20.0, 12.0):
            self.line(LIGHT_GREY, self._point(start, 0.0), self._point(start + 6.0, 0.0), 2)
        arc_angle = float(np.clip(angle, -2.0 * math.pi, 2.0 * math.pi))
        if abs(arc_angle) > 1e-3:
            arc = np.linspace(0.0, arc_angle, max(2, int(abs(arc_angle) * 40)))
            self.lines(GREY, [self._point(150.0, a) for a in arc], 2)
            self._text("phi", self._point(164.0, arc_angle / 2), GREY, small=True, anchor="center")

    def _link(self, link_angle: float) -> None:
        """Draw the link: a rod with a bob, pivoting on the motor's axis, at ``link_angle`` rad."""
        half_width = 7.0
        normal = link_angle + math.pi / 2
        cx, cy = self.centre
        ux, uy = math.cos(link_angle), -math.sin(link_angle)
        nx, ny = math.cos(normal), -math.sin(normal)
        rod = [
            pixel(cx + half_width * nx, cy + half_width * ny),
            pixel(cx + self.link_length * ux + half_width * nx, cy + self.link_length * uy + half_width * ny),
            pixel(cx + self.link_length * ux - half_width * nx, cy + self.link_length * uy - half_width * ny),
            pixel(cx - half_width * nx, cy - half_width * ny),
        ]
        self.outline(rod, LINK_COLOR)
        self.polygon(rod, LINK_COLOR)
        bob = self._point(self.link_length, link_angle)
        self.circle(bob, 14, LINK_COLOR)
        self.disc(bob, 14, LINK_COLOR)

    def _motor(self) -> None:
        """Draw the motor, fixed: a disc with its mark at angle 0."""
        centre = pixel(*self.centre)
        self.circle(centre, round(self.motor_radius), (90, 90, 90))
        self.disc(centre, round(self.motor_radius), (110, 110, 110))
        self.line(BLACK, centre, self._point(self.motor_radius + 6.0, 0.0), 4)
        self.disc(centre, 4, BLACK)

    def _spiral(self, link_angle: float, command: float | None) -> None:
        """Draw the spiral spring from the motor shaft (angle 0) to the link (at ``link_angle``, rad)."""
        sweep = 2.0 * math.pi * self.spiral_turns + link_angle  # winds up for q > 0, unwinds for q < 0
        points = 12 * (self.spiral_turns + 1) * 6
        s = np.linspace(0.0, 1.0, points)
        radius = self.spiral_inner_radius + (self.spiral_outer_radius - self.spiral_inner_radius) * s
        coil = [self._point(r, a) for r, a in zip(radius, s * sweep, strict=True)]
        if command is None:
            color, width = GREY, 3
        else:
            fraction = (command + 1.0) / 2.0
            color, width = blend(SOFT_COLOR, STIFF_COLOR, fraction), round(2 + 4 * fraction)
        self.lines(color, coil, width)
        for joint in (coil[0], coil[-1]):  # round the ends and make the attachments visible
            self.disc(joint, max(2, width), color)

    def _stiffness_bar(self, command: float | None) -> None:
        """Draw an inset bar from soft (``u = -1``) to stiff (``u = +1``) with a marker at ``u``."""
        left, right, y, half = 130.0, 370.0, 462.0, 7.0
        steps = 48
        for i in range(steps):
            x0 = left + (right - left) * i / steps
            color = blend(SOFT_COLOR, STIFF_COLOR, i / (steps - 1))
            self.rect(color, pixel(x0, y - half), math.ceil((right - left) / steps), round(2 * half))
        self._text("soft", (left - 6, y), small=True, anchor="midright")
        self._text("stiff", (right + 6, y), small=True, anchor="midleft")
        if command is not None:
            x = left + (right - left) * (command + 1.0) / 2.0
            self.triangle(pixel(x, y - half - 1), pixel(x - 6, y - half - 11), pixel(x + 6, y - half - 11), BLACK)
