r"""Pygame renderers of the two environments, in the style of Gymnasium's classic control.

This module is imported by the environments' ``render()`` on first use only, so that stepping an
environment needs no rendering package; it needs the ``render`` extra (pygame).

Both renderers draw every frame on a plain :class:`pygame.Surface`. In ``"rgb_array"`` mode no
window is ever opened (and :mod:`pygame.display` is never initialised), so rendering is safe on a
headless machine; ``render`` returns the frame as an ``(H, W, 3)`` ``uint8`` array. In ``"human"``
mode the frame is shown in a window, the clock is ticked at ``fps`` and ``render`` returns ``None``
(set ``SDL_VIDEODRIVER=dummy`` to run it without a display, as the tests do).

Coordinates are clipped before drawing, so states far outside the normal range (a diverging
policy, an initial state set far away, even NaN) give a frame with an off-screen marker rather
than an error.
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np
import numpy.typing as npt
from gymnasium.error import DependencyNotInstalled

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
try:
    import pygame
    from pygame import gfxdraw
except ImportError as error:  # pragma: no cover - exercised only without the extra
    raise DependencyNotInstalled('pygame is not installed, run `pip install "elastic-joint-gym[render]"`') from error

Color = tuple[int, int, int]
Point = tuple[float, float]

WHITE: Color = (255, 255, 255)
BLACK: Color = (0, 0, 0)
GREY: Color = (150, 150, 150)
LIGHT_GREY: Color = (215, 215, 215)
MOTOR_COLOR: Color = (129, 132, 203)  # the blue of CartPole's cart
LINK_COLOR: Color = (204, 77, 77)  # the red of Pendulum's rod
TARGET_COLOR: Color = (40, 150, 60)
SOFT_COLOR: Color = (90, 160, 225)
STIFF_COLOR: Color = (150, 25, 25)

_COORDINATE_LIMIT = 4000.0
"""Pixel coordinates are clipped to +-this before drawing (pygame's gfxdraw takes 16-bit integers)."""


def _finite(value: Any, default: float = 0.0) -> float:
    """``value`` as a float, NaN replaced by ``default`` and magnitudes capped at 1e150 (no inf)."""
    number = float(np.asarray(value, dtype=np.float64).reshape(-1)[0])
    if math.isnan(number):
        return default
    return float(np.clip(number, -1e150, 1e150))  # differences and products of two stay finite


def _pixel(x: float, y: float) -> tuple[int, int]:
    """Round a point to integer pixels, clipped to a range every pygame primitive accepts."""
    return (
        round(float(np.clip(x, -_COORDINATE_LIMIT, _COORDINATE_LIMIT))),
        round(float(np.clip(y, -_COORDINATE_LIMIT, _COORDINATE_LIMIT))),
    )


def _blend(soft: Color, stiff: Color, fraction: float) -> Color:
    """Linear interpolation between two colours, ``fraction`` in ``[0, 1]``."""
    return tuple(round(a + (b - a) * fraction) for a, b in zip(soft, stiff, strict=True))  # type: ignore[return-value]


class _PygameRenderer:
    """What both renderers share: the surface, the window and clock of ``"human"`` mode, text."""

    metadata_render_modes = ("human", "rgb_array")
    caption = "elastic-joint-gym"

    def __init__(self, render_mode: str, fps: int, size: tuple[int, int]) -> None:
        if render_mode not in self.metadata_render_modes:
            raise ValueError(f"render_mode must be one of {list(self.metadata_render_modes)}, got {render_mode!r}")
        if not fps > 0:
            raise ValueError(f"fps must be > 0, got {fps!r}")
        self.render_mode = render_mode
        self.fps = int(fps)
        self.width, self.height = size
        self.surface = pygame.Surface(size)
        self.screen: Any = None  # the window, "human" mode only, opened on the first frame
        self.clock: Any = None
        self._font: Any = None
        self._small_font: Any = None

    # ------------------------------------------------------------------ text
    def _fonts(self) -> tuple[Any, Any] | None:
        """Return the two fonts, recreated if pygame.font was shut down (e.g. by another env's ``close``)."""
        try:
            if not pygame.font.get_init():
                pygame.font.init()
                self._font = self._small_font = None
            if self._font is None:
                self._font = pygame.font.Font(None, 22)
                self._small_font = pygame.font.Font(None, 18)
        except (pygame.error, NotImplementedError, OSError):  # a pygame built without SDL_ttf: no text
            return None
        return self._font, self._small_font

    def _text(self, text: str, position: Point, color: Color = BLACK, small: bool = False, anchor: str = "topleft") -> None:
        """Draw ``text`` with its ``anchor`` (a :class:`pygame.Rect` attribute name) at ``position``."""
        fonts = self._fonts()
        if fonts is None:
            return
        image = fonts[1 if small else 0].render(text, True, color)
        rect = image.get_rect(**{anchor: _pixel(*position)})
        self.surface.blit(image, rect)

    # ------------------------------------------------------------------ output
    def _finish(self) -> npt.NDArray[np.uint8] | None:
        """Show the frame (``"human"``) or return it as an ``(H, W, 3)`` array (``"rgb_array"``)."""
        if self.render_mode == "rgb_array":
            return np.transpose(np.array(pygame.surfarray.pixels3d(self.surface)), axes=(1, 0, 2))
        if self.screen is None:
            pygame.display.init()
            pygame.display.set_caption(self.caption)
            self.screen = pygame.display.set_mode((self.width, self.height))
        if self.clock is None:
            self.clock = pygame.time.Clock()
        self.screen.blit(self.surface, (0, 0))
        pygame.event.pump()
        self.clock.tick(self.fps)
        pygame.display.flip()
        return None

    def close(self) -> None:
        """Close the window, if one is open; safe to call more than once (and rendering may resume)."""
        if self.screen is not None:
            pygame.display.quit()
            self.screen = None
        self.clock = None


class RestToRestRenderer(_PygameRenderer):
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
        q, theta = _finite(state[0]), _finite(state[1])
        target = _finite(target, default=self._view_target)
        deflection = theta - q
        centre = q + (1.0 - self._link_share) * deflection  # r = (m q + b theta) / M = q + (b/M) phi
        scale, offset = self._view(target)
        self._view_target = target
        gain = self._gain(scale)

        surface = self.surface
        surface.fill(WHITE)
        y = self.track_y
        # Track, start and target markers (the centre of mass is what must reach the target).
        pygame.draw.line(surface, BLACK, _pixel(0, y), _pixel(self.width, y), 2)
        for position, label, color in ((0.0, "0", GREY), (target, f"r_f = {target:g} m", TARGET_COLOR)):
            x = offset + scale * position
            pygame.draw.line(surface, color, _pixel(x, y - 115), _pixel(x, y + 12), 2)
            self._text(label, (x, y - 118), color, small=True, anchor="midbottom")
        if target != 0.0:
            x = offset + scale * target
            flag = [_pixel(x, y - 115), _pixel(x + 18 * math.copysign(1.0, target), y - 107), _pixel(x, y - 99)]
            gfxdraw.filled_polygon(surface, flag, TARGET_COLOR)

        centre_px = offset + scale * centre
        off_screen = 0 if 0.0 <= centre_px <= self.width else (1 if centre_px > self.width else -1)
        centre_px = float(np.clip(centre_px, 0.0, self.width))
        # The deflection in px, bounded so that the spring keeps between 20 % and 250 % of its rest length.
        rest = self.spring_rest_length
        deflection_px = float(np.clip(scale * gain * deflection, -1.5 * rest, 0.8 * rest))
        motor_face = centre_px - rest / 2 + self._link_share * deflection_px  # theta = r + (m/M) phi
        link_face = centre_px + rest / 2 - (1.0 - self._link_share) * deflection_px  # q = r - (b/M) phi

        top = y - self.block_height
        self._block(motor_face - self.block_width, top, MOTOR_COLOR, "b")
        self._block(link_face, top, LINK_COLOR, "m")
        spring_y = y - 0.68 * self.block_height if self._damped else y - 0.5 * self.block_height
        self._zigzag(motor_face, link_face, spring_y)
        if self._damped:
            self._dashpot(motor_face, link_face, y - 0.27 * self.block_height)
        gfxdraw.filled_trigon(
            surface, *_pixel(centre_px, y + 3), *_pixel(centre_px - 7, y + 15), *_pixel(centre_px + 7, y + 15), BLACK
        )
        if off_screen:
            tip = self.width - 4 if off_screen > 0 else 4
            back = tip - 16 * off_screen
            gfxdraw.filled_trigon(surface, tip, round(y - 25), back, round(y - 37), back, round(y - 13), LINK_COLOR)

        ratio = deflection / self._static_deflection
        self._text(f"t = {float(time):.2f} s", (12, 10))
        self._text(f"centre of mass r = {centre:.3f} m", (12, 32), small=True)
        self._text(f"deflection = {deflection:+.3f} m (drawn x{gain:.2g})", (self.width - 12, 10), anchor="topright")
        self._text(f"link q = {q:.3f} m, motor theta = {theta:.3f} m", (self.width - 12, 32), small=True, anchor="topright")
        self._deflection_bar(ratio)
        return self._finish()

    def _block(self, left: float, top: float, color: Color, label: str) -> None:
        corners = [
            _pixel(left, top),
            _pixel(left + self.block_width, top),
            _pixel(left + self.block_width, top + self.block_height),
            _pixel(left, top + self.block_height),
        ]
        gfxdraw.filled_polygon(self.surface, corners, color)
        gfxdraw.aapolygon(self.surface, corners, BLACK)
        self._text(label, (left + self.block_width / 2, top + self.block_height / 2), WHITE, anchor="center")

    def _zigzag(self, start: float, end: float, y: float, coils: int = 7, amplitude: float = 6.0) -> None:
        """Draw a zig-zag spring from ``start`` to ``end`` at height ``y``, with straight leads at both ends."""
        lead = min(6.0, 0.15 * (end - start))
        xs = np.linspace(start + lead, end - lead, 2 * coils + 1)
        ys = y + amplitude * np.array([0.0] + [(-1.0) ** i for i in range(2 * coils - 1)] + [0.0])
        points = [_pixel(start, y)] + [_pixel(x, yy) for x, yy in zip(xs, ys, strict=True)] + [_pixel(end, y)]
        pygame.draw.lines(self.surface, BLACK, False, points, 2)

    def _dashpot(self, start: float, end: float, y: float) -> None:
        """Draw a dashpot: a cylinder fixed to the motor face, a piston rod fixed to the link face."""
        rest = self.spring_rest_length
        cylinder_left, cylinder_right = start + 8.0, start + 8.0 + 0.55 * rest
        half = 6.0
        surface = self.surface
        pygame.draw.line(surface, BLACK, _pixel(start, y), _pixel(cylinder_left, y), 2)
        pygame.draw.lines(
            surface,
            BLACK,
            False,
            [
                _pixel(cylinder_right, y - half),
                _pixel(cylinder_left, y - half),
                _pixel(cylinder_left, y + half),
                _pixel(cylinder_right, y + half),
            ],
            2,
        )
        # At rest the piston sits in the middle of the cylinder; it cannot leave the cylinder.
        piston = end - (rest - 8.0 - 0.275 * rest)
        piston = float(np.clip(piston, cylinder_left + 3.0, min(cylinder_right, end) - 1.0))
        pygame.draw.line(surface, BLACK, _pixel(piston, y - half + 2), _pixel(piston, y + half - 2), 3)
        pygame.draw.line(surface, BLACK, _pixel(piston, y), _pixel(end, y), 2)

    def _deflection_bar(self, ratio: float, limit: float = 2.0) -> None:
        """Draw an inset bar of deflection / static deflection on ``[-limit, limit]``, ticks at the integers."""
        left, right, y, half = 150.0, 450.0, 345.0, 8.0
        centre = (left + right) / 2
        scale = (right - left) / (2 * limit)
        surface = self.surface
        pygame.draw.rect(surface, LIGHT_GREY, pygame.Rect(*_pixel(left, y - half), round(right - left), round(2 * half)))
        value = float(np.clip(ratio, -limit, limit))
        end = centre + scale * value
        color = LINK_COLOR if abs(ratio) > limit else MOTOR_COLOR
        pygame.draw.rect(
            surface, color, pygame.Rect(*_pixel(min(centre, end), y - half), round(abs(end - centre)), round(2 * half))
        )
        for tick in range(-int(limit), int(limit) + 1):
            x = centre + scale * tick
            pygame.draw.line(surface, BLACK, _pixel(x, y - half - 3), _pixel(x, y + half + 3), 1)
            self._text(f"{tick:+d}" if tick else "0", (x, y + half + 4), small=True, anchor="midtop")
        self._text(f"deflection / static deflection = {ratio:+.2f}", (centre, y - half - 5), small=True, anchor="midbottom")


class VSARenderer(_PygameRenderer):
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
        return _pixel(cx + radius * math.cos(angle), cy - radius * math.sin(angle))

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
        deflection = _finite(raw_deflection)
        command = None if u is None else float(np.clip(_finite(u), -1.0, 1.0))
        # Angles are drawn modulo one turn; wrapping a huge angle first keeps cos and sin accurate enough to draw.
        link_angle = math.remainder(-deflection, 2.0 * math.pi)
        # Within a few turns the spiral and the arc follow the deflection itself, so they do not jump at +-pi.
        turns_shown = 2.0 * math.pi * (self.spiral_turns - 0.5)
        unwrapped = -deflection if abs(deflection) <= turns_shown else link_angle

        surface = self.surface
        surface.fill(WHITE)
        # The motor's angle 0 (the undeflected link) as a dashed reference line.
        for start in np.arange(self.motor_radius + 4.0, self.link_length + 20.0, 12.0):
            pygame.draw.line(surface, LIGHT_GREY, self._point(start, 0.0), self._point(start + 6.0, 0.0), 2)
        # Deflection arc from the motor's mark to the link (the shorter way round).
        arc_angle = float(np.clip(unwrapped, -2.0 * math.pi, 2.0 * math.pi))
        if abs(arc_angle) > 1e-3:
            arc = np.linspace(0.0, arc_angle, max(2, int(abs(arc_angle) * 40)))
            pygame.draw.lines(surface, GREY, False, [self._point(150.0, a) for a in arc], 2)
            self._text("phi", self._point(164.0, arc_angle / 2), GREY, small=True, anchor="center")

        # The link: a rod with a bob, pivoting on the motor's axis.
        half_width = 7.0
        normal = link_angle + math.pi / 2
        cx, cy = self.centre
        ux, uy = math.cos(link_angle), -math.sin(link_angle)
        nx, ny = math.cos(normal), -math.sin(normal)
        rod = [
            _pixel(cx + half_width * nx, cy + half_width * ny),
            _pixel(cx + self.link_length * ux + half_width * nx, cy + self.link_length * uy + half_width * ny),
            _pixel(cx + self.link_length * ux - half_width * nx, cy + self.link_length * uy - half_width * ny),
            _pixel(cx - half_width * nx, cy - half_width * ny),
        ]
        gfxdraw.aapolygon(surface, rod, LINK_COLOR)
        gfxdraw.filled_polygon(surface, rod, LINK_COLOR)
        bob = self._point(self.link_length, link_angle)
        gfxdraw.aacircle(surface, *bob, 14, LINK_COLOR)
        gfxdraw.filled_circle(surface, *bob, 14, LINK_COLOR)

        self._spiral(unwrapped, command)

        # The motor, fixed: a disc with its mark at angle 0.
        centre = _pixel(*self.centre)
        gfxdraw.aacircle(surface, *centre, round(self.motor_radius), (90, 90, 90))
        gfxdraw.filled_circle(surface, *centre, round(self.motor_radius), (110, 110, 110))
        pygame.draw.line(surface, BLACK, centre, self._point(self.motor_radius + 6.0, 0.0), 4)
        gfxdraw.filled_circle(surface, *centre, 4, BLACK)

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
            color, width = _blend(SOFT_COLOR, STIFF_COLOR, fraction), round(2 + 4 * fraction)
        pygame.draw.lines(self.surface, color, False, coil, width)
        for joint in (coil[0], coil[-1]):  # round the ends and make the attachments visible
            gfxdraw.filled_circle(self.surface, *joint, max(2, width), color)

    def _stiffness_bar(self, command: float | None) -> None:
        """Draw an inset bar from soft (``u = -1``) to stiff (``u = +1``) with a marker at ``u``."""
        left, right, y, half = 130.0, 370.0, 462.0, 7.0
        steps = 48
        for i in range(steps):
            x0 = left + (right - left) * i / steps
            color = _blend(SOFT_COLOR, STIFF_COLOR, i / (steps - 1))
            pygame.draw.rect(
                self.surface, color, pygame.Rect(*_pixel(x0, y - half), math.ceil((right - left) / steps), round(2 * half))
            )
        self._text("soft", (left - 6, y), small=True, anchor="midright")
        self._text("stiff", (right + 6, y), small=True, anchor="midleft")
        if command is not None:
            x = left + (right - left) * (command + 1.0) / 2.0
            gfxdraw.filled_trigon(
                self.surface, *_pixel(x, y - half - 1), *_pixel(x - 6, y - half - 11), *_pixel(x + 6, y - half - 11), BLACK
            )
