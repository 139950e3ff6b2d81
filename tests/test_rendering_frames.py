"""The frames are the same pixels as before the renderers were split out of ``envs/rendering.py``.

``FRAME_SHA256`` holds the SHA-256 of the bytes of each ``rgb_array`` frame drawn by :func:`frames`.
The hashes were produced by running :func:`frames` on the code of commit ``d360254`` (the last
commit with both renderers in one module, ``envs/rendering.py``), checked out in a temporary
worktree (``git worktree add /tmp/old-render d360254``, ``PYTHONPATH=/tmp/old-render``), with
pygame 2.6.1 (SDL 2.28.4, its bundled font). Text is drawn with pygame's default font, so another
pygame build may draw other pixels: the test is skipped there rather than compared.
"""

from __future__ import annotations

import hashlib
import math
import os
import subprocess
import sys
from collections.abc import Callable
from types import SimpleNamespace
from typing import Any

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("pygame", reason="rendering needs the 'render' extra")

import pygame

import envs
from envs.models.vsa import VariableStiffnessJoint, cubic_spring
from envs.rest_to_rest_rendering import RestToRestRenderer
from envs.rest_to_rest_task import make_rest_to_rest_task
from envs.vsa_rendering import VSARenderer

PYGAME_VERSION = "2.6.1"
"""The pygame version the hashes were drawn with."""


def _digest(frame: np.ndarray) -> str:
    assert frame.dtype == np.uint8 and frame.ndim == 3
    return hashlib.sha256(np.ascontiguousarray(frame).tobytes()).hexdigest()


def _env_frames(env_id: str) -> list[np.ndarray]:
    """The frame after ``reset(seed=0)`` and after each of 5 steps of seeded random actions."""
    env = gym.make(env_id, render_mode="rgb_array")
    try:
        # a fixed preset's paper start, as drawn before the presets drew their starts (issue 26)
        env.reset(seed=0, options={"start": "nominal"} if env_id in envs.START_REGIONS else None)
        env.action_space.seed(0)
        shown = [env.render()]
        for _ in range(5):
            env.step(env.action_space.sample())
            shown.append(env.render())
        return shown
    finally:
        env.close()


def _renderer_frames(rest_to_rest: Callable[..., Any], vsa: Callable[..., Any]) -> dict[str, np.ndarray]:
    """Frames at states the envs seldom reach: no damper, off screen, NaN, no action, a cubic spring."""
    undamped = rest_to_rest("rgb_array", 1000, make_rest_to_rest_task(target=-2.0, d=0.0))
    damped = rest_to_rest("rgb_array", 1000, make_rest_to_rest_task(case="C"))
    linear = vsa("rgb_array", 1000, SimpleNamespace(joint=VariableStiffnessJoint()))
    cubic = vsa(
        "rgb_array", 1000, SimpleNamespace(joint=VariableStiffnessJoint(soft=cubic_spring(4.0), stiff=cubic_spring(16.0)))
    )
    opaque = vsa("rgb_array", 1000, SimpleNamespace(joint=None))
    shown = {
        "undamped start": undamped.render((0.0, 0.0, 0.0, 0.0), -2.0, 0.0),
        "undamped arrived": undamped.render((-2.0, -1.9, 0.0, 0.0), -2.0, 1.0),
        "case C deflected": damped.render((3.0, 3.4, 1.0, -1.0), 10.0, 2.5),
        "off screen right": damped.render((1e6, 1e6, 0.0, 0.0), 10.0, 0.0),
        "off screen left": damped.render((-50.0, -50.5, 0.0, 0.0), 10.0, 0.0),
        "NaN": damped.render((math.nan, math.nan, 0.0, 0.0), math.nan, 0.0),
        "VSA no action": linear.render((0.3, -0.2), None, 0.0),
        "VSA soft": linear.render((0.8, 1.0), -1.0, 0.5),
        "VSA stiff": linear.render((-0.4, 2.0), 1.0, 0.5),
        "VSA wrapped": linear.render((math.pi + 0.01, 0.0), 0.25, 3.0),
        "VSA many turns": linear.render((40.0, math.nan), 0.0, 1.0),
        "VSA cubic": cubic.render((0.6, -1.5), 0.5, 1.25),
        "VSA opaque task": opaque.render((0.2, 0.0), 0.0, 0.0),
    }
    for renderer in (undamped, damped, linear, cubic, opaque):
        renderer.close()
    return shown


def frames(rest_to_rest: Callable[..., Any], vsa: Callable[..., Any]) -> dict[str, str]:
    """The SHA-256 of every frame, by name: each registered id's 6 frames, then the renderers' own."""
    hashes: dict[str, str] = {}
    for env_id in sorted(envs.ENV_IDS):
        for step, frame in enumerate(_env_frames(env_id)):
            hashes[f"{env_id} step {step}"] = _digest(frame)
    for name, frame in _renderer_frames(rest_to_rest, vsa).items():
        hashes[name] = _digest(frame)
    return hashes


FRAME_SHA256: dict[str, str] = {
    "VSAEnergyPumping-v0 step 0": "507412ed60f0571976951892070a2e6ac2ca5bc6588a101137de51c8088759e1",
    "VSAEnergyPumping-v0 step 1": "3d4c87aa137a03e96d6d20547a0f97ebc4eba3bb555547ef0c89dff9c1cf1249",
    "VSAEnergyPumping-v0 step 2": "b5691fd505bc5e9a79326d3c66e63c4cb0bf85d3b763eb1d7309a9c1d6e4e1c9",
    "VSAEnergyPumping-v0 step 3": "ef54d17a3a163ea49be5cb65229494f4436b8bbeee7f6d4b792435af9b3508f2",
    "VSAEnergyPumping-v0 step 4": "ab94c92077a4faf0a2a4005a2a1ffe03711a3d47946ecf52c1506b8ca40e486b",
    "VSAEnergyPumping-v0 step 5": "1619b3e4d0e07e930978814928bd869226c09d3e786a27187f0a1f5b27fd52e8",
    "VSAEnergyPumpingCubicRandom-v0 step 0": "868253c50779563a9231ae52304d9f2f38bb911e60c849bb3602385c24b85520",
    "VSAEnergyPumpingCubicRandom-v0 step 1": "a4c0bd03351b50fc00f2cf8edba4ef842f4edbc369c1813261157944f99e10d3",
    "VSAEnergyPumpingCubicRandom-v0 step 2": "c84929cc7aad736e16724627a76f542a682f988a7a2d9ccb5d8588e6046ebb68",
    "VSAEnergyPumpingCubicRandom-v0 step 3": "800aa8c1c56c8a585af9b824df4002d206fd945e070ee99f7a20e4eb2760cd27",
    "VSAEnergyPumpingCubicRandom-v0 step 4": "43b764688e41d49b06556de35621e3d01b0e475559499590b91c6e0b54f39d32",
    "VSAEnergyPumpingCubicRandom-v0 step 5": "a80062c36b18f3e816487ff3d230f203f2762181c907d67045c14a807f990dbc",
    "VSAEnergyPumpingCubicT2-v0 step 0": "8f025e38e80e3d86b321d90ae0a596c6ca42a0dd72fe89b61629ceb9e84a15c6",
    "VSAEnergyPumpingCubicT2-v0 step 1": "90d86a7fea67cd8f1146b6e7642a1a5b531501ce1b18b859e1d7fbecf5628d29",
    "VSAEnergyPumpingCubicT2-v0 step 2": "cf8e6d65e584308ec946f8bca28e6a6f3220c8da61052573de8cd4277cddf77b",
    "VSAEnergyPumpingCubicT2-v0 step 3": "057b0a529c17e7d26ff6037c1aede7a09f3314c5de8f6c203a9c2e414762a36a",
    "VSAEnergyPumpingCubicT2-v0 step 4": "2be1461863179626b5ef2ead4588269439a3a4e85e8737f8f90636ce63a17808",
    "VSAEnergyPumpingCubicT2-v0 step 5": "bde1a3503818043f1bfa1ca707b934e0701fa0bbef543e47b521a601e294f1b6",
    "VSAEnergyPumpingCubicT4-v0 step 0": "8f025e38e80e3d86b321d90ae0a596c6ca42a0dd72fe89b61629ceb9e84a15c6",
    "VSAEnergyPumpingCubicT4-v0 step 1": "90d86a7fea67cd8f1146b6e7642a1a5b531501ce1b18b859e1d7fbecf5628d29",
    "VSAEnergyPumpingCubicT4-v0 step 2": "cf8e6d65e584308ec946f8bca28e6a6f3220c8da61052573de8cd4277cddf77b",
    "VSAEnergyPumpingCubicT4-v0 step 3": "057b0a529c17e7d26ff6037c1aede7a09f3314c5de8f6c203a9c2e414762a36a",
    "VSAEnergyPumpingCubicT4-v0 step 4": "2be1461863179626b5ef2ead4588269439a3a4e85e8737f8f90636ce63a17808",
    "VSAEnergyPumpingCubicT4-v0 step 5": "bde1a3503818043f1bfa1ca707b934e0701fa0bbef543e47b521a601e294f1b6",
    "VSAEnergyPumpingLinearRandom-v0 step 0": "35ab45eaae39d22a5e4fac5ce671ff8be351b28c280971a48b5c6432d9435ddd",
    "VSAEnergyPumpingLinearRandom-v0 step 1": "cbd4fa0eb783b5d3ef84576f467ead4fa6cee04fe5a3af6c90e6a8707635f1c1",
    "VSAEnergyPumpingLinearRandom-v0 step 2": "cfbf2faa6e6b3d99f93e82b8d0f4f47fafe51e5a6789d7daf0ac08d79942c4e4",
    "VSAEnergyPumpingLinearRandom-v0 step 3": "2201fe487404c6b59ec65dc3723e7289accfc8a779e34b3ea1a8ee5e8b2791bb",
    "VSAEnergyPumpingLinearRandom-v0 step 4": "33c915ba4adabf3349412e63819cb0e9da8d7c0c4fd5c254e98ac75146b3bf07",
    "VSAEnergyPumpingLinearRandom-v0 step 5": "b016b04ab2b5f4cee750f765b8b93df163b50d91582811750ec420ac030368b0",
    "VSAEnergyPumpingLinearT2-v0 step 0": "507412ed60f0571976951892070a2e6ac2ca5bc6588a101137de51c8088759e1",
    "VSAEnergyPumpingLinearT2-v0 step 1": "3d4c87aa137a03e96d6d20547a0f97ebc4eba3bb555547ef0c89dff9c1cf1249",
    "VSAEnergyPumpingLinearT2-v0 step 2": "b5691fd505bc5e9a79326d3c66e63c4cb0bf85d3b763eb1d7309a9c1d6e4e1c9",
    "VSAEnergyPumpingLinearT2-v0 step 3": "ef54d17a3a163ea49be5cb65229494f4436b8bbeee7f6d4b792435af9b3508f2",
    "VSAEnergyPumpingLinearT2-v0 step 4": "ab94c92077a4faf0a2a4005a2a1ffe03711a3d47946ecf52c1506b8ca40e486b",
    "VSAEnergyPumpingLinearT2-v0 step 5": "1619b3e4d0e07e930978814928bd869226c09d3e786a27187f0a1f5b27fd52e8",
    "VSAEnergyPumpingLinearT4-v0 step 0": "507412ed60f0571976951892070a2e6ac2ca5bc6588a101137de51c8088759e1",
    "VSAEnergyPumpingLinearT4-v0 step 1": "3d4c87aa137a03e96d6d20547a0f97ebc4eba3bb555547ef0c89dff9c1cf1249",
    "VSAEnergyPumpingLinearT4-v0 step 2": "b5691fd505bc5e9a79326d3c66e63c4cb0bf85d3b763eb1d7309a9c1d6e4e1c9",
    "VSAEnergyPumpingLinearT4-v0 step 3": "ef54d17a3a163ea49be5cb65229494f4436b8bbeee7f6d4b792435af9b3508f2",
    "VSAEnergyPumpingLinearT4-v0 step 4": "ab94c92077a4faf0a2a4005a2a1ffe03711a3d47946ecf52c1506b8ca40e486b",
    "VSAEnergyPumpingLinearT4-v0 step 5": "1619b3e4d0e07e930978814928bd869226c09d3e786a27187f0a1f5b27fd52e8",
    "VSAThrowingCubicT2-v0 step 0": "8f025e38e80e3d86b321d90ae0a596c6ca42a0dd72fe89b61629ceb9e84a15c6",
    "VSAThrowingCubicT2-v0 step 1": "90d86a7fea67cd8f1146b6e7642a1a5b531501ce1b18b859e1d7fbecf5628d29",
    "VSAThrowingCubicT2-v0 step 2": "cf8e6d65e584308ec946f8bca28e6a6f3220c8da61052573de8cd4277cddf77b",
    "VSAThrowingCubicT2-v0 step 3": "057b0a529c17e7d26ff6037c1aede7a09f3314c5de8f6c203a9c2e414762a36a",
    "VSAThrowingCubicT2-v0 step 4": "2be1461863179626b5ef2ead4588269439a3a4e85e8737f8f90636ce63a17808",
    "VSAThrowingCubicT2-v0 step 5": "bde1a3503818043f1bfa1ca707b934e0701fa0bbef543e47b521a601e294f1b6",
    "VSAThrowingCubicT4-v0 step 0": "8f025e38e80e3d86b321d90ae0a596c6ca42a0dd72fe89b61629ceb9e84a15c6",
    "VSAThrowingCubicT4-v0 step 1": "90d86a7fea67cd8f1146b6e7642a1a5b531501ce1b18b859e1d7fbecf5628d29",
    "VSAThrowingCubicT4-v0 step 2": "cf8e6d65e584308ec946f8bca28e6a6f3220c8da61052573de8cd4277cddf77b",
    "VSAThrowingCubicT4-v0 step 3": "057b0a529c17e7d26ff6037c1aede7a09f3314c5de8f6c203a9c2e414762a36a",
    "VSAThrowingCubicT4-v0 step 4": "2be1461863179626b5ef2ead4588269439a3a4e85e8737f8f90636ce63a17808",
    "VSAThrowingCubicT4-v0 step 5": "bde1a3503818043f1bfa1ca707b934e0701fa0bbef543e47b521a601e294f1b6",
    "VSAThrowingLinearT2-v0 step 0": "507412ed60f0571976951892070a2e6ac2ca5bc6588a101137de51c8088759e1",
    "VSAThrowingLinearT2-v0 step 1": "3d4c87aa137a03e96d6d20547a0f97ebc4eba3bb555547ef0c89dff9c1cf1249",
    "VSAThrowingLinearT2-v0 step 2": "b5691fd505bc5e9a79326d3c66e63c4cb0bf85d3b763eb1d7309a9c1d6e4e1c9",
    "VSAThrowingLinearT2-v0 step 3": "ef54d17a3a163ea49be5cb65229494f4436b8bbeee7f6d4b792435af9b3508f2",
    "VSAThrowingLinearT2-v0 step 4": "ab94c92077a4faf0a2a4005a2a1ffe03711a3d47946ecf52c1506b8ca40e486b",
    "VSAThrowingLinearT2-v0 step 5": "1619b3e4d0e07e930978814928bd869226c09d3e786a27187f0a1f5b27fd52e8",
    "VSAThrowingLinearT4-v0 step 0": "507412ed60f0571976951892070a2e6ac2ca5bc6588a101137de51c8088759e1",
    "VSAThrowingLinearT4-v0 step 1": "3d4c87aa137a03e96d6d20547a0f97ebc4eba3bb555547ef0c89dff9c1cf1249",
    "VSAThrowingLinearT4-v0 step 2": "b5691fd505bc5e9a79326d3c66e63c4cb0bf85d3b763eb1d7309a9c1d6e4e1c9",
    "VSAThrowingLinearT4-v0 step 3": "ef54d17a3a163ea49be5cb65229494f4436b8bbeee7f6d4b792435af9b3508f2",
    "VSAThrowingLinearT4-v0 step 4": "ab94c92077a4faf0a2a4005a2a1ffe03711a3d47946ecf52c1506b8ca40e486b",
    "VSAThrowingLinearT4-v0 step 5": "1619b3e4d0e07e930978814928bd869226c09d3e786a27187f0a1f5b27fd52e8",
    "ViscoElasticRestToRest-v0 step 0": "78454e3911e21bc9af8a1f1b524c19de235c96efc8c5eaea1ce46d3f1b449c69",
    "ViscoElasticRestToRest-v0 step 1": "ef96ae05986edf33bd38f823f15bc438b3ada30a58a33a01cbbd1f46c5f8e814",
    "ViscoElasticRestToRest-v0 step 2": "8938b57e24252c968f3e900c5a4b0fa76abd9b92a9794cca114fb55532e36b37",
    "ViscoElasticRestToRest-v0 step 3": "157053b3f75ce76aa22f43c35f2dd9328efe3683a85c5d9431e10faca6b4025e",
    "ViscoElasticRestToRest-v0 step 4": "8d8987d42f36de7581866f2a0bacc6cf15e581ad09046578aa3bacb8185533dc",
    "ViscoElasticRestToRest-v0 step 5": "a2b3b43698c6c1696f9611c05b72ea964ce54fa2243f549e78227edb8da0765b",
    "ViscoElasticRestToRestA-v0 step 0": "78454e3911e21bc9af8a1f1b524c19de235c96efc8c5eaea1ce46d3f1b449c69",
    "ViscoElasticRestToRestA-v0 step 1": "ef96ae05986edf33bd38f823f15bc438b3ada30a58a33a01cbbd1f46c5f8e814",
    "ViscoElasticRestToRestA-v0 step 2": "8938b57e24252c968f3e900c5a4b0fa76abd9b92a9794cca114fb55532e36b37",
    "ViscoElasticRestToRestA-v0 step 3": "157053b3f75ce76aa22f43c35f2dd9328efe3683a85c5d9431e10faca6b4025e",
    "ViscoElasticRestToRestA-v0 step 4": "8d8987d42f36de7581866f2a0bacc6cf15e581ad09046578aa3bacb8185533dc",
    "ViscoElasticRestToRestA-v0 step 5": "a2b3b43698c6c1696f9611c05b72ea964ce54fa2243f549e78227edb8da0765b",
    "ViscoElasticRestToRestB-v0 step 0": "937c7d33f148d37821c451c409aebc573f77c09f75b4ed1256a789d76367ce8e",
    "ViscoElasticRestToRestB-v0 step 1": "fe28f4325dff8a0a82ae98b66c86c66b99e4bed04857bd20fd3f557b7b54b138",
    "ViscoElasticRestToRestB-v0 step 2": "920f61a9680165c99b0e56cb2cbf1489e3fa61f6cabd0b71eea3ff01b1f8d31f",
    "ViscoElasticRestToRestB-v0 step 3": "92711aaf01b2299b5797d98b0087267d3ab11c457dc773c331a4b8dc2c34237a",
    "ViscoElasticRestToRestB-v0 step 4": "dbeb8004c6d3f2e1217d022481ab80e1e48420cfafffc4d4f86ba4ba82f98760",
    "ViscoElasticRestToRestB-v0 step 5": "04a1997012d2c7678938dc58a2a7933bad639d9cf8de624b3f533c82cc4a79a6",
    "ViscoElasticRestToRestC-v0 step 0": "93538f12510fdebb009565add22e794748958a92e9c64b9e33b4eae15ac9d346",
    "ViscoElasticRestToRestC-v0 step 1": "bc57b69226de11a64da4f5395780efaa4b6d69ca95bf764d35dbf192d9cd9096",
    "ViscoElasticRestToRestC-v0 step 2": "c541275410eaf3888c27c09917dfd2c72b1e12d28d17a4eec516cfe5eeccdc5e",
    "ViscoElasticRestToRestC-v0 step 3": "27970443566bee409410b0ddd5a7f36e371e84d50d5937aa9ff0ce4ec54a0671",
    "ViscoElasticRestToRestC-v0 step 4": "718d165ff18056b8bc2abbe53e1a6498780424a5959389741bb5ee0e88195206",
    "ViscoElasticRestToRestC-v0 step 5": "213e310768f3a1a3cefc673796a7e70c321bd19ee9b2f8b7f7ee74247da04688",
    "ViscoElasticRestToRestRandom-v0 step 0": "be61e26d5f9cf8492859551c196a64341e5c4f63c12490fa7983fa7aded80594",
    "ViscoElasticRestToRestRandom-v0 step 1": "bdfbcf9e9735dfe05878e04894947fd8c3dd4d5518125e7af1df4ea2a43f6fea",
    "ViscoElasticRestToRestRandom-v0 step 2": "e30db20dc74ed82b97f4d26d22c5a4a630847bff46305e8a6d72faa879ae17f8",
    "ViscoElasticRestToRestRandom-v0 step 3": "4141dd236ba5ddda143c4f4e7b413c4cbe5e9d4184f2217fef9a43327610fca9",
    "ViscoElasticRestToRestRandom-v0 step 4": "39c95ee7ef82e82db6bf861c6830e0a47c8589eb70c937f926402c910d9fb06f",
    "ViscoElasticRestToRestRandom-v0 step 5": "f72e6ccb5ca078587740860a28313573524343e73c70732bc5368a5f1a70787c",
    "undamped start": "df0856940b61e5694332b2c5379b9db9c4305cd15c016f1f7de1663d076a9df6",
    "undamped arrived": "926cc50f6e375714454d44fa5b9041c3f322622d871197bf399b18d41b610fa8",
    "case C deflected": "141fbc3a116d2406a51377541bc03d72dc052794c4aea1ecf18de3d4753fb9b4",
    "off screen right": "1d98db9680c6eb94d1a70fae4983eaaff3b6dc3bc0d7dbaff901125de98042ab",
    "off screen left": "390a9123431f452410c2f5818ff937ff0dcc2ddf59b00eb49541ae45656c08b4",
    "NaN": "93538f12510fdebb009565add22e794748958a92e9c64b9e33b4eae15ac9d346",
    "VSA no action": "66d26e10ed3b6d3ba35b11a81e1745250f8b93238b281e0012359537cbd34e47",
    "VSA soft": "7cde6577e1b55995308eae874cbe2a4dea3db6cf5fcf077c6fea011f9fae7075",
    "VSA stiff": "d0f62c8ab6f8dc9ee679f0022f5bb37ff45dada96b4d4a1b0de4a4196f1e04d2",
    "VSA wrapped": "1bf34962e5ecbbfa359f3e9eab1e235a6a7922d9f2a464fad46376dadee719ba",
    "VSA many turns": "2489898dd688f3c33b99ab81f002368de6a433dc4bd4ca8fe31055c6a1747da1",
    "VSA cubic": "b08043004fb6507c2d4b7825a70dd99f40523fd9564cc703a1e7015e6aee3586",
    "VSA opaque task": "cce5fed720e8b56e3a457f760eb5ada085c8a174509593bd821b7f9a5302d852",
}
"""Frame name -> SHA-256 of its bytes, drawn by the code of commit d360254 (see the module docstring)."""


@pytest.mark.skipif(pygame.version.ver != PYGAME_VERSION, reason=f"the hashes were drawn with pygame {PYGAME_VERSION}")
def test_every_frame_is_the_one_drawn_before_the_split() -> None:
    drawn = frames(RestToRestRenderer, VSARenderer)
    assert set(drawn) == set(FRAME_SHA256)
    changed = sorted(name for name in drawn if drawn[name] != FRAME_SHA256[name])
    assert changed == []


def test_importing_and_stepping_the_envs_does_not_import_pygame() -> None:
    """pygame is the optional ``render`` extra: only making a renderer imports it (envs/rendering.py)."""
    script = (
        "import sys, gymnasium as gym, envs\n"
        "env = gym.make('ViscoElasticRestToRest-v0', render_mode='rgb_array'); env.reset(seed=0)\n"
        "env.step(env.action_space.sample())\n"
        "assert 'pygame' not in sys.modules, 'imported with the envs'\n"
        "env.render()\n"
        "assert 'pygame' in sys.modules, 'not imported by render'\n"
    )
    environment = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=environment, check=False)
    assert result.returncode == 0, result.stderr
