"""The benchmark under faults: kill -9, Ctrl-C, a second run on the same folder, damaged result files.

The sweeps here run the hidden ``--protocol smoke`` (two 64-step PPO units with tiny networks on the
cheapest preset, no Fig. 6 curve) as a real ``ejgym benchmark`` process with two spawned workers.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from experiments.benchmark import load_protocol
from experiments.cli import main
from experiments.processes import FolderLock, pid_alive
from experiments.result_files import load_agent, load_reference

ROOT = Path(__file__).resolve().parents[1]
PRESET = "VSAEnergyPumpingLinearT2-v0"
UNITS = (f"{PRESET}__ppo__0", f"{PRESET}__ppo__1")


def benchmark_command(folder: Path, jobs: int = 2) -> list[str]:
    return [
        *("benchmark", "--protocol", "smoke", "--jobs", str(jobs), "--quiet"),
        *("--results", str(folder / "results"), "--runs", str(folder / "runs"), "--out", str(folder / "report")),
    ]


def start(folder: Path) -> subprocess.Popen:
    """``ejgym benchmark --protocol smoke --jobs 2`` in its own process group, as a shell job would be."""
    environment = {**os.environ, "PYTHONPATH": str(ROOT), "PYTHONWARNINGS": "ignore"}
    return subprocess.Popen(
        [sys.executable, "-m", "experiments.cli", *benchmark_command(folder)],
        cwd=folder,
        env=environment,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def worker_pids(process: subprocess.Popen, count: int = 2, timeout: float = 60.0) -> list[int]:
    """The pids the benchmark logs as it starts its workers."""
    pids: list[int] = []
    deadline = time.monotonic() + timeout
    while len(pids) < count and time.monotonic() < deadline:
        line = process.stdout.readline()
        if not line:
            break
        if "in worker pid" in line:
            pids.append(int(line.rsplit("pid", 1)[1].split()[0]))
    assert len(pids) == count, f"the benchmark started {len(pids)} workers"
    return pids


def wait_gone(pids: list[int], timeout: float) -> list[int]:
    """The pids still alive after ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and any(pid_alive(pid) for pid in pids):
        time.sleep(0.1)
    return [pid for pid in pids if pid_alive(pid)]


def finish(folder: Path) -> None:
    """Run the smoke benchmark to its end in this process."""
    assert main(benchmark_command(folder, jobs=1)) == 0


def comparable(path: Path) -> dict:
    """What must not depend on interruptions: the evaluation and the learning curve without wall-clock times."""
    result = load_agent(path)
    clocks = ("wall_time", "train_seconds", "cpu_seconds")
    curve = [{k: v for k, v in entry.items() if k not in clocks} for entry in result["learning_curve"]]
    evaluation = {k: v for k, v in result["evaluation"].items() if k != "model"}  # the model file's path
    return {"timesteps": result["timesteps"], "evaluation": evaluation, "learning_curve": curve}


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    """One uninterrupted smoke benchmark with two workers."""
    folder = tmp_path_factory.mktemp("clean")
    process = start(folder)
    _, stderr = process.communicate(timeout=300)
    assert process.returncode == 0, stderr
    assert "Traceback" not in stderr, stderr
    agents = folder / "results" / "smoke" / "agents"
    assert sorted(path.stem for path in agents.glob("*.json")) == sorted(UNITS)
    assert not (folder / "results" / "smoke" / ".lock").exists()  # released at the end
    return folder


def copy_of(clean: Path, tmp_path: Path) -> Path:
    for name in ("results", "runs"):
        shutil.copytree(clean / name, tmp_path / name)
    return tmp_path


def test_kill_9_of_the_benchmark_leaves_no_worker_and_a_rerun_resumes(clean, tmp_path, capsys):
    process = start(tmp_path)
    pids = worker_pids(process)
    assert all(pid_alive(pid) for pid in pids)  # they are working when their parent dies
    os.kill(process.pid, signal.SIGKILL)
    process.wait(timeout=30)
    assert wait_gone(pids, timeout=15) == [], "workers outlived their parent"
    lock = FolderLock(tmp_path / "results" / "smoke")
    assert lock.owner() == process.pid  # a stale lock: its owner is dead ...
    reference = tmp_path / "results" / "smoke" / "references" / f"{PRESET}.json"
    before = reference.read_bytes()
    finish(tmp_path)  # ... and taken over by the rerun
    assert reference.read_bytes() == before  # a finished unit is not redone
    for unit in UNITS:
        path = tmp_path / "results" / "smoke" / "agents" / f"{unit}.json"
        assert comparable(path) == comparable(clean / "results" / "smoke" / "agents" / f"{unit}.json"), unit


def test_sigterm_of_the_benchmark_leaves_no_worker(tmp_path):
    process = start(tmp_path)
    pids = worker_pids(process)
    os.kill(process.pid, signal.SIGTERM)  # plain `kill`
    _, stderr = process.communicate(timeout=60)
    assert wait_gone(pids, timeout=15) == []
    assert "Traceback" not in stderr, stderr
    assert process.returncode == 128 + signal.SIGTERM
    assert not (tmp_path / "results" / "smoke" / ".lock").exists()


def test_ctrl_c_saves_what_runs_starts_nothing_and_exits_in_one_line(clean, tmp_path):
    process = start(tmp_path)
    pids = worker_pids(process)
    runs = tmp_path / "runs" / "smoke"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not all((runs / unit / "config.json").exists() for unit in UNITS):
        time.sleep(0.05)  # until both units train
    interrupted = time.monotonic()
    os.killpg(process.pid, signal.SIGINT)  # Ctrl-C in a terminal: the whole process group
    _, stderr = process.communicate(timeout=60)
    assert time.monotonic() - interrupted < 20
    assert process.returncode == 130, stderr
    assert "Traceback" not in stderr, stderr
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert lines[-1].startswith("ejgym: interrupted"), stderr
    assert wait_gone(pids, timeout=15) == []
    for unit in UNITS:  # each unit either finished or left a checkpoint to resume from
        finished = (tmp_path / "results" / "smoke" / "agents" / f"{unit}.json").exists()
        assert finished or (runs / unit / "checkpoint" / "state.json").exists(), unit
    finish(tmp_path)
    for unit in UNITS:
        result = load_agent(tmp_path / "results" / "smoke" / "agents" / f"{unit}.json")
        episodes = load_protocol("smoke").budget.test_episodes  # the selected model's test episodes
        assert result["timesteps"] >= 64 and result["evaluation"]["summary"]["count"] == episodes == 2


def test_a_second_benchmark_on_the_same_results_refuses_to_start(clean, tmp_path, capsys):
    folder = copy_of(clean, tmp_path)
    owner = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (folder / "results" / "smoke" / ".lock").write_text(f"{owner.pid}\n")
        assert main(benchmark_command(folder, jobs=1)) == 2
        error = capsys.readouterr().err
        assert f"pid {owner.pid}" in error and "Traceback" not in error
    finally:
        owner.kill()
        owner.wait()
    finish(folder)  # the owner is dead: its lock is stale and taken over
    assert not (folder / "results" / "smoke" / ".lock").exists()


@pytest.mark.parametrize(
    "damage",
    [
        pytest.param(lambda path: os.truncate(path, path.stat().st_size // 2), id="truncated"),
        pytest.param(lambda path: path.write_text("not json at all"), id="not-json"),
        pytest.param(lambda path: path.write_text("{}"), id="empty-object"),
        pytest.param(lambda path: path.write_text("[1, 2]"), id="a-list"),
        pytest.param(lambda path: path.write_text(""), id="empty"),
    ],
)
def test_a_damaged_result_file_is_named_by_report_and_redone_by_benchmark(clean, tmp_path, capsys, damage):
    folder = copy_of(clean, tmp_path)
    path = folder / "results" / "smoke" / "agents" / f"{UNITS[0]}.json"
    damage(path)
    assert main(["report", str(folder / "results" / "smoke"), "--out", str(folder / "report")]) == 2
    error = capsys.readouterr().err
    assert str(path) in error and "Traceback" not in error and len(error.strip().splitlines()) == 1, error
    finish(folder)
    out = capsys.readouterr().out
    warnings = [line for line in out.splitlines() if "warning" in line]
    assert len(warnings) == 1 and str(path) in warnings[0], out
    assert "1 of 2 training runs already finished; 1 to go" in out
    assert comparable(path) == comparable(clean / "results" / "smoke" / "agents" / f"{UNITS[0]}.json")


def test_a_damaged_reference_file_is_redone(clean, tmp_path, capsys):
    folder = copy_of(clean, tmp_path)
    path = folder / "results" / "smoke" / "references" / f"{PRESET}.json"
    path.write_text(json.dumps({"env_id": PRESET, "kind": "vsa"}))
    assert main(["report", str(folder / "results" / "smoke"), "--out", str(folder / "report")]) == 2
    assert str(path) in capsys.readouterr().err
    finish(folder)
    assert str(path) in capsys.readouterr().out
    assert load_reference(path)["optimum"] == load_reference(clean / "results" / "smoke" / "references" / path.name)["optimum"]


def test_a_lock_whose_pid_was_reused_by_another_process_is_stale(tmp_path):
    other = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        lock = FolderLock(tmp_path)
        lock.path.write_text(f"{other.pid} 1\n")  # the owner started at tick 1, this process did not
        if Path(f"/proc/{other.pid}/stat").exists():
            lock.acquire()
            assert lock.owner() == os.getpid()
            lock.release()
            assert not lock.path.exists()
        lock.path.write_text(f"{other.pid}\n")  # no start time recorded: the live pid holds it
        with pytest.raises(ValueError, match=f"pid {other.pid}"):
            FolderLock(tmp_path).acquire()
    finally:
        other.kill()
        other.wait()


@pytest.mark.parametrize("content", ["{}", "[1, 2]", '{"final_times": [0.5, 1.0], "linear": {"max_de'])
def test_a_damaged_curve_file_is_named_by_report(clean, tmp_path, capsys, content):
    from agents.problems import PROBLEMS

    folder = copy_of(clean, tmp_path)
    name = next(problem.curve_name for problem in PROBLEMS.values() if problem.curve_name is not None)
    path = folder / "results" / "smoke" / "references" / f"{name}.json"
    path.write_text(content)
    assert main(["report", str(folder / "results" / "smoke"), "--out", str(folder / "report")]) == 2
    error = capsys.readouterr().err
    assert str(path) in error and "Traceback" not in error, error


def test_a_ctrl_c_while_a_worker_starts_stops_the_sweep(monkeypatch):
    """A SIGINT that arrives while a worker is being started is held back, not lost: once the worker is started,
    the sweep stops it and raises ``Interrupted``. (It used to be ignored then, and the sweep ran on to the end.)"""
    import multiprocessing.context

    from experiments.processes import Interrupted, Task, run_in_workers

    original = multiprocessing.context.SpawnProcess.start
    started: list[int] = []

    def start_with_a_ctrl_c(process):
        if not started:
            os.kill(os.getpid(), signal.SIGINT)  # the first Ctrl-C, in the middle of the first worker's start
        original(process)
        started.append(process.pid)

    monkeypatch.setattr(multiprocessing.context.SpawnProcess, "start", start_with_a_ctrl_c)
    results: list[str] = []
    # Python's own handler, as in a terminal: a shell that starts the tests in the background hands them SIGINT ignored
    inherited = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(Interrupted):
            run_in_workers([Task(f"sleep {k}", time.sleep, (30,)) for k in range(3)], 2, lambda key, _: results.append(key))
        after = signal.getsignal(signal.SIGINT)
    finally:
        signal.signal(signal.SIGINT, inherited)
    assert results == [] and len(started) == 1  # the first worker was interrupted, not slept out; no other started
    assert not pid_alive(started[0])
    assert after is signal.default_int_handler  # the sweep's own handler is gone, the one before it is back
    assert signal.SIGINT not in signal.pthread_sigmask(signal.SIG_BLOCK, set())  # and so is the mask
