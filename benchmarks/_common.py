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
