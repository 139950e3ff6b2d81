r"""What every renderer of this package shares, in the style of Gymnasium's classic control.

:class:`PygameRenderer` holds the canvas (a plain :class:`pygame.Surface`), the window and clock of
``"human"`` mode, text, and the drawing primitives the renderers use; each env's own renderer
subclasses it in a module beside the env (:mod:`envs.rest_to_rest_rendering`,
:mod:`envs.vsa_rendering`), so that a new problem draws itself without editing this module.

pygame (the ``render`` extra) is imported here only, by :func:`import_pygame` when the first
renderer is made, as Gymnasium's classic-control envs import it in ``render()``: importing or
stepping an environment needs no rendering package.

In ``"rgb_array"`` mode no window is ever opened (and :mod:`pygame.display` is never initialised),
so rendering is safe on a headless machine; ``render`` returns the frame as an ``(H, W, 3)``
``uint8`` array. In ``"human"`` mode the frame is shown in a window, the clock is ticked at ``fps``
and ``render`` returns ``None`` (set ``SDL_VIDEODRIVER=dummy`` to run it without a display, as the
tests do).

Coordinates are clipped before drawing, so states far outside the normal range (a diverging
policy, an initial state set far away, even NaN) give a frame with an off-screen marker rather
than an error.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from types import ModuleType
from typing import Any

import numpy as np
import numpy.typing as npt
from gymnasium.error import DependencyNotInstalled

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


def finite(value: Any, default: float = 0.0) -> float:
    """``value`` as a float, NaN replaced by ``default`` and magnitudes capped at 1e150 (no inf)."""
    number = float(np.asarray(value, dtype=np.float64).reshape(-1)[0])
    if math.isnan(number):
        return default
    return float(np.clip(number, -1e150, 1e150))  # differences and products of two stay finite


def pixel(x: float, y: float) -> tuple[int, int]:
    """Round a point to integer pixels, clipped to a range every pygame primitive accepts."""
    return (
        round(float(np.clip(x, -_COORDINATE_LIMIT, _COORDINATE_LIMIT))),
        round(float(np.clip(y, -_COORDINATE_LIMIT, _COORDINATE_LIMIT))),
    )


def import_pygame() -> tuple[ModuleType, ModuleType]:
    """Return ``(pygame, pygame.gfxdraw)``, imported on first use: the optional ``render`` extra."""
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    try:
        import pygame  # the optional extra: imported when a renderer is made, never with the envs
        from pygame import gfxdraw
    except ImportError as error:  # pragma: no cover - exercised only without the extra
        raise DependencyNotInstalled('pygame is not installed, run `pip install "elastic-joint-gym[render]"`') from error
    return pygame, gfxdraw


def blend(soft: Color, stiff: Color, fraction: float) -> Color:
    """Linear interpolation between two colours, ``fraction`` in ``[0, 1]``."""
    return tuple(round(a + (b - a) * fraction) for a, b in zip(soft, stiff, strict=True))  # type: ignore[return-value]


class PygameRenderer:
    """What every renderer shares: the canvas and its primitives, the window and clock of ``"human"`` mode, text."""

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
        self.pygame, self.gfxdraw = import_pygame()
        self.surface = self.pygame.Surface(size)
        self.screen: Any = None  # the window, "human" mode only, opened on the first frame
        self.clock: Any = None
        self._font: Any = None
        self._small_font: Any = None

    # ------------------------------------------------------------------ drawing
    def clear(self, color: Color = WHITE) -> None:
        """Fill the whole canvas with ``color``."""
        self.surface.fill(color)

    def line(self, color: Color, start: tuple[int, int], end: tuple[int, int], width: int = 1) -> None:
        """A straight line between two pixels."""
        self.pygame.draw.line(self.surface, color, start, end, width)

    def lines(self, color: Color, points: Sequence[tuple[int, int]], width: int = 1, closed: bool = False) -> None:
        """A polyline through ``points`` (closed back to the first if ``closed``)."""
        self.pygame.draw.lines(self.surface, color, closed, points, width)

    def rect(self, color: Color, corner: tuple[int, int], width: int, height: int) -> None:
        """A filled axis-aligned rectangle with its top-left ``corner``, ``width`` x ``height`` px."""
        self.pygame.draw.rect(self.surface, color, self.pygame.Rect(*corner, width, height))

    def polygon(self, points: Sequence[tuple[int, int]], color: Color) -> None:
        """A filled polygon."""
        self.gfxdraw.filled_polygon(self.surface, points, color)

    def outline(self, points: Sequence[tuple[int, int]], color: Color) -> None:
        """The anti-aliased outline of a polygon."""
        self.gfxdraw.aapolygon(self.surface, points, color)

    def triangle(self, a: tuple[int, int], b: tuple[int, int], c: tuple[int, int], color: Color) -> None:
        """A filled triangle."""
        self.gfxdraw.filled_trigon(self.surface, *a, *b, *c, color)

    def disc(self, centre: tuple[int, int], radius: int, color: Color) -> None:
        """A filled circle."""
        self.gfxdraw.filled_circle(self.surface, *centre, radius, color)

    def circle(self, centre: tuple[int, int], radius: int, color: Color) -> None:
        """The anti-aliased outline of a circle."""
        self.gfxdraw.aacircle(self.surface, *centre, radius, color)

    # ------------------------------------------------------------------ text
    def _fonts(self) -> tuple[Any, Any] | None:
        """Return the two fonts, recreated if pygame.font was shut down (e.g. by another env's ``close``)."""
        try:
            if not self.pygame.font.get_init():
                self.pygame.font.init()
                self._font = self._small_font = None
            if self._font is None:
                self._font = self.pygame.font.Font(None, 22)
                self._small_font = self.pygame.font.Font(None, 18)
        except (self.pygame.error, NotImplementedError, OSError):  # a pygame built without SDL_ttf: no text
            return None
        return self._font, self._small_font

    def _text(self, text: str, position: Point, color: Color = BLACK, small: bool = False, anchor: str = "topleft") -> None:
        """Draw ``text`` with its ``anchor`` (a :class:`self.pygame.Rect` attribute name) at ``position``."""
        fonts = self._fonts()
        if fonts is None:
            return
        image = fonts[1 if small else 0].render(text, True, color)
        rect = image.get_rect(**{anchor: pixel(*position)})
        self.surface.blit(image, rect)

    # ------------------------------------------------------------------ output
    def _finish(self) -> npt.NDArray[np.uint8] | None:
        """Show the frame (``"human"``) or return it as an ``(H, W, 3)`` array (``"rgb_array"``)."""
        if self.render_mode == "rgb_array":
            return np.transpose(np.array(self.pygame.surfarray.pixels3d(self.surface)), axes=(1, 0, 2))
        if self.screen is None:
            self.pygame.display.init()
            self.pygame.display.set_caption(self.caption)
            self.screen = self.pygame.display.set_mode((self.width, self.height))
        if self.clock is None:
            self.clock = self.pygame.time.Clock()
        self.screen.blit(self.surface, (0, 0))
        self.pygame.event.pump()
        self.clock.tick(self.fps)
        self.pygame.display.flip()
        return None

    def close(self) -> None:
        """Close the window, if one is open; safe to call more than once (and rendering may resume)."""
        if self.screen is not None:
            self.pygame.display.quit()
            self.screen = None
        self.clock = None
