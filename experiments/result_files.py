"""Schemas of the benchmark's result files: a file is complete and valid, or its unit is pending.

A result file counts as finished only if it parses as JSON and holds every key the report reads,
with the right type. A truncated file (a disk that filled up, a copy cut short), a file that is not
JSON, or valid JSON of the wrong shape (``{}``, ``[1, 2]``) is not a result: ``ejgym benchmark``
redoes its unit with a warning naming the file, and ``ejgym report`` refuses with one line naming it.

A schema is a type (``str``, ``NUMBER``, ``list``, ``dict``), a dict of key -> schema (the keys
required, others allowed), or a one-item list ``[schema]``: a non-empty list whose items all match.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from agents.problems import PROBLEMS

NUMBER = (int, float)
"""Any JSON number (NaN and infinities included: an unfinished episode has no time)."""
INTEGER = int

_EPISODE = {"time": NUMBER, "actions": list, "states": list}
_EVALUATION = {"summary": {"median": NUMBER, "success_rate": NUMBER, "count": NUMBER}, "episodes": [_EPISODE]}
_SCORED_EPISODE = {"seed": INTEGER, "score": NUMBER, "success": bool}
_TEST = {"summary": {"median": NUMBER, "success_rate": NUMBER, "count": NUMBER}, "episodes": [_SCORED_EPISODE]}
_MODEL = {"evaluation": _TEST, "timesteps": INTEGER}

AGENT = {
    "env_id": str,
    "algo": str,
    "seed": INTEGER,
    "timesteps": INTEGER,
    "train_seconds": NUMBER,
    "learning_curve": list,
    "budget": {"decisions": INTEGER},
    "checkpoints_compared": INTEGER,
    "test": {"episodes": INTEGER, "first_seed": INTEGER},
    "selected": _MODEL,
    "final": _MODEL,
    "shipped": {"selected": str, "final": str},
    "evaluation": _TEST,
    "config": {"hyperparams": dict},
}
"""``agents/<env>__<algo>__<seed>.json``: one trained agent, its selected and final models scored on the test
episodes (every episode's seed and score kept) and shipped (``shipped/<unit>/``)."""

REFERENCE = {
    "env_id": str,
    "kind": str,
    "title": str,
    "dt": NUMBER,
    "optimum": {"final_time": NUMBER, "samples": {"t": list, "state": list, "u": list}},
    "policies": dict,
}
"""``references/<env>.json``: what every problem's reference holds. ``kind`` names a registered
problem, whose ``reference_schema`` (a class attribute, if it has one) adds its own keys."""

EVALUATION = {
    "job": dict,
    "track": str,
    "env_id": str,
    "policy": str,
    "kind": str,
    "evaluation": _EVALUATION,
}
"""``evaluations/<name>.json``: a policy or an agent scored on a track's episodes."""

CURVE: Any = dict
"""``references/<curve>.json``: a non-empty object; the problem's ``curve_schema`` (if any) adds its keys."""

ERRATA = {"problem": str, "seconds": NUMBER}
"""``references/errata__<problem>.json``: the errata of a problem's paper with their evidence; ``problem``
names a registered problem, whose ``errata_schema`` adds its own keys."""

ERRATA_PREFIX = "errata__"
"""The stem of an errata file is this prefix and the problem's name (``errata__<problem name>``)."""

META = dict
"""``meta.json``: the invocations that worked on the results (``invocations``: a list of objects, if present;
``protocol``: a string, if present)."""


class ResultFileError(ValueError):
    """A result file that is missing its content: names the file and what is wrong."""

    def __init__(self, path: Path, reason: str) -> None:
        super().__init__(f"{path} is not a complete result file ({reason})")
        self.path = path
        self.reason = reason


def mismatch(value: Any, schema: Any, where: str = "") -> str | None:
    """What in ``value`` does not match ``schema`` (``None`` if all does)."""
    place = where or "the top level"
    if isinstance(schema, dict):
        if not isinstance(value, dict):
            return f"{place} should be an object, is {_kind(value)}"
        for key, sub in schema.items():
            if key not in value:
                return f"{where + '.' if where else ''}{key} is missing"
            problem = mismatch(value[key], sub, f"{where + '.' if where else ''}{key}")
            if problem is not None:
                return problem
        return None
    if isinstance(schema, list):
        if not isinstance(value, list):
            return f"{place} should be a list, is {_kind(value)}"
        if not value:
            return f"{place} is an empty list"
        for index, item in enumerate(value):
            problem = mismatch(item, schema[0], f"{where}[{index}]")
            if problem is not None:
                return problem
        return None
    if (isinstance(value, bool) and schema is not bool) or not isinstance(value, schema):  # JSON true/false is no number
        expected = "a number" if schema is NUMBER else _kind(schema())
        return f"{place} should be {expected}, is {_kind(value)}"
    return None


def _kind(value: Any) -> str:
    names = {dict: "an object", list: "a list", str: "a string", bool: "a boolean", int: "an integer", float: "a number"}
    return names.get(type(value), "null" if value is None else type(value).__name__)


def read_json(path: Path) -> Any:
    """The parsed content of ``path``; :class:`ResultFileError` if it cannot be read or is not JSON."""
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as error:
        raise ResultFileError(path, f"cannot be read: {error}") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as error:
        reason = "empty" if not text.strip() else f"not JSON, or cut short: {error}"
        raise ResultFileError(path, reason) from None


def check(path: Path, value: Any, schema: Any) -> Any:
    """``value`` if it matches ``schema``, else :class:`ResultFileError` naming ``path``."""
    problem = mismatch(value, schema)
    if problem is not None:
        raise ResultFileError(path, problem)
    return value


def names(path: Path, value: dict[str, Any], *keys: str) -> dict[str, Any]:
    """``value`` if each of its ``keys`` is a single file name, as ``--run-name`` must be; else :class:`ResultFileError`.

    Names read from a file (an env id, an algorithm, a policy) end up in the paths of figures and run
    folders: ``../x`` or ``a/b`` must not lead outside the folder the report or the benchmark writes.
    """
    for key in keys:
        name = value.get(key)
        if name is None:
            continue
        if (
            not isinstance(name, str)
            or not name.strip()
            or name in (".", "..")
            or any(character in name for character in "/\\\0\n\r")
            or name != name.strip()
        ):
            raise ResultFileError(path, f"{key} must be a single name (no '/', '\\', '..' or line break), is {name!r}")
    return value


def load_agent(path: Path) -> dict[str, Any]:
    """One agent's result file, validated."""
    return names(path, check(path, read_json(path), AGENT), "env_id", "algo")


def load_reference(path: Path) -> dict[str, Any]:
    """One preset's reference file, validated against the common schema and its problem's own."""
    value = names(path, check(path, read_json(path), REFERENCE), "env_id")
    problems = PROBLEMS
    if value["kind"] not in problems:
        raise ResultFileError(path, f"kind should be one of {', '.join(problems)}, is {value['kind']!r}")
    check(path, value, getattr(problems[value["kind"]], "reference_schema", None) or {})
    for name, evaluation in value["policies"].items():
        problem = mismatch(evaluation, _EVALUATION, f"policies.{name}")
        if problem is not None:
            raise ResultFileError(path, problem)
    return value


def load_evaluation(path: Path) -> dict[str, Any]:
    """One track evaluation, validated."""
    return names(path, check(path, read_json(path), EVALUATION), "env_id", "policy", "track")


def load_curve(path: Path) -> dict[str, Any]:
    """A problem's optimal curve (``references/<curve name>.json``), validated."""
    value = check(path, read_json(path), CURVE)
    if not value:
        raise ResultFileError(path, "the top level is an empty object")
    for problem in PROBLEMS.values():
        if getattr(problem, "curve_name", None) == path.stem:
            check(path, value, getattr(problem, "curve_schema", None) or {})
    return value


def load_errata(path: Path) -> dict[str, Any]:
    """A problem's errata file (``references/errata__<problem>.json``), validated against its problem's schema."""
    value = check(path, read_json(path), ERRATA)
    problems = PROBLEMS
    if value["problem"] not in problems:
        raise ResultFileError(path, f"problem should be one of {', '.join(problems)}, is {value['problem']!r}")
    return check(path, value, getattr(problems[value["problem"]], "errata_schema", None) or {})


def load_meta(path: Path) -> dict[str, Any]:
    """``meta.json``, validated."""
    value = check(path, read_json(path), META)
    for key, schema in (("invocations", [dict]), ("protocol", str)):
        if key in value:
            problem = mismatch(value[key], schema, key)
            if problem is not None and not (key == "invocations" and value[key] == []):
                raise ResultFileError(path, problem)
    return value


def is_complete(path: Path, loader: Any) -> tuple[bool, str | None]:
    """``(True, None)`` for a valid file, ``(False, None)`` for none, ``(False, message)`` for a damaged one."""
    if not path.exists():
        return False, None
    try:
        loader(path)
    except ResultFileError as error:
        return False, str(error)
    return True, None


def write_json(path: Path, data: Any) -> None:
    """Write ``data`` atomically (a half-written file must not count as a finished unit)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_suffix(".partial")
    partial.write_text(json.dumps(data, indent=1, default=json_default))
    os.replace(partial, path)


def json_default(value: Any) -> Any:
    """JSON for what ``json`` does not know: arrays and numpy scalars as numbers, tuples as lists, the rest as text."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, tuple):
        return list(value)
    return str(value)
