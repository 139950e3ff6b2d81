"""Real training and the zoo's own trainer: slow, excluded from the default run (``pytest -m slow``)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from agents.train import TrainConfig, Trainer

HYPERPARAMS = Path(__file__).resolve().parents[1] / "agents" / "hyperparams"

pytestmark = pytest.mark.slow


@pytest.mark.parametrize(
    ("algo", "env_id", "extra"),
    [
        ("ppo", "ViscoElasticRestToRestA-v0", []),
        ("sac", "VSAEnergyPumpingLinearT2-v0", []),
        # The shell turns the zoo's documented `--env-kwargs case:"'C'"` into the argument case:'C'.
        ("ppo", "ViscoElasticRestToRest-v0", ["--env-kwargs", "case:'C'"]),
    ],
)
def test_rl_zoo3_trains_with_our_hyperparameter_files(algo, env_id, extra, tmp_path):
    command = [
        sys.executable, "-m", "rl_zoo3.train", "--algo", algo, "--env", env_id, "--gym-packages", "envs",
        "--conf-file", str(HYPERPARAMS / f"{algo}.yml"), "-n", "2048", "--log-folder", str(tmp_path), "--eval-freq", "-1",
        *extra,
    ]  # fmt: skip
    subprocess.run(command, check=True, capture_output=True, text=True, timeout=900)
    saved = list(tmp_path.rglob(f"{env_id}.zip"))
    assert saved, "the zoo did not save a model"


def test_ppo_learns_to_pump_energy(tmp_path):
    """A real (short) training: PPO ends well above the never-switching baseline (score 0.21)."""
    config = TrainConfig(
        "ppo", "VSAEnergyPumpingLinearT2-v0", timesteps=150_000, out=str(tmp_path), eval_freq=50_000, progress_bar=False
    )
    run_dir = Trainer(config).run()
    curve = json.loads((run_dir / "evaluations.json").read_text())["evaluations"]
    assert max(entry["score"] for entry in curve) > 0.5
