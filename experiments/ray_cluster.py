"""Connecting to a Ray cluster for the benchmark's trainings (``ejgym benchmark --ray-address``)."""

from __future__ import annotations

from typing import Any

RAY_RETRIES = 3
"""Times a Ray task is run again after its worker process or node died (Ray's ``max_retries``)."""

RAY_GRACE_SECONDS = 60.0
"""After Ctrl-C, how long the cancelled Ray tasks may take to save their checkpoints."""

RAY_CONNECT_SECONDS = 30.0
"""How long ``--ray-address`` may take to answer (Ray itself would wait for minutes)."""


def connect_ray(address: str, jobs: int) -> Any:
    """``ray.init`` of ``address`` (``'local'``: a cluster started here with ``jobs`` CPUs), bounded in time.

    A bad address is a ``ValueError`` naming ``--ray-address``: a host that does not resolve, a port nothing
    listens on, or no Ray answering within :data:`RAY_CONNECT_SECONDS`.
    """
    import socket
    import threading

    try:
        import ray
    except ImportError as error:
        raise ValueError('--ray-address needs Ray: pip install "elastic-joint-gym[cluster]"') from error
    if ray.is_initialized():
        return ray
    if address == "local":
        ray.init(num_cpus=max(1, jobs), include_dashboard=False, log_to_driver=False)
        return ray
    if address != "auto":
        target = address.removeprefix("ray://")
        host, _, port = target.rpartition(":")
        if not host or not port.isdigit() or not 0 < int(port) < 65536:
            raise ValueError(f"--ray-address must be HOST:PORT (port 1-65535), 'auto' or 'local', got {address!r}")
        try:
            with socket.create_connection((host.strip("[]"), int(port)), timeout=5.0):
                pass
        except OSError as error:
            raise ValueError(f"--ray-address {address}: no Ray cluster answers there ({error.strerror or error})") from None
    outcome: list[BaseException | None] = []

    def init() -> None:
        try:  # every node needs this package installed (pip install elastic-joint-gym)
            ray.init(address=address, log_to_driver=False)
            outcome.append(None)
        except BaseException as error:  # reported in the caller's thread
            outcome.append(error)

    thread = threading.Thread(target=init, name="ray-init", daemon=True)
    thread.start()
    thread.join(RAY_CONNECT_SECONDS)
    if not outcome:
        raise ValueError(f"--ray-address {address}: no Ray cluster answered within {RAY_CONNECT_SECONDS:g} s")
    if outcome[0] is not None:
        detail = str(outcome[0]).strip().splitlines()[0] if str(outcome[0]).strip() else type(outcome[0]).__name__
        raise ValueError(f"--ray-address {address}: cannot connect to a Ray cluster ({detail})")
    return ray
