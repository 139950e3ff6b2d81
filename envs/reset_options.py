"""The checks of ``reset(options=...)`` shared by the single and the vector environments.

Each raises a ``ValueError`` that names the option and says what is admissible, before the task
reads the options (a list where a mapping belongs would otherwise fail deep inside ``dict()``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from numbers import Integral
from typing import Any

import numpy as np
import numpy.typing as npt

from envs.models import validation
from envs.models.visco_elastic import PARAMETER_NAMES

REST_TO_REST_OPTIONS = ("target", "parameters", "initial_state", "initial_decoupled_state", "start")
"""The reset options of the rest-to-rest environments."""

JOINT_PARAMETERS = PARAMETER_NAMES
"""The names ``options["parameters"]`` may set (the joint's :data:`~envs.models.visco_elastic.PARAMETER_NAMES`)."""

VSA_OPTIONS = ("initial_state", "start_step", "start")
"""The reset options of the energy-pumping environments."""


def checked_options(options: object, admissible: Sequence[str]) -> dict[str, Any]:
    """``options`` as a dict (``{}`` for ``None``), after checking that it is a mapping of admissible names."""
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise ValueError(
            f"options must be None or a mapping (a dict) with keys among {', '.join(admissible)}, "
            f"got {type(options).__name__} {options!r}"
        )
    unknown = [key for key in options if key not in admissible]
    if unknown:
        raise ValueError(f"unknown reset option(s) {', '.join(sorted(map(repr, unknown)))}; expected {', '.join(admissible)}")
    return dict(options)


START_VALUES = ("nominal",)
NOMINAL_START: dict[str, str] = {"start": "nominal"}
"""The reset options of a preset's paper start: ``env.reset(seed=..., options=NOMINAL_START)``."""
"""The values of ``options["start"]``: ``"nominal"``, the paper's exact start instead of one drawn from the start region."""


def nominal_start(checked: dict[str, Any], *states: str) -> bool:
    """Whether checked options ask for the nominal start (``options["start"] == "nominal"``), refusing other values.

    ``states`` are the options that set the start themselves, which ``start`` may not accompany.
    """
    if "start" not in checked:
        return False
    value = checked["start"]
    if not isinstance(value, str) or value not in START_VALUES:
        raise ValueError(
            f"options['start'] must be 'nominal' (the paper's exact start; leave it out for the start drawn at reset), "
            f"got {value!r}"
        )
    given = [name for name in states if name in checked]
    if given:
        raise ValueError(f"give options['start'] or options['{given[0]}'], not both (each sets the start)")
    return True


def rest_to_rest_options(options: object) -> dict[str, Any]:
    """The checked options of the rest-to-rest environments (the values are checked by the task and the joint)."""
    checked = checked_options(options, REST_TO_REST_OPTIONS)
    nominal_start(checked, "initial_state", "initial_decoupled_state")
    if "parameters" in checked:
        parameters = checked["parameters"]
        if not isinstance(parameters, Mapping):
            raise ValueError(
                "options['parameters'] must be a mapping (a dict) of the joint's parameters, any of "
                f"{', '.join(JOINT_PARAMETERS)} (m, b, k, u_max > 0, d >= 0), got {type(parameters).__name__} {parameters!r}"
            )
        unknown = [name for name in parameters if name not in JOINT_PARAMETERS]
        if unknown:
            raise ValueError(
                f"unknown name(s) {', '.join(sorted(map(repr, unknown)))} in options['parameters']; expected any of "
                f"{', '.join(JOINT_PARAMETERS)}"
            )
        checked["parameters"] = {
            name: validation.real_number(f"options['parameters']['{name}']", value) for name, value in parameters.items()
        }
    return checked


def vsa_initial_state(
    options: object, default: npt.NDArray[np.float64] | None, nominal: npt.NDArray[np.float64] | None = None
) -> npt.NDArray[np.float64] | None:
    """The initial state the energy-pumping options ask for (``default`` without ``initial_state`` or ``start``).

    ``options["start"] == "nominal"`` gives ``nominal``, the task's own start (not one drawn from its start region).
    """
    checked = checked_options(options, VSA_OPTIONS)
    if nominal_start(checked, "initial_state"):
        return nominal
    if "initial_state" not in checked:
        return default
    state = validation.finite_vector("initial_state", checked["initial_state"], 2)
    if np.all(state == 0.0):
        raise ValueError("initial_state must not be (0, 0): at rest at zero deflection nothing can be pumped")
    return state


def vsa_start_step(options: object, least_steps: int) -> int:
    """The step the energy-pumping options start the episode at (0 without ``start_step``).

    ``least_steps`` is the least number of steps an episode of the task can have (``T / dt`` for a
    fixed final time): the start must lie before the final time of every episode the task can draw,
    so that the check comes before the draws and applies alike to every copy of a vector env.
    """
    checked = checked_options(options, VSA_OPTIONS)
    if "start_step" not in checked:
        return 0
    step = checked["start_step"]
    if isinstance(step, bool) or not isinstance(step, Integral) or not 0 <= int(step) < least_steps:
        raise ValueError(
            f"options['start_step'] must be a whole number of steps in [0, {least_steps}) (before the final time, "
            f"{least_steps} steps for the shortest episode of this task), got {step!r}"
        )
    return int(step)
