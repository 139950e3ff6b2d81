"""``ejgym benchmark``: the project's main job -- solve, train, evaluate and write the report."""

from __future__ import annotations

import argparse
import fnmatch
import os
import shlex
import sys
import time
from dataclasses import replace
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from agents.train import git_commit, package_version
from experiments.benchmark import PROTOCOLS, Protocol
from experiments.machine import machine_line
from experiments.orchestration import BenchmarkRun
from experiments.processes import FolderLock, WorkerError, sigterm_as_interrupt
from experiments.reevaluate import TOLERANCE, measured_units, rescore
from experiments.report import build_report
from experiments.result_files import ResultFileError, load_meta, write_json

PARENT = None
"""A top-level command (:mod:`experiments.cli` finds it here)."""


def _meta(protocol: str, args: argparse.Namespace) -> dict[str, object]:
    return {
        "protocol": protocol,
        "command": "ejgym " + " ".join(shlex.quote(a) for a in getattr(args, "argv", ["benchmark"])),
        "machine": machine_line(),
        "date": datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "package_version": package_version(),
        "git_commit": git_commit(),
        "jobs": args.jobs,
    }


def _folder(value: str | None, flag: str) -> Path:
    """``value`` as a folder to create: refused if empty (it would be the current folder) or an existing file."""
    if value is None or not value.strip():
        raise ValueError(f"{flag} must name a folder, got an empty string")
    path = Path(value)
    if path.exists() and not path.is_dir():
        raise ValueError(f"{flag} must be a folder, but {path} is an existing file")
    return path


def _missing_roots(*paths: Path) -> list[Path]:
    """For each path, the outermost of it and its parents that does not exist yet (what creating it would create)."""
    roots: list[Path] = []
    for path in paths:
        missing = None
        for candidate in (path, *path.parents):
            if candidate.exists():
                break
            missing = candidate
        if missing is not None and missing not in roots:
            roots.append(missing)
    return roots


def _make_folder(path: Path, flag: str) -> None:
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ValueError(f"{flag}: cannot create the folder {path} ({error.strerror or error})") from None


def _remove_if_empty(folder: Path) -> None:
    """Remove ``folder`` and the folders in it, if no file is in any (what another process put there stays)."""
    for path in [*sorted(folder.rglob("*"), key=lambda item: len(item.parts), reverse=True), folder]:
        if path.is_dir():
            try:
                path.rmdir()
            except OSError:
                pass


def _protocol_name(args: argparse.Namespace) -> str:
    """The name of the protocol the flags choose."""
    if args.protocol is not None:  # hidden: the fault tests' tiny protocol
        if args.quick or args.full:
            raise ValueError("give one of --quick, --full or --protocol")
        if args.protocol not in PROTOCOLS:
            raise ValueError(f"--protocol must be one of {', '.join(PROTOCOLS)}, got {args.protocol!r}")
        name = args.protocol
    elif args.quick == args.full:
        raise ValueError("choose one protocol: --quick (a few minutes) or --full (hours)")
    else:
        name = "quick" if args.quick else "full"
    return name


def _protocol(name: str, only: list[str] | None) -> Protocol:
    """The protocol ``name``; with ``--only`` patterns, just its agents whose unit name matches one."""
    protocol = PROTOCOLS[name]()
    if only:
        chosen = tuple(job for job in protocol.training if any(fnmatch.fnmatchcase(job.name, p) for p in only))
        if not chosen:
            raise ValueError(f"--only {' '.join(only)} matches none of the protocol's {len(protocol.training)} agents")
        protocol = replace(protocol, training=chosen)
    return protocol


def run(args: argparse.Namespace) -> int:
    """Run a protocol, then build its report."""
    name = _protocol_name(args)
    if args.jobs < 1:
        raise ValueError(f"--jobs must be >= 1, got {args.jobs}")
    protocol = _protocol(name, args.only)
    results_dir = _folder(args.results, "--results")
    runs_dir = _folder(args.runs, "--runs")
    out = _folder(args.out if args.out is not None else f"reports/{name}", "--out")
    if args.ray_address is not None and not args.ray_address.strip():
        raise ValueError("--ray-address must be HOST:PORT, 'auto' or 'local', got an empty string")
    started = time.time()
    runner = BenchmarkRun(
        protocol,
        results_dir=results_dir,
        runs_dir=runs_dir,
        jobs=args.jobs,
        ray_address=args.ray_address,
        commit=args.commit,
        log=lambda message: print(f"[{time.time() - started:7.1f} s] {message}", flush=True),
    )
    # One sweep at a time on these results and on these run folders.
    locks = [FolderLock(runner.folder, "another benchmark"), FolderLock(runner.runs_dir / protocol.name, "another benchmark")]
    created = _missing_roots(out, runner.folder, runner.runs_dir / protocol.name)
    try:
        try:  # a refusal up to here leaves none of the folders it would have created
            if args.ray_address is not None and not args.no_training:
                runner.connect_ray()  # before anything is written: a bad address leaves nothing behind
            _make_folder(out, "--out")
            for flag, lock in zip(("--results", "--runs"), locks, strict=True):
                try:
                    lock.acquire()
                except OSError as error:
                    raise ValueError(f"{flag}: cannot write to {lock.folder} ({error.strerror or error})") from None
        except BaseException:
            for lock in locks:
                lock.release()
            for folder in created:
                _remove_if_empty(folder)
            raise
        with sigterm_as_interrupt():
            return _run_locked(runner, name, out, args)
    except WorkerError as error:
        print(f"ejgym: error: {error}", file=sys.stderr)
        return 1
    finally:
        for lock in locks:
            lock.release()
        if args.ray_address is not None and "ray" in sys.modules:
            sys.modules["ray"].shutdown()  # connected above, whether or not any unit was left to train


def _run_locked(runner: Any, name: str, out: Path, args: argparse.Namespace) -> int:
    """The sweep, while this process holds the results folder's lock."""
    protocol = runner.protocol
    runner.log(f"benchmark '{name}': {len(protocol.presets)} presets to solve, {len(protocol.training)} agents to train")
    # meta.json lists every invocation that worked on these results (a sweep may be resumed elsewhere).
    meta_path = runner.folder / "meta.json"
    meta = {"protocol": name}
    if meta_path.exists():
        try:
            meta = load_meta(meta_path)
        except ResultFileError as error:
            runner.log(f"warning: {error}; its record of earlier invocations is started anew")
    invocations = meta.get("invocations", [meta] if "command" in meta else [])  # load_meta checked its shape
    write_json(meta_path, {"protocol": name, "invocations": [*invocations, _meta(name, args)]})
    if args.commit:
        runner._commit(meta_path, f"benchmark {name}: started by ejgym {' '.join(getattr(args, 'argv', ['benchmark']))}")
    runner.log("solving every preset and scoring the reference and baseline policies ...")
    runner.run_references()
    if args.no_training:
        runner.log(f"--no-training: {len(runner.pending_training())} agents left to train another time")
    else:
        runner.log("training and evaluating the agents ...")
        runner.run_training()
    runner.log("scoring the tracks (held-out families, disturbed presets) ...")
    runner.run_evaluations()
    report = build_report(runner.folder, out)
    if protocol.budget.kind == "quick":
        _rescore_measured(runner, Path(args.results) / "full", report)
    runner.log(f"report written to {report}")
    if not args.quiet:
        print()
        print("\n## ".join(report.read_text().split("\n## ")[:2]).rstrip())  # the header and the summary
    return 0


QUICK_RESCORED_EPISODES = 10
"""Test episodes of each measured agent that the quick job re-scores (the first ones; the full set: ``--reevaluate``)."""


def _rescore_measured(runner: Any, measured: Path, report: Path) -> None:
    """The quick job's last step: the measured protocol's shipped agents of the quick presets, re-scored here.

    Each selected model of ``measured`` (the committed ``results/full``) whose preset the quick job trains on is
    scored again from its shipped files on its own test episodes, and the report gains a table of the recorded
    and the re-scored medians, so that a new user sees the real table's agents reproduced on their machine.
    Nothing happens when ``measured`` holds no unit yet.
    """
    presets = {job.env_id for job in runner.protocol.training}
    units = [(unit, record) for unit, record in _measured_units(measured) if record["env_id"] in presets]
    if not units:
        return
    runner.log(f"re-scoring the {len(units)} selected models of {measured} on the quick presets ...")
    outcomes = [rescore(record, "selected", measured, episodes=QUICK_RESCORED_EPISODES) for _, record in units]
    lines = [
        "",
        f"## The measured protocol's agents, re-scored on this machine ({measured})",
        "",
        f"Each selected model of the measured protocol on the quick presets, loaded from its shipped files (data, no "
        f"pickle) and scored again on the first {QUICK_RESCORED_EPISODES} of its "
        f"{units[0][1]['test']['episodes']} test episodes (so the main job stays short; `ejgym report results/full "
        f"--reevaluate` re-scores all of them): the recorded median of these episodes, the median here, and the "
        f"largest difference of one episode's score ({sum(o.passed for o in outcomes)} of {len(outcomes)} within "
        f"{TOLERANCE:g}).",
        "",
        "| unit | recorded test median | re-scored here | largest per-episode difference |",
        "|---|---|---|---|",
    ]
    for outcome in outcomes:
        if outcome.problem is not None:
            lines.append(f"| {outcome.unit} | | | not compared: {outcome.problem} |")
        else:
            difference = f"{outcome.largest_difference:.2g}"
            lines.append(f"| {outcome.unit} | {outcome.recorded_median:.4f} | {outcome.rescored_median:.4f} | {difference} |")
    report.write_text(report.read_text().rstrip() + "\n" + "\n".join(lines) + "\n")


def _measured_units(folder: Path) -> list[tuple[str, dict[str, Any]]]:
    """The measured units of ``folder`` (none when it has no agents)."""
    if not (folder / "agents").is_dir():
        return []
    return measured_units(folder)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``ejgym benchmark``."""
    parser = subparsers.add_parser(
        "benchmark",
        help="the main job: solve every preset, train the agents, evaluate against the optimum, write the report",
        description=(
            "Run a benchmark protocol over every registered problem (agents/problems) and every benchmarked "
            "algorithm (agents/algorithms.py). Every agent trains for a budget in decisions (the n_timesteps of its "
            "YAML block, calibrated once on a stated reference run; the quick job's own budgets), so a unit learns the "
            "same on any machine under any load; its wall-clock and CPU time are measured and reported, never used to "
            "stop it. Each agent's selected model is chosen on 10 validation episodes; the selected and the final "
            "model are shipped as data (results/<protocol>/shipped/) and scored on 100 test episodes that no training "
            "or choice saw, each against its own optimum from its own start. "
            "--quick (the README's main job, under ten minutes): solve every preset, train an agent of each quick "
            "algorithm on each problem's quick preset, score the reference policies on a few held-out episodes of "
            "the randomised families and every row on the quick presets under their default disturbance, and write "
            "the report. --full: every preset x benchmarked algorithm x 5 seeds, a guided agent (trained with the "
            "optimum, reported apart) x 5 seeds per preset, and the tracks: agents trained on each randomised family "
            "and scored on its 100 held-out episodes, agents trained under the disturbance, every row scored under "
            "it; hours on two cores with --jobs 2. Each unit writes one JSON file under --results/<protocol>/; "
            "finished units are not redone (a unit whose job changed is), so an interrupted run resumes; --commit "
            "commits each unit's file and shipped models as they are written. The report "
            "(report.md and PNG figures) is built from those files (ejgym report rebuilds it)."
        ),
    )
    parser.add_argument(
        "--only",
        action="append",
        metavar="PATTERN",
        help="train only the protocol's agents whose unit name (env__algo__seed[__method][__search][__tag]) matches this "
        "shell pattern (repeatable); the references and evaluations are run as usual",
    )
    parser.add_argument("--quick", action="store_true", help="the short protocol (the README's main job)")
    parser.add_argument("--full", action="store_true", help="the whole protocol")
    parser.add_argument(
        "--jobs",
        type=int,
        default=min(2, os.cpu_count() or 1),
        help="trainings at once on this machine, one torch thread each (default: 2, or 1 on a single core)",
    )
    parser.add_argument("--ray-address", help="run the trainings on a Ray cluster at ADDRESS ('local' starts one here)")
    parser.add_argument("--results", default="results", help="folder of the result files (default results/)")
    parser.add_argument("--runs", default="runs", help="folder of the training runs (default runs/)")
    parser.add_argument("--out", help="folder of the report (default reports/<protocol>/)")
    parser.add_argument("--commit", action="store_true", help="git-commit each result file as it is written")
    parser.add_argument("--quiet", action="store_true", help="do not print the report's summary at the end")
    parser.add_argument(
        "--no-training",
        action="store_true",
        help="solve the presets and score the tracks' reference policies (and agents already trained), train nothing",
    )
    parser.add_argument("--protocol", help=argparse.SUPPRESS)  # e.g. 'smoke', the fault tests' tiny protocol
    parser.set_defaults(handler=run)
