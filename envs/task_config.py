"""What the task configurations of the environments share: their keyword arguments and the signature built from them.

Each environment's arguments are one frozen dataclass (:class:`envs.rest_to_rest_config.RestToRestConfig`,
:class:`envs.vsa_config.VSAConfig`) with a docstring per field; the environment, its vector version and its task
builder take them as ``**kwargs`` into it, so that a keyword and its default are written once. The signature
below is what ``inspect.signature`` shows of the environments, so that callers that introspect their arguments
(``agents.checks.env_parameters``, ``help()``) see the same names and defaults as before.
"""

from __future__ import annotations

import dataclasses
import inspect
from typing import Any


def config_arguments(config: Any) -> dict[str, Any]:
    """The fields of a configuration dataclass as keyword arguments (values as given, not copied)."""
    return {item.name: getattr(config, item.name) for item in dataclasses.fields(config)}


def constructor_signature(config_type: type, first: str, *extra: inspect.Parameter) -> inspect.Signature:
    """``(first=..., *, <the other fields>=..., <extra>)``: a class's signature (as ``inspect`` shows it) from the fields."""
    keyword = inspect.Parameter.KEYWORD_ONLY
    parameters = []
    for item in dataclasses.fields(config_type):
        kind = inspect.Parameter.POSITIONAL_OR_KEYWORD if item.name == first else keyword
        parameters.append(inspect.Parameter(item.name, kind, default=item.default, annotation=item.type))
    return inspect.Signature([*parameters, *extra])
