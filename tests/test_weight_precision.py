"""Shipped weights rounded to float16 / int8 (agents/shipping/precision.py) and ``ejgym diagnose weights``.

The rounding is checked against values worked out by hand; the rounded policy against one whose weights were
written already on the rounding's grid (rounding it must change nothing, and rounding any other must change its
actions); the study on two units copied from the committed campaign (``results/full``), against the same shipped
folders scored directly on the units' validation episodes, and its summary against numbers computed by hand.
"""

from __future__ import annotations

import io
import json
import shutil
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import numpy as np
import pytest

from agents.evaluate import evaluate_shipped
from agents.shipping import POLICY_NPZ, load
from agents.shipping.precision import rounded_weight, stored_bytes, with_weights
from experiments.cli import main
from experiments.weight_precision import study, summary

ROOT = Path(__file__).resolve().parents[1]
FULL = ROOT / "results" / "full"
SHARED = "ViscoElasticRestToRestA-v0__ppo__0"  # its final model is its selected one: one folder
APART = "ViscoElasticRestToRestA-v0__ppo__1"  # selected and final in two folders


def test_int8_rounding_scales_each_row_by_its_largest_weight():
    weight = np.array([[1.0, -0.5, 0.25, 0.0], [0.0, 0.0, 0.0, 0.0], [-2.0, 0.01, 1.0, 0.5]], dtype=np.float32)
    got = rounded_weight(weight, "int8")
    # row 0: scale 1/127; -0.5 * 127 = -63.5 rounds to -64 (half to even), 0.25 * 127 = 31.75 to 32
    np.testing.assert_allclose(got[0], np.array([127, -64, 32, 0]) / 127, rtol=1e-6)
    np.testing.assert_array_equal(got[1], np.zeros(4))  # a row of zeros stays zeros (no division by 0)
    # row 2: scale 2/127; 0.01 * 63.5 = 0.635 -> 1, 1.0 * 63.5 = 63.5 -> 64 (even), 0.5 * 63.5 = 31.75 -> 32
    np.testing.assert_allclose(got[2], np.array([-127, 1, 64, 32]) * 2 / 127, rtol=1e-6)
    assert got.dtype == np.float32


def test_float16_rounding_rounds_each_weight_to_the_nearest_half_precision_number():
    weight = np.array([[1 / 3, 1.0, 65504.0, 1e-8]], dtype=np.float32)
    got = rounded_weight(weight, "float16")
    # 1/3 = 0.0101..._2: float16 keeps 11 significant bits, 0.333251953125 = 1365 / 4096
    np.testing.assert_array_equal(got, np.array([[1365 / 4096, 1.0, 65504.0, 0.0]], dtype=np.float32))
    np.testing.assert_array_equal(rounded_weight(weight, "float32"), weight)


def test_an_unknown_precision_is_refused_naming_the_choices():
    with pytest.raises(ValueError, match="float32, float16, int8"):
        rounded_weight(np.ones((2, 2)), "int4")


def _grid_copy(source: Path, target: Path, precision: str) -> Path:
    """A copy of a shipped folder whose weight matrices lie on ``precision``'s grid already."""
    shutil.copytree(source, target)
    arrays = dict(np.load(target / POLICY_NPZ))
    for key in [k for k in arrays if k.endswith(".weight")]:
        arrays[key] = rounded_weight(arrays[key], precision)
    np.savez(target / POLICY_NPZ, **arrays)
    return target


@pytest.mark.parametrize("precision", ["float16", "int8"])
def test_rounding_a_policy_changes_its_actions_unless_its_weights_are_on_the_grid(tmp_path, precision):
    source = FULL / "shipped" / APART / "selected"
    policy = load(source)
    on_grid = load(_grid_copy(source, tmp_path / "grid", precision))
    rng = np.random.default_rng(0)
    observations = rng.normal(size=(64, *policy.observation_space.shape)).astype(np.float32)
    stored, _ = policy.predict(observations)
    rounded, _ = with_weights(policy, precision).predict(observations)
    assert not np.array_equal(stored, rounded)  # another policy
    grid_actions, _ = on_grid.predict(observations)
    again, _ = with_weights(on_grid, precision).predict(observations)
    np.testing.assert_array_equal(grid_actions, again)
    np.testing.assert_array_equal(rounded, grid_actions)  # the same weights, however they were reached
    same, _ = with_weights(policy, "float32").predict(observations)
    np.testing.assert_array_equal(stored, same)


def test_evaluate_shipped_with_rounded_weights_plays_the_policy_stored_on_the_grid(tmp_path):
    source = FULL / "shipped" / APART / "selected"
    grid = _grid_copy(source, tmp_path / "grid", "int8")
    env = ("ViscoElasticRestToRestA-v0", {})
    rounded = evaluate_shipped(source, 2, 10_000, *env, record_trajectory=True, weights="int8").as_dict()["episodes"]
    stored = evaluate_shipped(source, 2, 10_000, *env, record_trajectory=True).as_dict()["episodes"]
    written = evaluate_shipped(grid, 2, 10_000, *env, record_trajectory=True).as_dict()["episodes"]
    assert [e["actions"] for e in rounded] == [e["actions"] for e in written]
    assert [e["score"] for e in rounded] == [e["score"] for e in written]
    assert [e["actions"] for e in rounded] != [e["actions"] for e in stored]


def test_stored_bytes_count_each_weight_at_its_precision_and_the_rest_as_stored():
    policy = load(FULL / "shipped" / SHARED / "selected")
    arrays = dict(np.load(FULL / "shipped" / SHARED / "selected" / POLICY_NPZ))
    weights = [a for k, a in arrays.items() if k.endswith(".weight")]
    rest = sum(a.nbytes for k, a in arrays.items() if not k.endswith(".weight"))
    count = sum(w.size for w in weights)
    rows = sum(w.shape[0] for w in weights)
    assert stored_bytes(policy, "float32") == sum(a.nbytes for a in arrays.values()) == 4 * count + rest
    assert stored_bytes(policy, "float16") == 2 * count + rest
    assert stored_bytes(policy, "int8") == count + 4 * rows + rest


def _results(tmp_path: Path, units: list[str], validation_episodes: int) -> Path:
    """A protocol folder of ``units`` copied from results/full, each unit's validation cut to its first episodes."""
    folder = tmp_path / "results"
    (folder / "agents").mkdir(parents=True)
    for unit in units:
        record = json.loads((FULL / "agents" / f"{unit}.json").read_text())
        assert record["validation"]["first_seed"] < record["test"]["first_seed"]
        record["validation"]["episodes"] = validation_episodes
        (folder / "agents" / f"{unit}.json").write_text(json.dumps(record))
        shutil.copytree(FULL / "shipped" / unit, folder / "shipped" / unit)
    return folder


def test_the_study_plays_each_distinct_network_on_its_units_validation_episodes(tmp_path):
    folder = _results(tmp_path, [SHARED, APART], validation_episodes=2)
    result = study(folder)
    rows = result["networks"]
    assert [(row["unit"], row["parts"]) for row in rows] == [
        (SHARED, "selected+final"),
        (APART, "selected"),
        (APART, "final"),
    ]
    for row in rows:
        assert (row["first_seed"], row["episodes"]) == (10_000, 2)  # the validation episodes, not the test ones
        part = row["parts"].split("+")[0]
        for precision in ("float32", "int8"):
            direct = evaluate_shipped(
                folder / "shipped" / row["unit"] / part, 2, 10_000, "ViscoElasticRestToRestA-v0", {}, weights=precision
            )
            assert row["scores"][precision] == [episode["score"] for episode in direct.as_dict()["episodes"]]
    assert result["all"]["networks"] == 3 and result["by_env"]["ViscoElasticRestToRestA-v0"]["episodes"] == 6


def test_the_summary_of_score_changes_by_hand():
    def row(env, stored, half, int8):
        return {"env_id": env, "episodes": len(stored), "scores": {"float32": stored, "float16": half, "int8": int8},
                "bytes": {"float32": 40, "float16": 20, "int8": 12}}  # fmt: skip

    rows = [
        row("A", [0.9, 0.8, 0.7], [0.9, 0.8, 0.7], [0.9, 0.5, 0.7]),  # int8: one episode -0.3, median 0.8 -> 0.7
        row("A", [1.0, 1.0, 1.0], [1.0, 1.0005, 1.0], [0.0, 1.0, 1.0]),  # float16 +0.0005 (not counted), int8 -1.0
        row("B", [0.5, 0.5, 0.5], [0.5, 0.5, 0.6], [0.5, 0.5, 0.5]),  # float16: one episode +0.1, median unchanged
    ]
    got = summary(rows)
    a, b = got["by_env"]["A"], got["by_env"]["B"]
    assert a["networks"] == 2 and a["episodes"] == 6 and a["bytes"] == {"float32": 80, "float16": 40, "int8": 24}
    assert a["int8"]["median_change_of_median"] == pytest.approx(-0.05)  # of -0.1 and 0.0
    assert a["int8"]["lowest_change_of_median"] == pytest.approx(-0.1)
    assert a["int8"]["largest_episode_drop"] == pytest.approx(1.0)
    assert a["int8"]["episodes_changed"] == pytest.approx(2 / 6)
    assert a["int8"]["networks_changed"] == pytest.approx(1 / 2)
    assert a["float16"]["episodes_changed"] == 0.0 and a["float16"]["largest_episode_drop"] == 0.0
    assert b["float16"]["episodes_changed"] == pytest.approx(1 / 3) and b["float16"]["median_change_of_median"] == 0.0
    assert got["all"]["networks"] == 3 and got["all"]["int8"]["episodes_changed"] == pytest.approx(2 / 9)


def _cli(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        status = main([str(a) for a in argv])
    return status, out.getvalue(), err.getvalue()


def test_the_command_prints_the_study_as_json(tmp_path):
    folder = _results(tmp_path, [SHARED], validation_episodes=1)
    status, out, _ = _cli(["diagnose", "weights", folder, "--networks"])
    assert status == 0
    printed = json.loads(out)
    assert printed["episodes"] == "validation" and len(printed["networks"]) == 1
    status, out, _ = _cli(["diagnose", "weights", folder])
    assert status == 0 and "networks" not in json.loads(out)


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--episodes", "0"], "--episodes: must be an integer in [1, 1000]"),
        (["--jobs", "0"], "--jobs: must be an integer in [1, 64]"),
        (["--units", "nothing*"], "holds no unit of the measured protocol matching --units"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path, argv, needle):
    folder = _results(tmp_path, [SHARED], validation_episodes=1)
    status, _, err = _cli(["diagnose", "weights", folder, *argv])
    assert status == 2 and needle in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_a_damaged_shipped_file_is_one_line_naming_it_and_exit_2(tmp_path, jobs):
    folder = _results(tmp_path, [APART], validation_episodes=1)
    npz = folder / "shipped" / APART / "final" / POLICY_NPZ
    arrays = dict(np.load(npz))
    arrays["layers.2.weight"][0, 0] = np.nan
    np.savez(npz, **arrays)
    status, _, err = _cli(["diagnose", "weights", folder, "--jobs", jobs])
    assert status == 2 and len(err.strip().splitlines()) == 1
    assert f"{npz}: layers.2.weight: holds NaN or infinite values" in err and "Traceback" not in err


def test_a_missing_folder_is_one_line_and_exit_2(tmp_path):
    status, _, err = _cli(["diagnose", "weights", tmp_path / "nowhere"])
    assert status == 2 and "results: no such folder" in err
