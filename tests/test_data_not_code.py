"""Files and flags are data (issue 27): nothing read from a result file, a YAML file or ``--set`` is run.

The four exploits of the issue are each tried against the command line, in-process through
:func:`experiments.cli.main`, with a command that would create a marker file: the command must be
refused (one line, exit 2) and the marker must not exist. On ``a6ef177`` each of them created it.
Then the allow-lists that replace the imports and the ``eval`` (env wrappers by registry key,
``policy_kwargs`` by a small grammar, YAML by the safe loader) are checked to read every committed
file as before, and every hyperparameter that reaches an algorithm to be range-checked by name.
"""

from __future__ import annotations

import itertools
import json
import math
import shlex
import shutil
from pathlib import Path

import gymnasium as gym
import pytest
import yaml
from torch import nn, optim

import envs  # noqa: F401  (registers the ids)
from agents.checks import check_model_kwargs, check_normalize
from agents.hyperparams import HYPERPARAMS_DIR, Hyperparams, load_hyperparams, parse_zoo_expression
from agents.problems.throwing import PROBLEM as THROWING
from envs.wrappers import WRAPPER_ALIASES, WRAPPERS, ActionRepeat, DiscreteActions, EnergyWarmup, wrappers_from_spec
from experiments.cli import main

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "results" / "archive" / "full-wall-clock"  # the old protocol's committed files, as test data
VSA = "VSAEnergyPumpingLinearT2-v0"
TINY = "n_envs=2,n_steps=16,batch_size=32,policy_kwargs='dict(net_arch=[8])'"


def run_cli(argv, capsys):
    """``(exit status, last line of stderr, stderr)`` of ``ejgym ARGV``."""
    try:
        status = main([str(word) for word in argv])
    except SystemExit as exit_info:
        status = exit_info.code
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    return status, (lines[-1] if lines else ""), err


def touch(marker: Path) -> str:
    return f"touch {shlex.quote(str(marker))}"


def assert_refused(status, last, err, marker, *words):
    assert not marker.exists(), "the command in the data ran"
    assert status == 2, err
    assert "Traceback" not in err and last.startswith("ejgym: error:"), err
    for word in words:
        assert word in last, (word, last)


def train_argv(tmp_path, *more):
    out = tmp_path / "runs"
    return ["train", "--algo", "ppo", "--env", VSA, "--timesteps", "64", "--out", out, "--no-progress-bar", *more]


# ---------------------------------------------------------------------- the four exploits
def hostile_agent_file(tmp_path: Path, marker: Path) -> dict:
    """A committed rest-to-rest agent result without its decision period and with a 'wrapper' that runs a command."""
    run = json.loads((RESULTS / "agents" / "ViscoElasticRestToRestA-v0__ppo__0.json").read_text())
    del run["config"]["decision_period"]
    run["config"]["hyperparams"]["env_wrapper"] = [{"pydoc.pipepager": {"cmd": touch(marker)}}]
    return run


def as_measured(run: dict) -> dict:
    """An old record with the measured protocol's fields (its scored episode as the selected and final models'
    test episode), so that the report reads it instead of naming it as the old protocol's and not scoring it."""
    model = {"evaluation": run["evaluation"], "timesteps": run["timesteps"]}
    return {
        **run,
        "budget": {"decisions": run["timesteps"]},
        "checkpoints_compared": 1,
        "test": {"episodes": 1, "first_seed": 1_000_000},
        "selected": model,
        "final": model,
        "shipped": {"selected": "shipped/unit/selected", "final": "shipped/unit/final"},
    }


def test_an_agent_result_file_runs_no_command_through_report(tmp_path, capsys):
    marker = tmp_path / "report-ran-it"
    results = tmp_path / "results"
    (results / "references").mkdir(parents=True)
    (results / "agents").mkdir()
    shutil.copy(RESULTS / "references" / "ViscoElasticRestToRestA-v0.json", results / "references")
    agent = hostile_agent_file(tmp_path, marker)
    path = results / "agents" / "ViscoElasticRestToRestA-v0__ppo__0.json"
    path.write_text(json.dumps(agent))  # the old protocol's: named, not scored, its config not read
    status, _, err = run_cli(["report", results, "--out", tmp_path / "old"], capsys)
    assert status == 0 and not marker.exists(), err
    assert "record of the old protocol (no test episodes): not scored" in (tmp_path / "old" / "report.md").read_text()
    path.write_text(json.dumps(as_measured(agent)))  # a record the report scores: its wrappers are read as data
    status, last, err = run_cli(["report", results, "--out", tmp_path / "report"], capsys)
    assert_refused(status, last, err, marker, "env_wrapper", "'pydoc.pipepager'", "ActionRepeat")


def test_an_agent_result_file_runs_no_command_through_diagnose(tmp_path, capsys):
    marker = tmp_path / "diagnose-ran-it"
    path = tmp_path / "agent.json"
    path.write_text(json.dumps(hostile_agent_file(tmp_path, marker)))
    status, last, err = run_cli(["diagnose", "rest-to-rest", path], capsys)
    assert_refused(status, last, err, marker, "env_wrapper", "'pydoc.pipepager'", "ActionRepeat")


def test_a_yaml_python_tag_runs_nothing_and_is_refused_naming_the_file(tmp_path, capsys):
    marker = tmp_path / "yaml-ran-it"
    block = (ROOT / "agents" / "hyperparams" / "ppo.yml").read_text()
    hostile = tmp_path / "hostile.yml"
    hostile.write_text(block + f"\n{VSA}X:\n  n_timesteps: !!python/object/apply:os.system [{json.dumps(touch(marker))}]\n")
    status, last, err = run_cli(train_argv(tmp_path, "--hyperparams", hostile), capsys)
    assert_refused(status, last, err, marker, "--hyperparams", str(hostile), "!!python/object/apply")
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").iterdir())
    with pytest.raises(ValueError, match=r"hostile\.yml"):
        load_hyperparams("ppo", VSA, hostile)
    assert not marker.exists()


def test_policy_kwargs_cannot_reach_code_through_attributes(tmp_path, capsys):
    marker = tmp_path / "policy-kwargs-ran-it"
    escape = f"nn.modules.module.torch.os.system({touch(marker)!r})"
    status, last, err = run_cli(train_argv(tmp_path, "--set", f"{TINY.split(',policy')[0]},policy_kwargs={escape}"), capsys)
    assert_refused(status, last, err, marker, "policy_kwargs", "nn.modules.module.torch.os.system")
    # the same strings from a YAML block or a recorded config.json go through the same grammar
    for key in ("policy_kwargs", "replay_buffer_kwargs", "normalize"):
        with pytest.raises(ValueError, match=key):
            Hyperparams.from_block({"n_timesteps": 1, key: f"dict(net_arch=[8], x={escape})"})
    assert not marker.exists()


def test_set_env_wrapper_runs_no_command(tmp_path, capsys):
    marker = tmp_path / "set-ran-it"
    wrapper = f"env_wrapper=[{{'pydoc.pipepager': {{'cmd': {touch(marker)!r}}}}}]"
    status, last, err = run_cli(train_argv(tmp_path, "--set", f"{TINY},{wrapper}"), capsys)
    assert_refused(status, last, err, marker, "env_wrapper", "'pydoc.pipepager'", "ActionRepeat")
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").iterdir())


def test_a_run_config_names_no_code_and_is_read_before_its_model_is_unpickled(tmp_path, capsys):
    marker = tmp_path / "config-ran-it"
    run = tmp_path / "run"
    run.mkdir()
    (run / "best_model.zip").write_bytes(b"")  # never loaded: the config is refused first
    record = {
        "config": {"algo": "ppo", "env_id": VSA, "seed": 0},
        "env_kwargs": {},
        "hyperparams": {"n_timesteps": 64, "env_wrapper": [{"pydoc.pipepager": {"cmd": touch(marker)}}]},
        "timesteps": 64,
    }
    (run / "config.json").write_text(json.dumps(record))
    status, last, err = run_cli(["evaluate", "--model", run / "best_model.zip"], capsys)
    assert_refused(status, last, err, marker, "config.json", "env_wrapper", "'pydoc.pipepager'")


# ---------------------------------------------------------------------- env wrappers by registry key
def test_wrappers_are_named_by_registry_keys_and_the_zoo_names_are_aliases():
    assert WRAPPERS["ActionRepeat"] is ActionRepeat and WRAPPERS["DiscreteActions"] is DiscreteActions
    assert WRAPPERS["EnergyWarmup"] is EnergyWarmup and WRAPPERS["ClipAction"] is gym.wrappers.ClipAction
    for zoo in ("envs.wrappers.ActionRepeat", "envs.wrappers.DiscreteActions", "envs.wrappers.EnergyWarmup"):
        assert WRAPPERS[WRAPPER_ALIASES[zoo]].__name__ == zoo.rsplit(".", 1)[1]
    spec = [{"envs.wrappers.EnergyWarmup": {"until": 0.5}}, "DiscreteActions", {"ActionRepeat": {"repeat": 4}}]
    assert wrappers_from_spec(spec) == [(EnergyWarmup, {"until": 0.5}), (DiscreteActions, {}), (ActionRepeat, {"repeat": 4})]
    assert wrappers_from_spec("envs.wrappers.ActionRepeat") == [(ActionRepeat, {})]
    assert wrappers_from_spec({"ActionRepeat": None}) == [(ActionRepeat, {})]
    assert wrappers_from_spec(None) == [] and wrappers_from_spec([]) == []
    # the throwing problem's guided units override the wrappers of their block in the zoo's names
    for overrides in THROWING.guided_preset_hyperparameters.values():
        assert wrappers_from_spec(overrides["env_wrapper"]) == [(ActionRepeat, {"repeat": 2})]


@pytest.mark.parametrize(
    ("spec", "words"),
    [
        ("os.system", ["'os.system'", "ActionRepeat", "envs.wrappers.ActionRepeat"]),
        ([{"pydoc.pipepager": {"cmd": "true"}}], ["'pydoc.pipepager'", "EnergyWarmup"]),
        ("envs.wrappers.gym", ["'envs.wrappers.gym'"]),
        ("envs.wrappers.np", ["'envs.wrappers.np'"]),
        ([{"ActionRepeat": {"repeat": 2}, "DiscreteActions": {}}], ["one wrapper"]),
        ([{"ActionRepeat": {"bogus": 1}}], ["'bogus'", "repeat"]),
        ([{"ActionRepeat": {"env": 1}}], ["'env'"]),
        ([{"ActionRepeat": {"repeat": 0}}], ["ActionRepeat", "repeat", ">= 1"]),
        ([{"ActionRepeat": {"repeat": [4]}}], ["repeat", "literal"]),
        ([{"ActionRepeat": {"repeat": {"a": 1}}}], ["repeat", "literal"]),
        ([{"EnergyWarmup": {"until": math.nan}}], ["until", "[0, 1]"]),
        ([{"DiscreteActions": {"n": 1}}], ["DiscreteActions", "n", ">= 2"]),
        ([{"ActionRepeat": [4]}], ["ActionRepeat", "mapping"]),
        ([3], ["env_wrapper"]),
        (3, ["env_wrapper"]),
    ],
)
def test_an_unknown_wrapper_or_argument_is_refused_by_name(spec, words):
    with pytest.raises(ValueError, match="env_wrapper") as error:
        wrappers_from_spec(spec)
    for word in words:
        assert word in str(error.value), (word, str(error.value))
    assert "\n" not in str(error.value)


def test_every_committed_agent_result_gives_its_recorded_decision_period_through_the_registry():
    from experiments.report_tools import decision_period

    seen = {}
    for path in sorted(RESULTS.glob("agents/*.json")):
        run = json.loads(path.read_text())
        spec = run["config"]["hyperparams"].get("env_wrapper")
        seen.setdefault((run["env_id"], json.dumps(spec)), (run, run["config"]["decision_period"]))
    assert len(seen) >= 4
    for run, recorded in seen.values():
        asked = json.loads(json.dumps(run))
        del asked["config"]["decision_period"]
        assert decision_period(asked) == recorded, run["env_id"]


# ---------------------------------------------------------------------- YAML: the safe loader
FIXTURE = """
Base-v0: &base
  n_envs: 16
  n_timesteps: !!float 1.5e6
  learning_rate: !!float 3e-4
  policy: 'MlpPolicy'
  normalize: "dict(norm_obs=True, norm_reward=False)"
  env_kwargs: {shaping: time, shaping_gamma: 0.99875}
  env_wrapper:
    - envs.wrappers.ActionRepeat: {repeat: 4}
  gamma: 1.0
Child-v0:
  <<: *base
  gae_lambda: 0.99
  ent_coef: 0.05
Alias-v0: *base
"""
FIXTURE_BASE = {
    "n_envs": 16,
    "n_timesteps": 1.5e6,
    "learning_rate": 3e-4,
    "policy": "MlpPolicy",
    "normalize": "dict(norm_obs=True, norm_reward=False)",
    "env_kwargs": {"shaping": "time", "shaping_gamma": 0.99875},
    "env_wrapper": [{"envs.wrappers.ActionRepeat": {"repeat": 4}}],
    "gamma": 1.0,
}


def test_the_zoo_format_reads_with_the_safe_loader(tmp_path):
    path = tmp_path / "zoo.yml"
    path.write_text(FIXTURE)
    base = load_hyperparams("ppo", "Base-v0", path)
    assert base == FIXTURE_BASE and isinstance(base["n_timesteps"], float) and isinstance(base["learning_rate"], float)
    assert load_hyperparams("ppo", "Child-v0", path) == {**FIXTURE_BASE, "gae_lambda": 0.99, "ent_coef": 0.05}
    assert load_hyperparams("ppo", "Alias-v0", path) == FIXTURE_BASE


@pytest.mark.parametrize("algo", ["ppo", "sac", "tqc", "crossq"])
def test_every_committed_block_reads_as_the_loader_of_a6ef177_read_it(algo):
    text = (HYPERPARAMS_DIR / f"{algo}.yml").read_text()
    before = yaml.load(text, Loader=yaml.UnsafeLoader)  # a6ef177's loader, on our own committed file
    assert len(before) >= 16
    for env_id, block in before.items():
        assert load_hyperparams(algo, env_id) == block, env_id


@pytest.mark.parametrize(
    "tag",
    [
        "!!python/object/apply:os.system ['true']",
        "!!python/object/new:os.system ['true']",
        "!!python/name:os.system",
        "!!python/module:os",
        "!!python/tuple [1, 2]",
    ],
)
def test_a_python_tag_is_refused_in_one_line_naming_the_file(tmp_path, tag):
    path = tmp_path / "tagged.yml"
    path.write_text(f"{VSA}:\n  n_timesteps: 64\n  gamma: {tag}\n")
    with pytest.raises(ValueError) as error:
        load_hyperparams("ppo", VSA, path)
    message = str(error.value)
    assert "--hyperparams" in message and str(path) in message and tag.split()[0].split(":")[0] in message
    assert "line 3" in message and "\n" not in message


# ---------------------------------------------------------------------- zoo strings: the grammar
EXPECTED = {
    "dict(norm_obs=True, norm_reward=False)": {"norm_obs": True, "norm_reward": False},
    "dict(norm_obs=True, norm_reward=True)": {"norm_obs": True, "norm_reward": True},
    "dict(net_arch=[256, 256])": {"net_arch": [256, 256]},
    "dict(net_arch=[64, 64])": {"net_arch": [64, 64]},
    "dict(net_arch=[256, 256], n_critics=2, n_quantiles=25)": {"net_arch": [256, 256], "n_critics": 2, "n_quantiles": 25},
    "dict(net_arch=dict(pi=[64, 64], qf=[512, 512]))": {"net_arch": {"pi": [64, 64], "qf": [512, 512]}},
    "dict(net_arch=dict(pi=[64, 64], qf=[256, 256]))": {"net_arch": {"pi": [64, 64], "qf": [256, 256]}},
}
"""Every zoo string of the committed YAML files and what a6ef177's ``eval`` made of it (written out)."""


def test_every_zoo_string_of_the_committed_files_parses_to_what_it_did():
    found = set()
    for path in HYPERPARAMS_DIR.glob("*.yml"):
        for block in yaml.safe_load(path.read_text()).values():
            found |= {block[key] for key in ("policy_kwargs", "replay_buffer_kwargs", "normalize") if key in block}
    assert found and found <= set(EXPECTED), found - set(EXPECTED)
    for text, value in EXPECTED.items():
        assert parse_zoo_expression(text, "policy_kwargs") == value


class Choices:
    """An Optuna trial stand-in that answers each suggestion from a fixed table."""

    def __init__(self, choices):
        self.choices = choices

    def suggest_categorical(self, name, options):
        return self.choices.get(name, options[0])

    def suggest_float(self, name, low, high, log=False):
        return low


@pytest.mark.parametrize(("width", "critic"), itertools.product(["64x64", "256x256"], [256, 512, 1024]))
def test_the_search_spaces_strings_parse_to_the_networks_they_name(width, critic):
    from agents.search_spaces import sample_crossq, sample_sac, sample_tqc

    units = {"64x64": [64, 64], "256x256": [256, 256]}[width]
    trial = Choices({"net_arch": width, "actor_arch": width, "critic_width": critic})
    assert parse_zoo_expression(sample_sac(trial)["policy_kwargs"], "policy_kwargs") == {"net_arch": units}
    assert parse_zoo_expression(sample_tqc(trial)["policy_kwargs"], "policy_kwargs") == {"net_arch": units, "n_quantiles": 25}
    crossq = parse_zoo_expression(sample_crossq(trial)["policy_kwargs"], "policy_kwargs")
    assert crossq == {"net_arch": {"pi": units, "qf": [critic, critic]}}


def test_the_grammar_reads_literals_dict_calls_and_the_allowed_names():
    text = "dict(net_arch=dict(pi=[8], vf=(4, 4)), activation_fn=nn.ReLU, log_std_init=-2.5, ortho_init=False, x=None)"
    assert parse_zoo_expression(text, "policy_kwargs") == {
        "net_arch": {"pi": [8], "vf": (4, 4)},
        "activation_fn": nn.ReLU,
        "log_std_init": -2.5,
        "ortho_init": False,
        "x": None,
    }
    assert parse_zoo_expression("{'optimizer_class': th.optim.Adam, 'a': 'b'}", "policy_kwargs") == {
        "optimizer_class": optim.Adam,
        "a": "b",
    }
    for name in ("Tanh", "ELU", "LeakyReLU", "SiLU", "GELU"):
        assert parse_zoo_expression(f"dict(activation_fn=nn.{name})", "policy_kwargs") == {"activation_fn": getattr(nn, name)}
    assert parse_zoo_expression("True", "normalize") is True
    assert parse_zoo_expression({"net_arch": [8]}, "policy_kwargs") == {"net_arch": [8]}  # a YAML mapping: as it is


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("nn.modules.module.torch.os.system('true')", ["'nn.modules.module.torch.os.system'", "nn.ReLU"]),
        ("dict(activation_fn=nn.modules.module.torch.os)", ["'nn.modules.module.torch.os'"]),
        ("dict(a=nn.ReLU.__init__)", ["'nn.ReLU.__init__'"]),
        ("dict(a=nn.ReLU())", ["'nn.ReLU'", "call"]),
        ("__import__('os').system('true')", ["__import__"]),
        ("dict(a=os)", ["'os'"]),
        ("dict(a=().__class__)", ["not allowed"]),
        ("dict(a=[x for x in (1,)])", ["not allowed"]),
        ("dict(a=lambda: 1)", ["not allowed"]),
        ("dict(a=2**10000)", ["not allowed"]),
        ("dict(a='x'[0])", ["not allowed"]),
        ("dict(**{'a': 1})", ["keyword"]),
        ("dict([('a', 1)])", ["keyword"]),
        ("list((1, 2))", ["'list'"]),
        ("dict(net_arch=[", ["not a zoo expression"]),
        ("dict(a={1, 2})", ["not allowed"]),
        ("dict(a=1j)", ["not allowed"]),
        ("dict(a=b'x')", ["not allowed"]),
        ("{nn.ReLU: 1}", ["key"]),
        ("(" * 300 + ")" * 300, ["not a zoo expression"]),
        ("1" * 5000, ["not a zoo expression"]),
        ("x\0", ["not a zoo expression"]),
    ],
)
def test_anything_else_in_a_zoo_string_is_refused_naming_the_key(text, words):
    with pytest.raises(ValueError) as error:
        parse_zoo_expression(text, "policy_kwargs")
    message = str(error.value)
    assert message.startswith("hyperparameters: policy_kwargs") and "\n" not in message
    for word in words:
        assert word in message, (word, message)


def test_zoo_schedules_are_checked_and_linear():
    block = Hyperparams.from_block({"n_timesteps": 8, "learning_rate": "lin_3e-4", "clip_range": "lin_0.2"}).model_kwargs
    assert block["learning_rate"](0.5) == pytest.approx(1.5e-4) and block["clip_range"](1.0) == pytest.approx(0.2)
    for key in ("learning_rate", "clip_range", "clip_range_vf"):
        for bad in ("lin_0", "lin_-1", "lin_nan", "lin_inf", "lin_", "lin_abc"):
            with pytest.raises(ValueError, match=rf"{key} .*lin_X.*X a finite number > 0.*{bad}"):
                Hyperparams.from_block({"n_timesteps": 8, key: bad})


@pytest.mark.parametrize(
    ("block", "words"),
    [
        ({"n_timesteps": math.nan}, ["n_timesteps", "integer >= 1"]),
        ({"n_timesteps": math.inf}, ["n_timesteps", "integer >= 1"]),
        ({"n_timesteps": 1.5}, ["n_timesteps", "integer >= 1"]),
        ({"n_timesteps": "abc"}, ["n_timesteps", "integer >= 1"]),
        ({"n_timesteps": 8, "n_envs": 2.5}, ["n_envs", "integer >= 1"]),
        ({"n_timesteps": 8, "n_envs": "abc"}, ["n_envs", "integer >= 1"]),
        ({"n_timesteps": 8, "n_envs": True}, ["n_envs", "integer >= 1"]),
        ({"n_timesteps": 8, "normalize": 5}, ["normalize", "dict("]),
        ({"n_timesteps": 8, "normalize": "dict(bogus=1)"}, ["normalize", "'bogus'", "clip_obs"]),
        ({"n_timesteps": 8, "normalize": "dict(clip_obs=-1)"}, ["normalize", "clip_obs", "> 0"]),
        ({"n_timesteps": 8, "normalize": "dict(clip_reward=0)"}, ["clip_reward", "> 0"]),
        ({"n_timesteps": 8, "normalize": "dict(epsilon=nan)"}, ["normalize"]),
        ({"n_timesteps": 8, "normalize": "dict(norm_obs=1)"}, ["norm_obs", "true or false"]),
        ({"n_timesteps": 8, "normalize": True, "gamma": 2.0}, ["gamma", "(0, 1]"]),
    ],
)
def test_a_block_is_refused_by_name_before_anything_is_built(block, words):
    with pytest.raises(ValueError) as error:
        Hyperparams.from_block(block)
    for word in words:
        assert word in str(error.value), (word, str(error.value))


# ---------------------------------------------------------------------- every hyperparameter in its range
def _classes():
    from sb3_contrib import TQC, CrossQ
    from stable_baselines3 import PPO, SAC

    return {"ppo": PPO, "sac": SAC, "tqc": TQC, "crossq": CrossQ}


@pytest.mark.parametrize("algo", ["ppo", "sac", "tqc", "crossq"])
def test_every_committed_block_passes_the_range_checks(algo):
    algorithm = _classes()[algo]
    for env_id in yaml.safe_load((HYPERPARAMS_DIR / f"{algo}.yml").read_text()):
        hyperparams = Hyperparams.from_block(load_hyperparams(algo, env_id))
        check_model_kwargs(algorithm, hyperparams.model_kwargs, env_id)
        check_normalize(hyperparams.normalize, env_id)


BAD = [
    ("ppo", "ent_coef", math.nan, "ent_coef must be a finite number >= 0"),
    ("ppo", "ent_coef", "nan", "ent_coef must be a finite number >= 0"),
    ("ppo", "ent_coef", -5, "ent_coef must be a finite number >= 0"),
    ("ppo", "ent_coef", "auto", "ent_coef must be a finite number >= 0"),
    ("sac", "ent_coef", -5, "ent_coef must be 'auto', 'auto_X' with X a finite number > 0, or a finite number >= 0"),
    ("sac", "ent_coef", "auto_0", "ent_coef must be 'auto'"),
    ("sac", "ent_coef", "auto_nan", "ent_coef must be 'auto'"),
    ("sac", "ent_coef", "bogus", "ent_coef must be 'auto'"),
    ("ppo", "target_kl", -1, "target_kl must be null (none) or a finite number > 0"),
    ("ppo", "target_kl", 0, "target_kl must be null (none) or a finite number > 0"),
    ("ppo", "clip_range", 0, "clip_range must be a finite number > 0 or a linear schedule lin_X"),
    ("ppo", "clip_range", math.inf, "clip_range must be a finite number > 0"),
    ("ppo", "clip_range_vf", -0.1, "clip_range_vf must be null (none), a finite number > 0 or a linear schedule"),
    ("ppo", "learning_rate", 0, "learning_rate must be a finite number > 0 or a linear schedule lin_X"),
    ("ppo", "learning_rate", math.nan, "learning_rate must be a finite number > 0"),
    ("ppo", "learning_rate", "3e-4", "learning_rate must be a finite number > 0"),
    ("ppo", "gamma", 0, "gamma must be a number in (0, 1]"),
    ("ppo", "gamma", 1.01, "gamma must be a number in (0, 1]"),
    ("ppo", "gae_lambda", -0.1, "gae_lambda must be a number in [0, 1]"),
    ("ppo", "gae_lambda", math.nan, "gae_lambda must be a number in [0, 1]"),
    ("ppo", "n_steps", 0, "n_steps must be an integer >= 1"),
    ("ppo", "n_steps", 16.0, "n_steps must be an integer >= 1"),
    ("ppo", "batch_size", 0, "batch_size must be an integer >= 1"),
    ("ppo", "batch_size", True, "batch_size must be an integer >= 1"),
    ("ppo", "n_epochs", 0, "n_epochs must be an integer >= 1"),
    ("ppo", "vf_coef", -1, "vf_coef must be a finite number >= 0"),
    ("ppo", "max_grad_norm", 0, "max_grad_norm must be a finite number > 0"),
    ("ppo", "max_grad_norm", math.inf, "max_grad_norm must be a finite number > 0"),
    ("ppo", "normalize_advantage", 1, "normalize_advantage must be true or false"),
    ("ppo", "use_sde", "yes", "use_sde must be true or false"),
    ("ppo", "sde_sample_freq", -2, "sde_sample_freq must be an integer >= -1"),
    ("ppo", "stats_window_size", 0, "stats_window_size must be an integer >= 1"),
    ("ppo", "policy", 3, "policy must be a policy name"),
    ("ppo", "rollout_buffer_class", "x", "rollout_buffer_class"),
    ("sac", "replay_buffer_class", "x", "replay_buffer_class"),
    ("sac", "action_noise", "x", "action_noise"),
    ("sac", "tau", 0, "tau must be a number in (0, 1]"),
    ("sac", "tau", 1.5, "tau must be a number in (0, 1]"),
    ("sac", "buffer_size", 0, "buffer_size must be an integer >= 1"),
    ("sac", "learning_starts", -1, "learning_starts must be an integer >= 0"),
    ("sac", "train_freq", 0, "train_freq must be an integer >= 1 or [N, 'step' or 'episode'] with N >= 1"),
    ("sac", "train_freq", (0, "step"), "train_freq must be an integer >= 1"),
    ("sac", "train_freq", (1, "hour"), "train_freq must be an integer >= 1"),
    ("sac", "gradient_steps", 0, "gradient_steps must be an integer >= 1, or -1"),
    ("sac", "gradient_steps", -2, "gradient_steps must be an integer >= 1, or -1"),
    ("sac", "target_update_interval", 0, "target_update_interval must be an integer >= 1"),
    ("sac", "target_entropy", math.nan, "target_entropy must be 'auto' or a finite number"),
    ("sac", "n_steps", 0, "n_steps must be an integer >= 1"),
    ("sac", "optimize_memory_usage", "no", "optimize_memory_usage must be true or false"),
    ("tqc", "top_quantiles_to_drop_per_net", -1, "top_quantiles_to_drop_per_net must be an integer in [0, 25)"),
    ("tqc", "top_quantiles_to_drop_per_net", 25, "top_quantiles_to_drop_per_net must be an integer in [0, 25)"),
    ("crossq", "policy_delay", 0, "policy_delay must be an integer >= 1"),
    ("ppo", "policy_kwargs", {"net_arch": [0]}, "policy_kwargs: net_arch must be a list of integers >= 1"),
    ("ppo", "policy_kwargs", {"net_arch": [-1]}, "policy_kwargs: net_arch must be a list of integers >= 1"),
    ("ppo", "policy_kwargs", {"net_arch": [8.5]}, "policy_kwargs: net_arch must be a list of integers >= 1"),
    ("ppo", "policy_kwargs", {"net_arch": {"pi": [8], "vf": [0]}}, "policy_kwargs: net_arch"),
    ("ppo", "policy_kwargs", {"net_arch": 8}, "policy_kwargs: net_arch"),
    ("ppo", "policy_kwargs", 0, "policy_kwargs must be dict(...)"),
    ("ppo", "policy_kwargs", {"log_std_init": math.nan}, "policy_kwargs: log_std_init must be a finite number"),
    ("ppo", "policy_kwargs", {"ortho_init": 1}, "policy_kwargs: ortho_init must be true or false"),
    ("ppo", "policy_kwargs", {"activation_fn": "nn.ReLU"}, "policy_kwargs: activation_fn must be one of nn.ReLU"),
    ("tqc", "policy_kwargs", {"n_critics": 0}, "policy_kwargs: n_critics must be an integer >= 1"),
    ("tqc", "policy_kwargs", {"n_quantiles": 0}, "policy_kwargs: n_quantiles must be an integer >= 1"),
    ("sac", "replay_buffer_kwargs", 3, "replay_buffer_kwargs must be dict(...)"),
]


@pytest.mark.parametrize(("algo", "key", "value", "message"), BAD)
def test_a_hyperparameter_out_of_its_range_is_refused_by_name(algo, key, value, message):
    with pytest.raises(ValueError) as error:
        check_model_kwargs(_classes()[algo], {key: value}, "here")
    assert str(error.value).startswith(f"here: {message}"), str(error.value)
    assert "\n" not in str(error.value)


def test_the_edges_of_the_ranges_are_admitted():
    ppo, sac, tqc = (_classes()[name] for name in ("ppo", "sac", "tqc"))
    check_model_kwargs(ppo, {"gamma": 1.0, "gae_lambda": 0.0, "ent_coef": 0.0, "target_kl": None, "clip_range_vf": None}, "x")
    check_model_kwargs(ppo, {"gae_lambda": 1, "learning_rate": lambda progress: progress, "sde_sample_freq": -1}, "x")
    check_model_kwargs(ppo, {"policy_kwargs": {"net_arch": [], "activation_fn": nn.Tanh}, "max_grad_norm": 10}, "x")
    check_model_kwargs(sac, {"ent_coef": "auto", "tau": 1.0, "learning_starts": 0, "gradient_steps": -1}, "x")
    check_model_kwargs(sac, {"ent_coef": "auto_0.1", "train_freq": (1, "episode"), "target_entropy": -1.0}, "x")
    check_model_kwargs(sac, {"ent_coef": 0.0, "train_freq": [4, "step"], "target_entropy": "auto"}, "x")
    check_model_kwargs(tqc, {"top_quantiles_to_drop_per_net": 9, "policy_kwargs": {"n_quantiles": 10}}, "x")


def test_normalize_settings_are_those_of_vecnormalize():
    import inspect

    from stable_baselines3.common.vec_env import VecNormalize

    from agents.checks import NORMALIZE_SETTINGS

    assert set(NORMALIZE_SETTINGS) == set(inspect.signature(VecNormalize.__init__).parameters) - {"self", "venv"}
    check_normalize(None, "x")
    check_normalize({"norm_obs": True, "clip_obs": 5.0, "gamma": 1.0, "norm_obs_keys": None}, "x")
    with pytest.raises(ValueError, match="x: normalize: norm_obs_keys must be"):
        check_normalize({"norm_obs_keys": [1]}, "x")


@pytest.mark.parametrize(
    ("setting", "words"),
    [
        ("ent_coef=nan", ["ent_coef", "finite number >= 0", "'nan'"]),
        ("ent_coef=-5", ["ent_coef", "finite number >= 0", "-5"]),
        ("clip_range=lin_0", ["clip_range", "lin_X", "X a finite number > 0", "lin_0"]),
        ("target_kl=-1", ["target_kl", "> 0", "-1"]),
        ("policy_kwargs='dict(net_arch=[0])'", ["policy_kwargs", "net_arch", "integers >= 1"]),
        ("policy_kwargs='dict(net_arch=[-1])'", ["policy_kwargs", "net_arch", "integers >= 1"]),
        ("normalize='dict(norm_obs=True, clip_obs=-1)'", ["normalize", "clip_obs", "> 0"]),
        ("gae_lambda=2", ["gae_lambda", "[0, 1]"]),
        ("n_epochs=0", ["n_epochs", ">= 1"]),
    ],
)
def test_the_issues_bad_settings_are_refused_before_training(tmp_path, capsys, setting, words):
    # --set refuses a key given twice, so a bad policy_kwargs replaces TINY's own rather than following it
    tiny = TINY.split(",policy")[0] if setting.startswith("policy_kwargs=") else TINY
    status, last, err = run_cli(train_argv(tmp_path, "--set", f"{tiny},{setting}"), capsys)
    assert status == 2 and "Traceback" not in err, err
    assert last.startswith("ejgym: error: hyperparameters"), last
    for word in words:
        assert word in last, (word, last)
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").iterdir()), "a run folder was left"


def test_the_help_of_train_says_what_is_data(capsys):
    with pytest.raises(SystemExit):
        main(["train", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "pickles" in text and "--set and config.json are data" in text
    assert "nothing in them is imported or evaluated" in text
