"""Faults of issue 27: the folder lock under contention, damaged checkpoints, result files of the wrong content.

The benchmark sweeps here run the hidden ``--protocol smoke`` (two 64-step PPO units with tiny networks on
the cheapest preset) in this process, one unit at a time.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from agents.locks import FolderLock, process_start_time
from experiments.cli import main
from experiments.result_files import load_agent

PRESET = "VSAEnergyPumpingLinearT2-v0"
UNITS = (f"{PRESET}__ppo__0", f"{PRESET}__ppo__1")
PROCESSES, ROUNDS, ATTEMPTS = 3, 50, 4


# ---------------------------------------------------------------------- the lock
def _contender(root: str, barrier, log: str) -> None:
    """Each round: take the lock of that round's folder at the same instant as the others; log while holding it.

    Each process tries a few times in a round, so that some tries meet a lock just released and just
    taken again by another (the instant its file exists and is still empty).
    """
    for round_ in range(ROUNDS):
        barrier.wait(timeout=60)
        for _ in range(ATTEMPTS):
            lock = FolderLock(Path(root) / f"round{round_}")
            try:
                lock.acquire()
            except ValueError:
                continue
            with open(log, "a") as stream:
                stream.write(f"{round_} enter {os.getpid()}\n")
            time.sleep(0.001)  # hold it a moment, as a sweep does for hours
            with open(log, "a") as stream:
                stream.write(f"{round_} leave {os.getpid()}\n")
            lock.release()
        barrier.wait(timeout=60)


def _dead_pid() -> tuple[int, str]:
    """The pid and start time of a process that has ended."""
    process = subprocess.Popen([sys.executable, "-c", "pass"])
    start = process_start_time(process.pid) or "1"
    process.wait()
    return process.pid, start


def _overlaps(log: Path) -> list[str]:
    """The rounds in which a second process entered before the holder left."""
    holder: dict[str, str | None] = {}
    overlaps = []
    for line in log.read_text().splitlines():
        round_, event, pid = line.split()
        if event == "enter":
            if holder.get(round_) is not None:
                overlaps.append(f"round {round_}: {pid} entered while {holder[round_]} held the lock")
            holder[round_] = pid
        else:
            holder[round_] = None
    return overlaps


@pytest.mark.parametrize("stale", ["fresh", "dead-owner", "empty-from-a-crash"])
def test_processes_taking_the_lock_at_once_never_hold_it_together(tmp_path, stale):
    pid, start = _dead_pid()
    for round_ in range(ROUNDS):
        folder = tmp_path / f"round{round_}"
        folder.mkdir()
        if stale == "dead-owner":
            (folder / ".lock").write_text(f"{pid} {start}\n")
        elif stale == "empty-from-a-crash":
            (folder / ".lock").write_text("")
            old = time.time() - 60
            os.utime(folder / ".lock", (old, old))
    context = multiprocessing.get_context("fork")
    barrier = context.Barrier(PROCESSES)
    log = tmp_path / "log"
    log.touch()
    workers = [context.Process(target=_contender, args=(str(tmp_path), barrier, str(log))) for _ in range(PROCESSES)]
    for worker in workers:
        worker.start()
    for worker in workers:
        worker.join(timeout=120)
    assert [worker.exitcode for worker in workers] == [0] * PROCESSES
    overlaps = _overlaps(log)
    assert overlaps == [], f"{len(overlaps)} overlaps, e.g. {overlaps[:3]}"
    entered = {line.split()[0] for line in log.read_text().splitlines()}
    assert len(entered) == ROUNDS  # in every round somebody held it (a stale lock was taken over)
    assert not any((tmp_path / f"round{round_}" / ".lock").exists() for round_ in range(ROUNDS))


def test_a_lock_being_written_is_not_taken(tmp_path):
    lock = FolderLock(tmp_path)
    lock.path.write_text("")  # just created by a live process that writes its pid a moment later
    owner = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        writer = subprocess.Popen(
            [
                sys.executable,
                "-c",
                f"import time; time.sleep(0.5); open({str(lock.path)!r}, 'w').write('{owner.pid} "
                f"{process_start_time(owner.pid)}\\n')",
            ]
        )
        with pytest.raises(ValueError, match=f"pid {owner.pid}"):
            lock.acquire()
        writer.wait()
    finally:
        owner.kill()
        owner.wait()
    lock.acquire()  # its owner is gone now: stale
    assert lock.owner() == os.getpid()
    lock.release()
    assert not lock.path.exists()


def test_a_lock_of_a_live_process_names_it_and_a_dead_ones_is_taken(tmp_path):
    owner = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        FolderLock(tmp_path).path.write_text(f"{owner.pid} {process_start_time(owner.pid)}\n")
        with pytest.raises(ValueError, match=f"pid {owner.pid}"):
            FolderLock(tmp_path).acquire()
    finally:
        owner.kill()
        owner.wait()
    with FolderLock(tmp_path) as lock:
        assert lock.owner() == os.getpid()


REPOSITORY = Path(__file__).resolve().parents[1]


@pytest.mark.skipif(shutil.which("git") is None, reason="needs git")
def test_a_benchmarks_lock_does_not_mark_the_recorded_commit_dirty(tmp_path):
    """A running benchmark holds ``results/<protocol>/.lock``; every unit it trains records the checkout's commit,
    with ``+dirty`` when ``git status`` lists anything. The lock is the benchmark's own, not a change to the code:
    the project's ``.gitignore`` must keep it out of ``git status``, in a results folder as in a run folder."""
    repo = tmp_path / "checkout"
    repo.mkdir()
    shutil.copy(REPOSITORY / ".gitignore", repo / ".gitignore")
    git = ["git", "-C", str(repo), "-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run([*git, "init", "-q"], check=True)
    subprocess.run([*git, "add", ".gitignore"], check=True)
    subprocess.run([*git, "commit", "-q", "-m", "ignore"], check=True)
    locks = [FolderLock(repo / "results" / "full", "a benchmark"), FolderLock(repo / "runs" / "full", "a benchmark")]
    for lock in locks:
        lock.acquire()
    try:
        assert all(lock.path.exists() for lock in locks)
        status = subprocess.run([*git, "status", "--porcelain"], capture_output=True, text=True, check=True).stdout
        assert status == ""
        (repo / "results" / "full" / "agents").mkdir()
        (repo / "results" / "full" / "agents" / "unit.json").write_text("{}")  # a result file is still seen
        status = subprocess.run([*git, "status", "--porcelain"], capture_output=True, text=True, check=True).stdout
        assert status.strip() == "?? results/"
    finally:
        for lock in locks:
            lock.release()


# ---------------------------------------------------------------------- run folders of `ejgym train`
TINY = ["--set", "n_envs=2,n_steps=16,batch_size=32,policy_kwargs=dict(net_arch=[8])", "--eval-episodes", "1"]


def train_command(out: Path, *extra: str) -> list[str]:
    return ["train", "--algo", "ppo", "--env", PRESET, "--timesteps", "32", "--eval-freq", "32", "--out", str(out), *extra]


@pytest.fixture(scope="module")
def trained_run(tmp_path_factory):
    """A 32-step PPO run of ``ejgym train`` named ``run``."""
    out = tmp_path_factory.mktemp("train")
    assert main([*train_command(out, "--run-name", "run"), *TINY, "--no-progress-bar"]) == 0
    assert not (out / "run" / ".lock").exists()  # released at the end
    return out / "run"


def one_error_line(capsys) -> str:
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def test_training_into_an_existing_run_name_is_refused(trained_run, capsys):
    before = {path.name: path.read_bytes() for path in trained_run.iterdir() if path.is_file()}
    assert main([*train_command(trained_run.parent, "--run-name", "run"), *TINY, "--no-progress-bar"]) == 2
    line = one_error_line(capsys)
    assert "--run-name" in line and "--resume" in line and str(trained_run) in line, line
    assert {path.name: path.read_bytes() for path in trained_run.iterdir() if path.is_file()} == before


@pytest.mark.parametrize(
    "flags, named",
    [
        (["--seed", "1"], "--seed"),
        (["--seed", "0"], "--seed"),  # the default value, given: it too would be ignored
        (["--out", "elsewhere"], "--out"),
        (["--eval-freq", "64"], "--eval-freq"),
        (["--eval-episodes", "2"], "--eval-episodes"),
        (["--checkpoint-freq", "16"], "--checkpoint-freq"),
        (["--search", ""], "--search"),
    ],
)
def test_resume_refuses_the_flags_it_would_ignore(trained_run, tmp_path, capsys, flags, named):
    run = tmp_path / "run"
    shutil.copytree(trained_run, run)
    assert main(["train", "--resume", str(run), *flags, "--no-progress-bar"]) == 2
    line = one_error_line(capsys)
    assert named in line, line
    assert not (tmp_path / "elsewhere").exists()


def test_resume_extends_the_budget_and_releases_its_lock(trained_run, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(trained_run, run)
    assert main(["train", "--resume", str(run), "--timesteps", "64", "--no-progress-bar"]) == 0
    assert json.loads((run / "checkpoint" / "state.json").read_text())["num_timesteps"] >= 64
    assert not (run / ".lock").exists()


def test_resume_without_the_normaliser_is_refused_rather_than_run_on_raw_observations(trained_run, tmp_path, capsys):
    run = tmp_path / "run"
    shutil.copytree(trained_run, run)
    (run / "checkpoint" / "vecnormalize.pkl").unlink()
    assert main(["train", "--resume", str(run), "--timesteps", "64", "--no-progress-bar"]) == 2
    line = one_error_line(capsys)
    assert "vecnormalize.pkl" in line and "delete" in line, line


def test_a_run_being_resumed_is_not_resumed_twice(trained_run, tmp_path, capsys):
    run = tmp_path / "run"
    shutil.copytree(trained_run, run)
    owner = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (run / ".lock").write_text(f"{owner.pid} {process_start_time(owner.pid)}\n")
        before = (run / "checkpoint" / "state.json").read_bytes()
        assert main(["train", "--resume", str(run), "--timesteps", "64", "--no-progress-bar"]) == 2
        line = one_error_line(capsys)
        assert f"pid {owner.pid}" in line and str(run) in line, line
        assert (run / "checkpoint" / "state.json").read_bytes() == before
    finally:
        owner.kill()
        owner.wait()


# ---------------------------------------------------------------------- the benchmark's units
def smoke_command(folder: Path, *extra: str) -> list[str]:
    return [
        *("benchmark", "--protocol", "smoke", "--jobs", "1", "--quiet"),
        *("--results", str(folder / "results"), "--runs", str(folder / "runs"), "--out", str(folder / "report")),
        *extra,
    ]


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    """One smoke benchmark, run in this process."""
    folder = tmp_path_factory.mktemp("smoke")
    assert main(smoke_command(folder)) == 0
    return folder


def copy_of(smoke: Path, tmp_path: Path) -> Path:
    for name in ("results", "runs"):
        shutil.copytree(smoke / name, tmp_path / name)
    return tmp_path


def comparable(path: Path) -> dict:
    """What does not depend on how the unit got there: the evaluation and the learning curve without clocks."""
    result = load_agent(path)
    clocks = ("wall_time", "train_seconds", "cpu_seconds")
    curve = [{k: v for k, v in entry.items() if k not in clocks} for entry in result["learning_curve"]]
    evaluation = {k: v for k, v in result["evaluation"].items() if k != "model"}
    return {"timesteps": result["timesteps"], "evaluation": evaluation, "learning_curve": curve}


def warnings_in(out: str) -> list[str]:
    return [line for line in out.splitlines() if "warning" in line]


@pytest.mark.parametrize(
    "damage, named",
    [
        pytest.param(lambda checkpoint: (checkpoint / "model.zip").unlink(), "model.zip", id="model-deleted"),
        pytest.param(
            lambda checkpoint: os.truncate(checkpoint / "model.zip", (checkpoint / "model.zip").stat().st_size // 2),
            "model.zip",
            id="model-truncated",
        ),
        pytest.param(lambda checkpoint: (checkpoint / "vecnormalize.pkl").unlink(), "vecnormalize.pkl", id="no-normaliser"),
        pytest.param(lambda checkpoint: (checkpoint / "state.json").write_text("{"), "state.json", id="state-cut"),
    ],
)
def test_a_damaged_checkpoint_starts_the_unit_again_with_one_warning(smoke, tmp_path, capsys, damage, named):
    folder = copy_of(smoke, tmp_path)
    result = folder / "results" / "smoke" / "agents" / f"{UNITS[0]}.json"
    result.unlink()  # the unit was stopped before its result: its run folder has a checkpoint to resume
    checkpoint = folder / "runs" / "smoke" / UNITS[0] / "checkpoint"
    damage(checkpoint)
    capsys.readouterr()
    assert main(smoke_command(folder)) == 0
    out = capsys.readouterr().out
    warnings = warnings_in(out)
    assert len(warnings) == 1 and named in warnings[0] and "from scratch" in warnings[0], out
    assert comparable(result) == comparable(smoke / "results" / "smoke" / "agents" / f"{UNITS[0]}.json")
    assert main(smoke_command(folder)) == 0  # and it stays done
    assert warnings_in(capsys.readouterr().out) == []


def test_a_reference_file_of_another_preset_is_redone(smoke, tmp_path, capsys):
    folder = copy_of(smoke, tmp_path)
    path = folder / "results" / "smoke" / "references" / f"{PRESET}.json"
    committed = Path(__file__).resolve().parents[1] / "results" / "archive" / "full-wall-clock" / "references"
    shutil.copy(committed / "VSAEnergyPumpingLinearT4-v0.json", path)  # a valid file, of the T = 4 s preset
    capsys.readouterr()
    assert main(smoke_command(folder)) == 0
    warnings = warnings_in(capsys.readouterr().out)
    assert len(warnings) == 1 and str(path) in warnings[0] and "VSAEnergyPumpingLinearT4-v0" in warnings[0], warnings
    redone = json.loads(path.read_text())
    assert redone["env_id"] == PRESET and redone["optimum"]["final_time"] == 2.0


def test_a_reference_file_with_the_optimum_of_other_inputs_is_redone(smoke, tmp_path, capsys):
    folder = copy_of(smoke, tmp_path)
    path = folder / "results" / "smoke" / "references" / f"{PRESET}.json"
    record = json.loads(path.read_text())
    assert "final_time=2.0" in record["optimum_inputs"]
    record["optimum_inputs"] = record["optimum_inputs"].replace("final_time=2.0", "final_time=4.0")
    path.write_text(json.dumps(record))
    capsys.readouterr()
    assert main(smoke_command(folder)) == 0
    warnings = warnings_in(capsys.readouterr().out)
    assert len(warnings) == 1 and str(path) in warnings[0] and "optimum_inputs" in warnings[0], warnings
    assert "final_time=2.0" in json.loads(path.read_text())["optimum_inputs"]


def test_meta_json_of_the_wrong_shape_is_named_by_report_and_started_anew_by_benchmark(smoke, tmp_path, capsys):
    folder = copy_of(smoke, tmp_path)
    meta = folder / "results" / "smoke" / "meta.json"
    meta.write_text(json.dumps({"protocol": "smoke", "invocations": 5}))
    assert main(["report", str(folder / "results" / "smoke"), "--out", str(folder / "report")]) == 2
    line = one_error_line(capsys)
    assert str(meta) in line and "invocations" in line, line
    assert main(smoke_command(folder)) == 0
    warnings = warnings_in(capsys.readouterr().out)
    assert len(warnings) == 1 and str(meta) in warnings[0], warnings
    invocations = json.loads(meta.read_text())["invocations"]
    assert isinstance(invocations, list) and len(invocations) == 1


def test_a_name_read_from_a_result_file_never_becomes_a_path(smoke, tmp_path, capsys):
    folder = copy_of(smoke, tmp_path)
    path = folder / "results" / "smoke" / "agents" / f"{UNITS[0]}.json"
    record = json.loads(path.read_text())
    record["env_id"] = "../../escape"
    path.write_text(json.dumps(record))
    report = folder / "nested" / "report"
    assert main(["report", str(folder / "results" / "smoke"), "--out", str(report)]) == 2
    line = one_error_line(capsys)
    assert str(path) in line and "env_id" in line, line
    assert not list(folder.rglob("*escape*"))
    assert main(smoke_command(folder)) == 0  # the benchmark redoes the unit
    assert str(path) in "\n".join(warnings_in(capsys.readouterr().out))
    assert json.loads(path.read_text())["env_id"] == PRESET
    assert not list(folder.rglob("*escape*"))


@pytest.mark.parametrize("flag", ["--results", "--runs", "--out"])
def test_an_empty_folder_name_is_refused(tmp_path, capsys, flag, monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv = smoke_command(tmp_path)
    argv[argv.index(flag) + 1] = ""
    assert main(argv) == 2
    assert flag in one_error_line(capsys)
    assert list(tmp_path.iterdir()) == []


def test_a_refused_benchmark_leaves_none_of_the_folders_it_created(tmp_path, capsys):
    runs = tmp_path / "runs" / "smoke"
    runs.mkdir(parents=True)
    owner = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (runs / ".lock").write_text(f"{owner.pid} {process_start_time(owner.pid)}\n")  # another sweep's run folders
        assert main(smoke_command(tmp_path)) == 2
        assert f"pid {owner.pid}" in one_error_line(capsys)
    finally:
        owner.kill()
        owner.wait()
    assert sorted(path.name for path in tmp_path.iterdir()) == ["runs"]  # no results/, no report/
    assert main(smoke_command(tmp_path, "--ray-address", "bogus:1")) == 2
    assert "--ray-address" in one_error_line(capsys)
    assert sorted(path.name for path in tmp_path.iterdir()) == ["runs"]


@pytest.mark.skipif(shutil.which("git") is None, reason="needs git")
def test_the_recorded_commit_is_dirty_when_the_code_differs_and_only_then(tmp_path):
    """A campaign rewrites its report and result files as it goes: the units trained after that still run the
    commit they name. A change to the code (a module, a YAML setting, the project file), a new module or a deleted
    one is ``+dirty``."""
    from agents.train import git_commit

    repo = tmp_path / "checkout"
    for name in ("agents/hyperparams/ppo.yml", "envs/core.py", "pyproject.toml", "reports/full/report.md", "README.md"):
        (repo / name).parent.mkdir(parents=True, exist_ok=True)
        (repo / name).write_text("x\n")
    shutil.copy(REPOSITORY / ".gitignore", repo / ".gitignore")
    git = ["git", "-C", str(repo), "-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run([*git, "init", "-q"], check=True)
    subprocess.run([*git, "add", "."], check=True)
    subprocess.run([*git, "commit", "-q", "-m", "code"], check=True)
    head = subprocess.run([*git, "rev-parse", "HEAD"], capture_output=True, text=True, check=True).stdout.strip()
    assert git_commit(repo / "agents") == head  # asked from inside a package, as the trainer does
    (repo / "reports" / "full" / "report.md").write_text("regenerated\n")
    (repo / "results" / "full" / "agents").mkdir(parents=True)
    (repo / "results" / "full" / "agents" / "unit.json").write_text("{}")
    FolderLock(repo / "results" / "full", "a benchmark").acquire()
    assert git_commit(repo) == head
    for change in ("agents/hyperparams/ppo.yml", "pyproject.toml", "experiments/new_module.py", "envs/core.py"):
        path = repo / change
        saved = path.read_text() if path.exists() else None
        path.parent.mkdir(parents=True, exist_ok=True)
        if change == "envs/core.py":
            path.unlink()
        else:
            path.write_text("changed\n")
        assert git_commit(repo) == head + "+dirty", change
        if saved is None:
            path.unlink()
        else:
            path.write_text(saved)
        assert git_commit(repo) == head
    (tmp_path / "elsewhere").mkdir()
    assert git_commit(tmp_path / "elsewhere") is None  # not a checkout
