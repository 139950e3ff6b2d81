"""The pygame renderers: frame shape and content, headless "human" mode, robustness, the envs end to end."""

from __future__ import annotations

import importlib.util
import math
import os
from types import SimpleNamespace

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")  # before pygame opens a display anywhere in this session
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")

import numpy as np
import pytest

pytest.importorskip("pygame", reason="rendering needs the 'render' extra")

from envs.models.vsa import VariableStiffnessJoint, cubic_spring
from envs.rest_to_rest_rendering import RestToRestRenderer
from envs.rest_to_rest_task import make_rest_to_rest_task
from envs.vsa_rendering import VSARenderer

FPS = 1000  # the "human" clock ticks at this rate, so the tests do not wait on it


@pytest.fixture
def headless(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")


def rest_to_rest_renderer(mode: str = "rgb_array", **task_arguments: object) -> RestToRestRenderer:
    return RestToRestRenderer(mode, FPS, make_rest_to_rest_task(**task_arguments))


def vsa_renderer(mode: str = "rgb_array", joint: VariableStiffnessJoint | None = None) -> VSARenderer:
    return VSARenderer(mode, FPS, SimpleNamespace(joint=joint or VariableStiffnessJoint()))


def changed_columns(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    return np.flatnonzero(np.any(first != second, axis=(0, 2)))


# ---------------------------------------------------------------------- rest to rest
def test_rest_to_rest_frame_is_rgb_array_of_the_screen_size() -> None:
    renderer = rest_to_rest_renderer()
    frame = renderer.render((0.0, 0.0, 0.0, 0.0), 10.0, 0.0)
    assert frame is not None
    assert frame.shape == (400, 600, 3)
    assert frame.dtype == np.uint8
    assert frame.min() == 0 and frame.max() == 255  # black lines on white, not a blank frame
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 5  # coloured blocks and markers
    renderer.close()


def test_rest_to_rest_frames_follow_the_state() -> None:
    renderer = rest_to_rest_renderer()
    at_rest = renderer.render((0.0, 0.0, 0.0, 0.0), 10.0, 0.0)
    moved = renderer.render((5.0, 5.0, 0.0, 0.0), 10.0, 0.0)
    deflected = renderer.render((0.0, 0.5, 0.0, 0.0), 10.0, 0.0)
    assert not np.array_equal(at_rest, moved)
    assert not np.array_equal(at_rest, deflected)
    # Moving the pair by half the track moves pixels on the right half of the frame; a pure deflection does not.
    assert changed_columns(at_rest, moved).max() > 300
    track = slice(60, 300)  # between the printed numbers and the inset bar
    assert changed_columns(at_rest[track], deflected[track]).max() < 300
    # The time is printed.
    later = renderer.render((0.0, 0.0, 0.0, 0.0), 10.0, 3.0)
    assert not np.array_equal(at_rest, later)


def test_rest_to_rest_deflection_is_magnified_so_that_it_shows() -> None:
    for case in "ABC":
        renderer = rest_to_rest_renderer(case=case)
        scale, _ = renderer._view(10.0)
        drawn_static_deflection = renderer.deflection_gain * scale * renderer.task.scales.deflection
        assert drawn_static_deflection >= 0.35 * renderer.spring_rest_length - 1e-9
        assert renderer.deflection_gain >= 1.0
    assert rest_to_rest_renderer(case="A").deflection_gain == 1.0  # 1 m static deflection: in scale
    assert rest_to_rest_renderer(case="C").deflection_gain > 3.0  # 0.25 m: magnified


def test_rest_to_rest_negative_target_and_undamped_joint() -> None:
    renderer = rest_to_rest_renderer(target=-2.0, d=0.0)
    start = renderer.render((0.0, 0.0, 0.0, 0.0), -2.0, 0.0)
    arrived = renderer.render((-2.0, -2.0, 0.0, 0.0), -2.0, 1.0)
    assert start.shape == (400, 600, 3)
    # The start is on the right of the track for a negative target, so the pair moves left.
    assert changed_columns(start[60:300], arrived[60:300]).min() < 200


@pytest.mark.parametrize(
    "state",
    [
        (1e6, -1e6, 0.0, 0.0),
        (-50.0, -49.0, 3.0, 3.0),
        (0.0, 1e3, 0.0, 0.0),
        (math.inf, -math.inf, 0.0, 0.0),
        (math.nan, 0.0, math.nan, 0.0),
        (1e308, 1e308, 0.0, 0.0),
    ],
)
def test_rest_to_rest_states_far_outside_the_range_do_not_crash(state: tuple[float, ...]) -> None:
    frame = rest_to_rest_renderer().render(state, 10.0, 0.0)
    assert frame.shape == (400, 600, 3)


def test_rest_to_rest_rejects_a_state_without_positions() -> None:
    with pytest.raises(ValueError, match="physical_state"):
        rest_to_rest_renderer().render((1.0,), 10.0, 0.0)


# ---------------------------------------------------------------------- VSA
def test_vsa_frame_is_rgb_array_of_the_screen_size() -> None:
    renderer = vsa_renderer()
    frame = renderer.render((0.0, 1.0), 0.0, 0.0)
    assert frame is not None
    assert frame.shape == (500, 500, 3)
    assert frame.dtype == np.uint8
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 5
    renderer.close()


def test_vsa_frames_follow_deflection_and_stiffness() -> None:
    renderer = vsa_renderer()
    upright = renderer.render((0.0, 1.0), -1.0, 0.5)
    deflected = renderer.render((0.8, 1.0), -1.0, 0.5)
    stiff = renderer.render((0.0, 1.0), 1.0, 0.5)
    assert not np.array_equal(upright, deflected)
    assert not np.array_equal(upright, stiff)
    # phi > 0 puts the link at q = -phi, clockwise: below the axis on the screen (y grows downwards).
    below = slice(300, 440)
    assert np.sum(np.any(upright[below] != deflected[below], axis=2)) > 500
    # The stiff spring is drawn darker (and thicker) than the soft one.
    ring = (slice(150, 370), slice(150, 350))
    assert stiff[ring].astype(int).sum() < upright[ring].astype(int).sum()


def test_vsa_accepts_array_actions_and_none() -> None:
    renderer = vsa_renderer()
    as_array = renderer.render(np.array([0.3, -0.2]), np.array([0.5], dtype=np.float32), 1.0)
    as_float = renderer.render((0.3, -0.2), 0.5, 1.0)
    np.testing.assert_array_equal(as_array, as_float)
    no_action = renderer.render((0.3, -0.2), None, 0.0)
    assert no_action.shape == (500, 500, 3)
    clipped = renderer.render((0.3, -0.2), 7.0, 1.0)
    np.testing.assert_array_equal(clipped, renderer.render((0.3, -0.2), 1.0, 1.0))


def test_vsa_spiral_does_not_jump_across_half_a_turn() -> None:
    renderer = vsa_renderer()
    before = renderer.render((math.pi - 0.01, 0.0), 0.0, 0.0)
    after = renderer.render((math.pi + 0.01, 0.0), 0.0, 0.0)
    ring = (slice(165, 350), slice(160, 340))  # the spiral around the axis at (250, 265)
    assert np.mean(np.any(before[ring] != after[ring], axis=2)) < 0.05


@pytest.mark.parametrize("state", [(1e9, 0.0), (-40.0, 1e6), (math.inf, 0.0), (math.nan, math.nan), (1e308, -1e308)])
def test_vsa_states_far_outside_the_range_do_not_crash(state: tuple[float, float]) -> None:
    joint = VariableStiffnessJoint(soft=cubic_spring(4.0), stiff=cubic_spring(16.0))
    frame = vsa_renderer(joint=joint).render(state, 1.0, 0.0)
    assert frame.shape == (500, 500, 3)


def test_vsa_treats_the_task_as_opaque() -> None:
    frame = VSARenderer("rgb_array", FPS, SimpleNamespace(joint=None)).render((0.2, 0.0), 0.0, 0.0)
    assert frame.shape == (500, 500, 3)


# ---------------------------------------------------------------------- both
@pytest.mark.usefixtures("headless")
@pytest.mark.parametrize(
    ("make", "state", "second"),
    [
        (rest_to_rest_renderer, (0.0, 0.0, 0.0, 0.0), 10.0),
        (vsa_renderer, (0.0, 1.0), 0.0),
    ],
)
def test_human_mode_opens_a_window_under_the_dummy_driver_and_returns_none(make, state, second) -> None:
    import pygame

    renderer = make("human")
    assert renderer.render(state, second, 0.0) is None
    assert pygame.display.get_init()
    assert pygame.display.get_surface().get_size() == (renderer.width, renderer.height)
    assert renderer.render(state, second, 0.1) is None
    renderer.close()
    assert not pygame.display.get_init()
    renderer.close()  # idempotent
    assert renderer.render(state, second, 0.2) is None  # and rendering may resume
    renderer.close()


@pytest.mark.parametrize("make", [rest_to_rest_renderer, vsa_renderer])
def test_rgb_array_mode_never_opens_a_window(make) -> None:
    import pygame

    pygame.display.quit()
    renderer = make("rgb_array")
    state = (0.0, 0.0, 0.0, 0.0) if make is rest_to_rest_renderer else (0.0, 1.0)
    renderer.render(state, 10.0 if make is rest_to_rest_renderer else 0.0, 0.0)
    assert not pygame.display.get_init()
    renderer.close()
    renderer.close()


def test_text_survives_pygame_being_shut_down_by_someone_else() -> None:
    import pygame

    renderer = vsa_renderer()
    first = renderer.render((0.2, 0.0), 0.0, 1.0)
    pygame.quit()  # what a classic-control env's close() does
    np.testing.assert_array_equal(renderer.render((0.2, 0.0), 0.0, 1.0), first)


@pytest.mark.parametrize("make", [RestToRestRenderer, VSARenderer])
def test_bad_render_mode_or_fps(make) -> None:
    task = make_rest_to_rest_task() if make is RestToRestRenderer else SimpleNamespace(joint=VariableStiffnessJoint())
    with pytest.raises(ValueError, match="render_mode"):
        make("ansi", FPS, task)
    with pytest.raises(ValueError, match="fps"):
        make("rgb_array", 0, task)


# ---------------------------------------------------------------------- the environments end to end
def test_rest_to_rest_env_renders_end_to_end() -> None:
    from envs.rest_to_rest import ViscoElasticRestToRestEnv

    env = ViscoElasticRestToRestEnv(case="C", render_mode="rgb_array")
    env.reset(seed=0)
    first = env.render()
    for _ in range(20):
        env.step(np.array([1.0], dtype=np.float32))
    later = env.render()
    assert first.shape == later.shape == (400, 600, 3)
    assert first.dtype == np.uint8
    assert not np.array_equal(first, later)
    env.close()
    env.close()


@pytest.mark.usefixtures("headless")
def test_rest_to_rest_env_human_mode() -> None:
    from envs.rest_to_rest import ViscoElasticRestToRestEnv

    env = ViscoElasticRestToRestEnv(render_mode="human")
    env.metadata = {**env.metadata, "render_fps": FPS}
    env.reset(seed=0)
    env.step(np.array([1.0], dtype=np.float32))
    assert env.render() is None
    env.close()


def vsa_env_module():
    """The VSA env module, or a skip while it does not exist yet (an error inside it still fails)."""
    if importlib.util.find_spec("envs.vsa_energy_pumping") is None:
        pytest.skip("envs/vsa_energy_pumping.py does not exist yet")
    return importlib.import_module("envs.vsa_energy_pumping")


def test_vsa_env_renders_end_to_end() -> None:
    env = vsa_env_module().VSAEnergyPumpingEnv(render_mode="rgb_array")
    env.reset(seed=0)
    first = env.render()
    for _ in range(10):
        env.step(np.array([1.0], dtype=np.float32))
    later = env.render()
    assert first.shape == later.shape == (500, 500, 3)
    assert first.dtype == np.uint8
    assert not np.array_equal(first, later)
    env.close()
    env.close()


@pytest.mark.usefixtures("headless")
def test_vsa_env_human_mode() -> None:
    env = vsa_env_module().VSAEnergyPumpingEnv(render_mode="human")
    env.metadata = {**env.metadata, "render_fps": FPS}
    env.reset(seed=0)
    env.step(np.array([-1.0], dtype=np.float32))
    assert env.render() is None
    env.close()


def _centre_marker_column(frame: np.ndarray) -> float:
    """Mean column of the black triangle under the track that marks the centre of mass."""
    row = int(RestToRestRenderer.track_y) + 10
    black = np.flatnonzero(np.all(frame[row] == 0, axis=-1))
    assert black.size > 0
    return float(black.mean())


def test_rest_to_rest_env_draws_the_centre_of_mass_of_the_episodes_own_joint() -> None:
    """A randomised episode (m = 3, b = 1, so m/M = 0.75) is drawn with its masses, not the nominal ones.

    The decoupled state r = 0, phi = 2 puts the centre of mass where the start puts it; the nominal
    masses (m/M = 1/2) would draw it 0.5 m (about 18 px) to the right.
    """
    from envs.rest_to_rest import ViscoElasticRestToRestEnv

    env = ViscoElasticRestToRestEnv(render_mode="rgb_array")
    env.reset()
    at_start = _centre_marker_column(env.render())
    env.reset(options={"parameters": {"m": 3.0, "b": 1.0}, "initial_decoupled_state": [0.0, 2.0, 0.0, 0.0]})
    physical = env.episode_joint.to_physical(env.state)
    assert physical[0] == pytest.approx(-0.5) and physical[1] == pytest.approx(1.5)  # q, theta
    assert _centre_marker_column(env.render()) == pytest.approx(at_start, abs=1.0)
    env.close()
