"""What every benchmark and report records about the machine it ran on (one definition)."""

from __future__ import annotations

import os
import platform
from datetime import UTC, datetime
from typing import Any


def machine_info(**extra: Any) -> dict[str, Any]:
    """Platform, processor, cores, load average, Python, the numeric and RL libraries' versions, and the date.

    ``extra`` adds (or overrides) fields, e.g. the number of rounds of a speed measurement.
    """
    import gymnasium
    import numpy
    import scipy

    info: dict[str, Any] = {
        "date": datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpus": os.cpu_count(),
        "load_average": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
        "gymnasium": gymnasium.__version__,
        **{name: _installed(name) for name in ("torch", "stable-baselines3", "sb3-contrib")},
    }
    info.update(extra)
    return info


def _installed(distribution: str) -> str | None:
    """The installed version of ``distribution``, ``None`` if it is not installed.

    Read from its metadata, without importing it; but an imported torch's own version, which names its build
    (``2.14.1+cu130``, ``2.13.0+cpu``) where the metadata may not.
    """
    import sys
    from importlib import metadata

    if distribution == "torch" and "torch" in sys.modules:
        return str(sys.modules["torch"].__version__)
    try:
        return metadata.version(distribution)
    except metadata.PackageNotFoundError:
        return None


def machine_line(info: dict[str, Any] | None = None) -> str:
    """One line for a report header: ``x86_64, 2 cores, Linux-..., Python 3.11.7``."""
    info = info or machine_info()
    return f"{info['processor']}, {info['cpus']} cores, {info['platform']}, Python {info['python']}"


def speed_probe(repeats: int = 7) -> dict[str, float]:
    """How fast this machine runs the two halves of a training, now: median times of two fixed workloads.

    ``torch_ms``: one forward and backward pass of a 256x256 MLP (the policy and value sizes of the on-policy
    blocks of agents/hyperparams) on a batch of 1024 with one torch thread, the unit of an on-policy algorithm's
    gradient step; ``python_ms``: 100 000 rounds of a pure-Python loop, the unit of env stepping through
    Python wrappers. A wall-clock budget buys as much training as these allow, so runs on machines whose
    probes differ were not given equal computation by equal minutes. About half a second.
    """
    import time

    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        generator = torch.Generator().manual_seed(0)
        net = torch.nn.Sequential(
            torch.nn.Linear(4, 256), torch.nn.Tanh(), torch.nn.Linear(256, 256), torch.nn.Tanh(), torch.nn.Linear(256, 2)
        )
        x = torch.randn(1024, 4, generator=generator)

        def torch_round() -> None:
            net.zero_grad()
            net(x).square().mean().backward()

        def python_round() -> None:
            total = 0.0
            for i in range(100_000):
                total += (i % 7) * 0.5

        timings: dict[str, float] = {}
        for name, work in (("torch_ms", torch_round), ("python_ms", python_round)):
            work()  # warm up
            samples = []
            for _ in range(repeats):
                start = time.perf_counter()
                work()
                samples.append((time.perf_counter() - start) * 1000.0)
            timings[name] = float(sorted(samples)[len(samples) // 2])
        return timings
    finally:
        torch.set_num_threads(threads)
