"""Helpers shared by the benchmark scripts (``python benchmarks/X.py`` from any folder)."""

from __future__ import annotations

import json
import os
import statistics


def stats(xs) -> dict:
    """Median, min, max and count of a list of timings (s)."""
    return {"median": statistics.median(xs), "min": min(xs), "max": max(xs), "n": len(xs)}


def finish(report: dict, path: str | None, note: str) -> None:
    """Print the machine's load with ``note``, and write ``report`` as JSON to ``path`` if given."""
    print(f"load average {os.getloadavg()[0]:.2f} ({note})")
    if path:
        with open(path, "w") as fh:
            json.dump(report, fh, indent=1)


def bytecode_as_installed() -> None:
    """Let this process's children write and use ``.pyc`` files, as a normal install does.

    A sandbox that sets ``PYTHONDONTWRITEBYTECODE`` makes every child process compile the
    package from source (0.14 s of CPU for sstopt alone); a user's machine does not.
    """
    os.environ.pop("PYTHONDONTWRITEBYTECODE", None)
