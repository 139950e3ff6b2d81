"""The schema of the benchmark's protocols (``experiments/protocols.yml``): read as data, checked key by key.

The file is read with ``yaml.safe_load`` (data, never code) and each protocol is checked before it is
expanded into jobs (:func:`experiments.benchmark.load_protocol`): a key that is unknown, missing or of
the wrong kind is one :class:`ProtocolError` naming the file, the key's path (``full.training[1].seeds``)
and what it admits. Names are checked against the registries: presets and problems against
:data:`agents.problems.PROBLEMS`, algorithms and their flags against :data:`agents.algorithms.ALGORITHMS`.
"""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path
from typing import Any

import yaml

from agents.algorithms import ALGORITHMS, AlgorithmSpec
from agents.problems import PROBLEMS

PROTOCOLS_FILE = Path(__file__).with_name("protocols.yml")
"""The protocols' data file."""

FLAGS = tuple(item.name for item in fields(AlgorithmSpec) if item.type in ("bool", bool))
"""The flags of an algorithm a row may select on (``{with: [benchmarked, in_quick]}``)."""

BUDGETS = ("yaml", "quick")
"""A protocol's ``budget`` in decisions: each agent's YAML block (``n_timesteps``) or the quick job's."""

ROWS = "rows"
"""The robustness track's ``agents`` that stand for every agent of the protocol's training rows."""

HELD_OUT = "held_out"
"""The ``episodes`` of a track that stand for its whole held-out set."""

PROTOCOL_KEYS = {"curve_points": True, "wall_clock": False, "budget": False, "training": True, "tracks": False}
PROTOCOL_KEYS |= {"presets": False, "curves": False, "errata": False, "validation_episodes": False, "test_episodes": False}
"""A protocol's keys, each with whether it is required."""

ROW_KEYS = {
    "presets": {"kind": True, "presets": True, "algorithms": True, "seeds": True}
    | {"timesteps": False, "eval_freq": False, "overrides": False},
    "searched": {"kind": True, "seeds": True},
    "guided": {"kind": True, "seeds": True},
}
"""The keys of each kind of training row."""

TRACK_KEYS = {
    "generalisation": {"episodes": True, "training": False, "distilled": False, "hidden": False},
    "robustness": {"episodes": True, "agents": False, "training": False, "families": False},
}
TRACK_TRAINING_KEYS = {
    "generalisation": {"algorithms": True, "seeds": True, "validation_episodes": True, "worst": True},
    "robustness": {"algorithms": True, "seeds": True, "validation_episodes": True},
}


class ProtocolError(ValueError):
    """A protocol file that does not follow the schema: one line naming the file and the key."""

    def __init__(self, path: Path, where: str, message: str) -> None:
        super().__init__(f"{path}: {where} {message}")


def read_protocols(path: Path = PROTOCOLS_FILE) -> dict[str, dict[str, Any]]:
    """Every protocol of ``path`` by name, each checked against the schema."""
    data = _read(path)
    return {name: check_protocol(path, name, spec) for name, spec in data.items()}


def protocol_names(path: Path = PROTOCOLS_FILE) -> tuple[str, ...]:
    """The names of the protocols in ``path``, in its order."""
    return tuple(_read(path))


def _read(path: Path) -> dict[str, Any]:
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as error:
        raise ProtocolError(path, "the file", f"cannot be read as YAML ({str(error).splitlines()[0]})") from None
    if not isinstance(data, dict) or not all(isinstance(name, str) for name in data):
        raise ProtocolError(path, "the file", f"must map protocol names to protocols, got {_kind(data)}")
    return data


def check_protocol(path: Path, name: str, spec: Any) -> dict[str, Any]:
    """``spec``, the protocol ``name`` of ``path``, if it follows the schema; a :class:`ProtocolError` otherwise."""
    _keys(path, name, spec, PROTOCOL_KEYS)
    _integer(path, f"{name}.curve_points", spec["curve_points"], 0)
    wall_clock = spec.get("wall_clock")
    if wall_clock is not None and (not _number(wall_clock) or wall_clock <= 0):
        raise ProtocolError(path, f"{name}.wall_clock", f"must be a number of seconds > 0 or null, got {wall_clock!r}")
    if "budget" in spec and (spec["budget"] not in BUDGETS or wall_clock is not None):
        raise ProtocolError(
            path, f"{name}.budget", f"must be one of {', '.join(BUDGETS)}, without a wall_clock, got {spec['budget']!r}"
        )
    for key in ("validation_episodes", "test_episodes"):
        if key in spec:
            _integer(path, f"{name}.{key}", spec[key], 1)
    if "presets" in spec and spec["presets"] != "all":
        _names(path, f"{name}.presets", spec["presets"], all_presets(), "all or a list of presets")
    for key in ("curves", "errata"):
        if key in spec:
            _names(path, f"{name}.{key}", spec[key], tuple(PROBLEMS), "a list of problems", empty=True)
    rows = spec["training"]
    if not isinstance(rows, list):
        raise ProtocolError(path, f"{name}.training", f"must be a list of rows, got {_kind(rows)}")
    for index, row in enumerate(rows):
        _row(path, f"{name}.training[{index}]", row)
    if "tracks" in spec:
        _tracks(path, f"{name}.tracks", spec["tracks"])
    return spec


def all_presets() -> tuple[str, ...]:
    """Every registered problem's presets, in the registry's order."""
    return tuple(env_id for problem in PROBLEMS.values() for env_id in problem.presets)


def _row(path: Path, where: str, row: Any) -> None:
    kind = row.get("kind") if isinstance(row, dict) else None
    if kind not in ROW_KEYS:
        raise ProtocolError(path, f"{where}.kind", f"must be one of {', '.join(ROW_KEYS)}, got {kind!r}")
    _keys(path, where, row, ROW_KEYS[kind])
    _seeds(path, f"{where}.seeds", row["seeds"])
    if kind != "presets":
        return
    if row["presets"] not in ("all", "quick"):
        _names(path, f"{where}.presets", row["presets"], all_presets(), "all, quick or a list of presets")
    _algorithms(path, f"{where}.algorithms", row["algorithms"])
    for key in ("timesteps", "eval_freq"):
        if key in row:
            _integer(path, f"{where}.{key}", row[key], 1)
    overrides = row.get("overrides", {})
    if not isinstance(overrides, dict) or not all(isinstance(key, str) for key in overrides):
        raise ProtocolError(path, f"{where}.overrides", f"must map hyperparameters to values, got {_kind(overrides)}")


def _tracks(path: Path, where: str, tracks: Any) -> None:
    _keys(path, where, tracks, dict.fromkeys(TRACK_KEYS, True))
    for track, keys in TRACK_KEYS.items():
        spec = tracks[track]
        _keys(path, f"{where}.{track}", spec, keys)
        if spec["episodes"] != HELD_OUT or track != "generalisation":
            _integer(path, f"{where}.{track}.episodes", spec["episodes"], 1)
        if spec.get("agents") == ROWS and track == "robustness":
            pass
        elif "agents" in spec:
            _keys(path, f"{where}.{track}.agents", spec["agents"], {"algorithms": True, "seeds": True})
            _algorithms(path, f"{where}.{track}.agents.algorithms", spec["agents"]["algorithms"])
            _seeds(path, f"{where}.{track}.agents.seeds", spec["agents"]["seeds"])
        if "families" in spec and not isinstance(spec["families"], bool):
            raise ProtocolError(path, f"{where}.{track}.families", f"must be true or false, got {_kind(spec['families'])}")
        if "distilled" in spec:
            distilled = spec["distilled"]
            _keys(path, f"{where}.{track}.distilled", distilled, {"seeds": True, "validation_episodes": True, "worst": False})
            if "worst" in distilled:
                _integer(path, f"{where}.{track}.distilled.worst", distilled["worst"], 0)
            _seeds(path, f"{where}.{track}.distilled.seeds", distilled["seeds"])
            _integer(path, f"{where}.{track}.distilled.validation_episodes", distilled["validation_episodes"], 1)
        if "hidden" in spec:
            hidden = spec["hidden"]
            keys = {"algorithms": True, "seeds": True, "validation_episodes": True, "history": True}
            _keys(path, f"{where}.{track}.hidden", hidden, keys)
            _algorithms(path, f"{where}.{track}.hidden.algorithms", hidden["algorithms"])
            _seeds(path, f"{where}.{track}.hidden.seeds", hidden["seeds"])
            _integer(path, f"{where}.{track}.hidden.validation_episodes", hidden["validation_episodes"], 1)
            _integer(path, f"{where}.{track}.hidden.history", hidden["history"], 2)
        if "training" in spec:
            training = spec["training"]
            _keys(path, f"{where}.{track}.training", training, TRACK_TRAINING_KEYS[track])
            _algorithms(path, f"{where}.{track}.training.algorithms", training["algorithms"])
            _seeds(path, f"{where}.{track}.training.seeds", training["seeds"])
            for key in ("validation_episodes", "worst"):
                if key in training:
                    _integer(path, f"{where}.{track}.training.{key}", training[key], 1)


def _keys(path: Path, where: str, value: Any, keys: dict[str, bool]) -> None:
    """``value`` must be a mapping with every required key of ``keys`` and no other key."""
    if not isinstance(value, dict):
        raise ProtocolError(path, where, f"must be a mapping of {', '.join(keys)}, got {_kind(value)}")
    for key in value:
        if key not in keys:
            raise ProtocolError(path, f"{where}.{key}", f"is not a key here (the keys: {', '.join(keys)})")
    for key, required in keys.items():
        if required and key not in value:
            raise ProtocolError(path, f"{where}.{key}", "is missing")


def _algorithms(path: Path, where: str, value: Any) -> None:
    if isinstance(value, dict):
        _keys(path, where, value, {"with": True})
        _names(path, f"{where}.with", value["with"], FLAGS, "a list of algorithm flags")
    else:
        _names(path, where, value, tuple(ALGORITHMS), "a list of algorithms or {with: [flags]}")


def _names(path: Path, where: str, value: Any, known: tuple[str, ...], what: str, empty: bool = False) -> None:
    if not isinstance(value, list) or (not value and not empty):
        raise ProtocolError(path, where, f"must be {what}, got {value!r}")
    for item in value:
        if item not in known:
            raise ProtocolError(path, where, f"names {item!r}, not one of {', '.join(known)}")


def _seeds(path: Path, where: str, value: Any) -> None:
    if not isinstance(value, list) or not value or not all(_is_int(seed) and seed >= 0 for seed in value):
        raise ProtocolError(path, where, f"must be a non-empty list of integers >= 0, got {value!r}")


def _integer(path: Path, where: str, value: Any, minimum: int) -> None:
    if not _is_int(value) or value < minimum:
        raise ProtocolError(path, where, f"must be an integer >= {minimum}, got {value!r}")


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and value == value and abs(value) != float("inf")


def _kind(value: Any) -> str:
    return f"{type(value).__name__} {value!r}"[:120]
