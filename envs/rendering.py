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
    from pygame import gfxdraw  # noqa: F401 - the renderers of the envs import it from here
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
