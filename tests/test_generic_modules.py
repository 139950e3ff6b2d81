"""Generic modules name no problem, env id or algorithm (issue 29, item 1).

The generic modules are agents/*.py (top level), agents/guided/*.py, experiments/*.py outside
sections/, and the CLI's commands. What is the business of one problem lives in its package
(agents/problems/<name>/, experiments/sections/<name>.py, envs/); what is one algorithm's lives in
the algorithm table. Comments and docstrings count: a newcomer reads them as what the module is about.
"""

from __future__ import annotations

import re
from pathlib import Path

import envs

ROOT = Path(__file__).resolve().parent.parent

PROBLEM_WORDS = (
    r"rest[-_ ]to[-_ ]rest|RestToRest|energy[-_ ]pumping|EnergyPumping|\bVSA|throwing|ViscoElastic|visco[-_ ]elastic"
    r"|seed 00[01]|\bu_max\b"
)
ALGORITHM_WORDS = r"\b(ppo|sac|tqc|crossq)\b"
NAMES = re.compile(f"{PROBLEM_WORDS}|{ALGORITHM_WORDS}", re.IGNORECASE)

ALLOWED = {
    "agents/algorithms.py": "the one table of algorithms: naming them is what it is for",
    "agents/search_spaces.py": "one hyperparameter search space per algorithm (rl-baselines3-zoo's hyperparams_opt)",
    "experiments/commands/solve_rest_to_rest.py": "the CLI of one problem (ejgym solve rest-to-rest)",
    "experiments/commands/solve_energy_pumping.py": "the CLI of one problem (ejgym solve energy-pumping)",
    "experiments/commands/bench_rest_to_rest.py": "the CLI of one problem's solver benchmark (ejgym bench rest-to-rest)",
    "experiments/commands/bench_energy_pumping.py": "the CLI of one problem's solver benchmark (ejgym bench energy-pumping)",
    "experiments/commands/diagnose_rest_to_rest.py": "the CLI of one problem's diagnosis (ejgym diagnose rest-to-rest)",
}
"""Files that are about one problem or the algorithms by nature, with the reason."""

# Files that are generic but still name a problem, an env id or an algorithm, as of the merge of issue 29's
# item 1 (owned by other engineers at the time: to be fixed after the merge, and their entry removed).
# The test fails once an entry no longer offends, so that the dict only shrinks.
KNOWN_OFFENDERS: dict[str, str] = {}


def generic_modules() -> list[Path]:
    """Every generic module of the project (the CLI's commands included)."""
    patterns = ("agents/*.py", "agents/guided/*.py", "experiments/*.py", "experiments/commands/*.py")
    return sorted(path for pattern in patterns for path in ROOT.glob(pattern))


def offences(path: Path) -> list[str]:
    """``line: text`` of every line of ``path`` that names a problem, an env id or an algorithm."""
    ids = re.compile("|".join(re.escape(env_id) for env_id in envs.ENV_IDS))
    return [
        f"{number}: {line.strip()}"
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1)
        if NAMES.search(line) or ids.search(line)
    ]


def test_the_scan_sees_the_generic_modules_and_finds_what_it_looks_for() -> None:
    names = {path.relative_to(ROOT).as_posix() for path in generic_modules()}
    assert {"agents/rollout.py", "agents/scoring.py", "agents/guided/experts.py", "experiments/tracks.py"} <= names
    assert "experiments/commands/evaluate.py" in names and not any(name.startswith("experiments/sections/") for name in names)
    assert NAMES.search('if env_id.startswith(("ViscoElastic", "VSA")):')
    assert NAMES.search("the rest-to-rest task") and NAMES.search("energy pumping") and NAMES.search('algo = "sac"')
    assert NAMES.search('k != "u_max"') and not NAMES.search("sacrifice the episode, a space of tqcs")
    assert set(ALLOWED).isdisjoint(KNOWN_OFFENDERS)


def test_generic_modules_name_no_problem_env_id_or_algorithm() -> None:
    found = {}
    for path in generic_modules():
        name = path.relative_to(ROOT).as_posix()
        if name not in ALLOWED and name not in KNOWN_OFFENDERS and (lines := offences(path)):
            found[name] = lines
    assert not found, "generic modules naming a problem, env id or algorithm:\n" + "\n".join(
        f"{name}:\n  " + "\n  ".join(lines) for name, lines in found.items()
    )


def test_every_known_offender_still_offends_so_the_list_only_shrinks() -> None:
    fixed = [name for name in KNOWN_OFFENDERS if not (ROOT / name).exists() or not offences(ROOT / name)]
    assert not fixed, f"no longer offending: remove from KNOWN_OFFENDERS: {', '.join(fixed)}"


def test_every_allowed_file_exists() -> None:
    assert [name for name in ALLOWED if not (ROOT / name).exists()] == []
