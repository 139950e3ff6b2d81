r"""The pygame renderer of the rest-to-rest environment (:mod:`envs.rest_to_rest`).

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
    MOTOR_COLOR,
    TARGET_COLOR,
    WHITE,
    Color,
    PygameRenderer,
    finite,
    pixel,
)


class RestToRestRenderer(PygameRenderer):
    r"""Draw the two-mass visco-elastic joint of :class:`envs.rest_to_rest.ViscoElasticRestToRestEnv`.

    A 600 x 400 frame: the motor block (blue, mass ``b``) and the link block (red, mass ``m``) on
    a horizontal track, joined by a zig-zag spring and, when ``d > 0``, a dashpot side by side; the
    start (``0``) and the target ``r_f`` as vertical markers; the centre of mass :math:`r` as a
    black triangle under the track; the time and the deflection as text; and an inset bar of
    :math:`\phi` divided by the static deflection, on ``[-2, 2]``.

    The track is in scale: the centre of mass of the drawing is at :math:`r`, so the pair arrives
    at the target marker exactly when the task's distance error is zero. The deflection
    :math:`\phi = \theta - q` is a few per cent of ``r_f`` (1 m in case A, 0.25 m in case C, against
    10 m), so it is magnified by :attr:`deflection_gain`, chosen so that the static deflection
    changes the spring's length by at least 35 % of its rest length whatever the joint (the gain is
    never below 1: a deflection already that visible is drawn in scale; it is 1 in case A and 3.4
    in case C at the default 10 m target, and printed on the frame); the
    blocks are placed about the centre of mass as the physics places them,
    :math:`\theta = r + (m/M)\phi` and :math:`q = r - (b/M)\phi`, with :math:`\phi` multiplied by the
    gain and a fixed rest gap between them. The motor is drawn behind (left of) the link, so
    :math:`\phi > 0` compresses the spring. The inset bar shows :math:`\phi` without any gain.

    Parameters
    ----------
    render_mode : str
        ``"human"`` (a window, ``render`` returns ``None``) or ``"rgb_array"``.
    fps : int
        Frame rate of the ``"human"`` window (the clock is ticked at it).
    task : envs.rest_to_rest_task.RestToRestTask
        The task; its nominal ``target`` and ``scales.deflection`` set the view, its ``joint`` is drawn
        until :meth:`render` is given the episode's own.
    """

    caption = "ViscoElasticRestToRest-v0"
    screen_width = 600
    screen_height = 400
    spring_rest_length = 90.0
    """Length of the spring at zero deflection, in px."""
    static_deflection_fraction = 0.35
    """Fraction of the rest length by which the static deflection shortens the drawn spring."""
    block_width = 40.0
    block_height = 50.0
    track_y = 250.0

    def __init__(self, render_mode: str, fps: int, task: Any) -> None:
        super().__init__(render_mode, fps, (self.screen_width, self.screen_height))
        self.task = task
        joint = task.joint
        self._set_joint(joint)
        self._static_deflection = float(task.scales.deflection)
        self._view_target = float(task.target)
        # The assembly reaches L0/2 + block width either side of its centre of mass.
        self._margin_px = self.spring_rest_length / 2 + self.block_width + 30.0

    def _set_joint(self, joint: Any) -> None:
        """Draw ``joint``: its mass ratio places the blocks about the centre of mass, its damping the damper."""
        self._joint = joint
        self._link_share = float(joint.mass_ratio)  # m / M, from the model (eq. (2) of seed 000)
        self._damped = float(joint.d) > 0.0

    # ------------------------------------------------------------------ geometry
    def _view(self, target: float) -> tuple[float, float]:
        """Metres-to-pixels ``(scale, offset)`` that show both the start and the target."""
        low, high = min(0.0, target), max(0.0, target)
        span = max(high - low, 4.0 * self._static_deflection, 1e-9)
        scale = (self.width - 2.0 * self._margin_px) / span
        return scale, self._margin_px - scale * low

    def _gain(self, scale: float) -> float:
        """Magnification of the deflection at ``scale`` px/m: at least 1 (never shrunk)."""
        return max(1.0, self.static_deflection_fraction * self.spring_rest_length / (scale * self._static_deflection))

    @property
    def deflection_gain(self) -> float:
        """Factor by which the deflection is magnified in the drawing (for the last target drawn)."""
        return self._gain(self._view(self._view_target)[0])

    # ------------------------------------------------------------------ drawing
    def render(
        self, physical_state: npt.ArrayLike, target: float, time: float, joint: Any = None
    ) -> npt.NDArray[np.uint8] | None:
        r"""Draw one frame.

        Parameters
        ----------
        physical_state : array_like
            ``(q, theta, q_dot, theta_dot)``: link and motor positions (m) and velocities (m/s).
        target : float
            The episode's target displacement :math:`r_f` in m (may be negative).
        time : float
            Elapsed time in s, printed on the frame.
        joint : envs.models.ViscoElasticJoint, optional
            The episode's joint (its masses place the centre of mass and the blocks; it differs from
            the task's nominal joint when parameters are randomised). Default: the last joint drawn,
            at first the task's.

        Returns
        -------
        numpy.ndarray or None
            The ``(400, 600, 3)`` ``uint8`` frame in ``"rgb_array"`` mode, ``None`` in ``"human"`` mode.
        """
        if joint is not None and joint is not self._joint:
            self._set_joint(joint)
        state = np.asarray(physical_state, dtype=np.float64).reshape(-1)
        if state.size < 2:
            raise ValueError(f"physical_state must be (q, theta, q_dot, theta_dot), got shape {np.shape(physical_state)}")
        q, theta = finite(state[0]), finite(state[1])
        target = finite(target, default=self._view_target)
        deflection = theta - q
        centre = q + (1.0 - self._link_share) * deflection  # r = (m q + b theta) / M = q + (b/M) phi
        scale, offset = self._view(target)
        self._view_target = target
        gain = self._gain(scale)

        self.clear(WHITE)
        self._track(target, scale, offset)
        self._assembly(offset + scale * centre, scale * gain * deflection)
        self._text(f"t = {float(time):.2f} s", (12, 10))
        self._text(f"centre of mass r = {centre:.3f} m", (12, 32), small=True)
        self._text(f"deflection = {deflection:+.3f} m (drawn x{gain:.2g})", (self.width - 12, 10), anchor="topright")
        self._text(f"link q = {q:.3f} m, motor theta = {theta:.3f} m", (self.width - 12, 32), small=True, anchor="topright")
        self._deflection_bar(deflection / self._static_deflection)
        return self._finish()

    def _track(self, target: float, scale: float, offset: float) -> None:
        """Draw the track, the start and target markers (the centre of mass is what must reach the target)."""
        y = self.track_y
        self.line(BLACK, pixel(0, y), pixel(self.width, y), 2)
        for position, label, color in ((0.0, "0", GREY), (target, f"r_f = {target:g} m", TARGET_COLOR)):
            x = offset + scale * position
            self.line(color, pixel(x, y - 115), pixel(x, y + 12), 2)
            self._text(label, (x, y - 118), color, small=True, anchor="midbottom")
        if target != 0.0:
            x = offset + scale * target
            flag = [pixel(x, y - 115), pixel(x + 18 * math.copysign(1.0, target), y - 107), pixel(x, y - 99)]
            self.polygon(flag, TARGET_COLOR)

    def _assembly(self, centre_px: float, deflection_px: float) -> None:
        """Draw the blocks, spring and damper about the centre of mass at ``centre_px``, an arrow if it is off screen."""
        y = self.track_y
        off_screen = 0 if 0.0 <= centre_px <= self.width else (1 if centre_px > self.width else -1)
        centre_px = float(np.clip(centre_px, 0.0, self.width))
        # The deflection in px, bounded so that the spring keeps between 20 % and 250 % of its rest length.
        rest = self.spring_rest_length
        deflection_px = float(np.clip(deflection_px, -1.5 * rest, 0.8 * rest))
        motor_face = centre_px - rest / 2 + self._link_share * deflection_px  # theta = r + (m/M) phi
        link_face = centre_px + rest / 2 - (1.0 - self._link_share) * deflection_px  # q = r - (b/M) phi

        top = y - self.block_height
        self._block(motor_face - self.block_width, top, MOTOR_COLOR, "b")
        self._block(link_face, top, LINK_COLOR, "m")
        spring_y = y - 0.68 * self.block_height if self._damped else y - 0.5 * self.block_height
        self._zigzag(motor_face, link_face, spring_y)
        if self._damped:
            self._dashpot(motor_face, link_face, y - 0.27 * self.block_height)
        self.triangle(pixel(centre_px, y + 3), pixel(centre_px - 7, y + 15), pixel(centre_px + 7, y + 15), BLACK)
        if off_screen:
            tip = self.width - 4 if off_screen > 0 else 4
            back = tip - 16 * off_screen
            self.triangle((tip, round(y - 25)), (back, round(y - 37)), (back, round(y - 13)), LINK_COLOR)

    def _block(self, left: float, top: float, color: Color, label: str) -> None:
        corners = [
            pixel(left, top),
            pixel(left + self.block_width, top),
            pixel(left + self.block_width, top + self.block_height),
            pixel(left, top + self.block_height),
        ]
        self.polygon(corners, color)
        self.outline(corners, BLACK)
        self._text(label, (left + self.block_width / 2, top + self.block_height / 2), WHITE, anchor="center")

    def _zigzag(self, start: float, end: float, y: float, coils: int = 7, amplitude: float = 6.0) -> None:
        """Draw a zig-zag spring from ``start`` to ``end`` at height ``y``, with straight leads at both ends."""
        lead = min(6.0, 0.15 * (end - start))
        xs = np.linspace(start + lead, end - lead, 2 * coils + 1)
        ys = y + amplitude * np.array([0.0] + [(-1.0) ** i for i in range(2 * coils - 1)] + [0.0])
        points = [pixel(start, y)] + [pixel(x, yy) for x, yy in zip(xs, ys, strict=True)] + [pixel(end, y)]
        self.lines(BLACK, points, 2)

    def _dashpot(self, start: float, end: float, y: float) -> None:
        """Draw a dashpot: a cylinder fixed to the motor face, a piston rod fixed to the link face."""
        rest = self.spring_rest_length
        cylinder_left, cylinder_right = start + 8.0, start + 8.0 + 0.55 * rest
        half = 6.0
        self.line(BLACK, pixel(start, y), pixel(cylinder_left, y), 2)
        cylinder = [
            pixel(cylinder_right, y - half),
            pixel(cylinder_left, y - half),
            pixel(cylinder_left, y + half),
            pixel(cylinder_right, y + half),
        ]
        self.lines(BLACK, cylinder, 2)
        # At rest the piston sits in the middle of the cylinder; it cannot leave the cylinder.
        piston = end - (rest - 8.0 - 0.275 * rest)
        piston = float(np.clip(piston, cylinder_left + 3.0, min(cylinder_right, end) - 1.0))
        self.line(BLACK, pixel(piston, y - half + 2), pixel(piston, y + half - 2), 3)
        self.line(BLACK, pixel(piston, y), pixel(end, y), 2)

    def _deflection_bar(self, ratio: float, limit: float = 2.0) -> None:
        """Draw an inset bar of deflection / static deflection on ``[-limit, limit]``, ticks at the integers."""
        left, right, y, half = 150.0, 450.0, 345.0, 8.0
        centre = (left + right) / 2
        scale = (right - left) / (2 * limit)
        self.rect(LIGHT_GREY, pixel(left, y - half), round(right - left), round(2 * half))
        value = float(np.clip(ratio, -limit, limit))
        end = centre + scale * value
        color = LINK_COLOR if abs(ratio) > limit else MOTOR_COLOR
        self.rect(color, pixel(min(centre, end), y - half), round(abs(end - centre)), round(2 * half))
        for tick in range(-int(limit), int(limit) + 1):
            x = centre + scale * tick
            self.line(BLACK, pixel(x, y - half - 3), pixel(x, y + half + 3), 1)
            self._text(f"{tick:+d}" if tick else "0", (x, y + half + 4), small=True, anchor="midtop")
        self._text(f"deflection / static deflection = {ratio:+.2f}", (centre, y - half - 5), small=True, anchor="midbottom")
