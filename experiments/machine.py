"""What every benchmark and report records about the machine it ran on (one definition)."""

from __future__ import annotations

import os
import platform
from datetime import UTC, datetime
from typing import Any


def machine_info(**extra: Any) -> dict[str, Any]:
    """Platform, processor, cores, load average, Python and the numeric libraries' versions, and the date.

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
    }
    info.update(extra)
    return info


def machine_line(info: dict[str, Any] | None = None) -> str:
    """One line for a report header: ``x86_64, 2 cores, Linux-..., Python 3.11.7``."""
    info = info or machine_info()
    return f"{info['processor']}, {info['cpus']} cores, {info['platform']}, Python {info['python']}"
