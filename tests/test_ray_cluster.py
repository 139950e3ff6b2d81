"""The benchmark on a Ray cluster of two nodes on this machine: a node lost mid-sweep, Ctrl-C, a bad address.

The cluster is a head and a second node started with ``ray start`` on the loopback interface. Ray rewrites
a loopback address to the machine's outward one (``resolve_ip_for_localhost``); so that nothing listens
beyond loopback, the ``ray start`` and benchmark processes of these tests run with that rewrite turned off.
The sweeps take a minute or more: marked ``ray``, run by ``.ci/run`` apart from the default run.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from experiments.benchmark import load_protocol
from experiments.result_files import load_agent

pytest.importorskip("ray", reason="Ray is in the 'cluster' extra")
pytestmark = pytest.mark.ray

ROOT = Path(__file__).resolve().parents[1]
PRESET = "VSAEnergyPumpingLinearT2-v0"
UNITS = (f"{PRESET}__ppo__0", f"{PRESET}__ppo__1")
LOOPBACK = "import ray._private.services as services; services.resolve_ip_for_localhost = lambda host: host; "
RAY_CLI = LOOPBACK + "import sys; from ray.scripts.scripts import main; sys.argv[0] = 'ray'; main()"
EJGYM = LOOPBACK + "import sys; from experiments.cli import main; sys.exit(main())"
ENVIRONMENT = {**os.environ, "PYTHONPATH": str(ROOT), "PYTHONWARNINGS": "ignore", "RAY_USAGE_STATS_ENABLED": "0"}


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def command_line(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return ""


def parent(pid: int) -> int:
    try:
        return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])
    except (OSError, IndexError, ValueError):
        return -1


def processes_of(folder: str) -> set[int]:
    """The processes of the Ray node whose temp dir is ``folder``: those naming it and all their descendants."""
    pids = [int(name) for name in os.listdir("/proc") if name.isdigit() and int(name) != os.getpid()]
    found = {pid for pid in pids if folder in command_line(pid)}
    grown = True
    while grown:
        grown = False
        for pid in pids:
            if pid not in found and parent(pid) in found:
                found.add(pid)
                grown = True
    return found


def kill_node(folder: str) -> None:
    """SIGKILL every process of one node (``ray stop`` cannot pick a node; it would also stop other users' Ray)."""
    for pid in processes_of(folder):
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass


class Cluster:
    """A head and a second node, each with its own temp dir, every address on 127.0.0.1."""

    def __init__(self) -> None:
        self.port = free_port()
        self.address = f"127.0.0.1:{self.port}"
        self.head = tempfile.mkdtemp(prefix="ejgray-head-", dir="/tmp")  # short: Ray's socket paths have a limit
        self.second = tempfile.mkdtemp(prefix="ejgray-node-", dir="/tmp")

    def ray(self, *arguments: str) -> None:
        subprocess.run(
            [sys.executable, "-c", RAY_CLI, *arguments], env=ENVIRONMENT, check=True, capture_output=True, timeout=180
        )

    def start(self) -> None:
        common = ("--node-ip-address=127.0.0.1", "--num-cpus=1", "--disable-usage-stats")
        self.ray(
            "start", "--head", f"--port={self.port}", f"--ray-client-server-port={free_port()}",
            "--include-dashboard=false", f"--temp-dir={self.head}", *common,
        )  # fmt: skip
        self.ray("start", f"--address={self.address}", f"--temp-dir={self.second}", *common)

    def second_node_runs_a_unit(self) -> bool:
        return any(command_line(pid).startswith("ray::_remote_training") for pid in processes_of(self.second))

    def stop(self) -> None:
        for folder in (self.second, self.head):
            kill_node(folder)
            shutil.rmtree(folder, ignore_errors=True)


@pytest.fixture
def cluster():
    cluster = Cluster()
    try:
        cluster.start()
        yield cluster
    finally:
        cluster.stop()


def benchmark(folder: Path, address: str) -> subprocess.Popen:
    """``ejgym benchmark --protocol smoke --ray-address ADDRESS`` (two 64-step PPO units)."""
    return subprocess.Popen(
        [
            *(sys.executable, "-c", EJGYM, "benchmark", "--protocol", "smoke", "--quiet", "--ray-address", address),
            *("--results", str(folder / "results"), "--runs", str(folder / "runs"), "--out", str(folder / "report")),
        ],
        cwd=folder,
        env=ENVIRONMENT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def reference_results(folder: Path) -> dict[str, dict]:
    """The smoke units trained without Ray, in this process."""
    from experiments.cli import main

    argv = ["benchmark", "--protocol", "smoke", "--jobs", "1", "--quiet", "--results", str(folder / "results")]
    assert main([*argv, "--runs", str(folder / "runs"), "--out", str(folder / "report")]) == 0
    return {unit: comparable(folder / "results" / "smoke" / "agents" / f"{unit}.json") for unit in UNITS}


def comparable(path: Path) -> dict:
    result = load_agent(path)
    clocks = ("wall_time", "train_seconds", "cpu_seconds")
    curve = [{k: v for k, v in entry.items() if k not in clocks} for entry in result["learning_curve"]]
    evaluation = {k: v for k, v in result["evaluation"].items() if k != "model"}
    return {"timesteps": result["timesteps"], "evaluation": evaluation, "learning_curve": curve}


def test_a_node_lost_mid_sweep_loses_no_unit_and_counts_none_twice(cluster, tmp_path):
    (tmp_path / "ray").mkdir()
    process = benchmark(tmp_path / "ray", cluster.address)
    deadline = time.monotonic() + 240
    while not cluster.second_node_runs_a_unit() and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.05)
    assert cluster.second_node_runs_a_unit(), "no unit ran on the second node"
    kill_node(cluster.second)  # mid-unit: its worker and its raylet die at once
    out, err = process.communicate(timeout=600)
    assert process.returncode == 0, err
    assert "Traceback" not in err, err
    agents = tmp_path / "ray" / "results" / "smoke" / "agents"
    assert sorted(path.stem for path in agents.glob("*.json")) == sorted(UNITS)
    for unit in UNITS:  # each written once, when its (retried) task returned
        assert sum(line.split("done: ", 1)[1].startswith(f"{unit} ->") for line in out.splitlines() if "done: " in line) == 1
    clean = reference_results(tmp_path / "clean")
    for unit in UNITS:  # neither lost nor trained twice: what the unit gives without Ray
        assert comparable(agents / f"{unit}.json") == clean[unit], unit
        steps = [entry["timesteps"] for entry in load_agent(agents / f"{unit}.json")["learning_curve"]]
        assert steps == sorted(set(steps)), steps


def test_ctrl_c_cancels_the_ray_tasks_and_keeps_what_runs(cluster, tmp_path):
    process = benchmark(tmp_path, cluster.address)
    runs = tmp_path / "runs" / "smoke"
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and not all((runs / unit / "config.json").exists() for unit in UNITS):
        time.sleep(0.02)  # until both units train, one on each node
    process.send_signal(signal.SIGINT)  # Ctrl-C of the benchmark alone: the units run in Ray's workers
    _, err = process.communicate(timeout=180)
    assert process.returncode == 130, err
    assert "Traceback" not in err, err
    lines = [line for line in err.splitlines() if line.strip() and "ejgym" in line]
    assert lines[-1].startswith("ejgym: interrupted") and "Ray" in lines[-1], err
    for unit in UNITS:  # each unit finished, or saved a checkpoint to resume from
        finished = (tmp_path / "results" / "smoke" / "agents" / f"{unit}.json").exists()
        assert finished or (runs / unit / "checkpoint" / "state.json").exists(), unit
    again = benchmark(tmp_path, cluster.address)
    _, err = again.communicate(timeout=600)
    assert again.returncode == 0, err
    for unit in UNITS:
        result = load_agent(tmp_path / "results" / "smoke" / "agents" / f"{unit}.json")
        episodes = load_protocol("smoke").budget.test_episodes  # the selected model's test episodes
        assert result["timesteps"] == 64 and result["evaluation"]["summary"]["count"] == episodes == 2
    assert json.loads((tmp_path / "results" / "smoke" / "meta.json").read_text())["invocations"][-1]


def test_a_bad_ray_address_is_one_line(tmp_path):
    for address in ("bogus:1", f"127.0.0.1:{free_port()}", "127.0.0.1", "127.0.0.1:99999"):
        process = benchmark(tmp_path, address)
        _, err = process.communicate(timeout=120)
        lines = [line for line in err.splitlines() if line.strip()]
        assert process.returncode == 2 and len(lines) == 1 and "--ray-address" in lines[0], (address, err)
        assert list(tmp_path.iterdir()) == []  # nothing created
