"""Run independent study tasks in parallel processes, with a progress line on stderr.

Each task is a top-level function and its arguments (both picklable); its
result depends on its arguments only, so a study gives the same numbers
whatever the number of processes.
"""

from __future__ import annotations

import multiprocessing as mp
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from typing import Any, TextIO


@dataclass
class Progress:
    """A one-line progress bar with rate and time remaining (on stderr by default)."""

    total: int
    label: str = ""
    stream: TextIO | None = None
    done: int = 0
    start: float = field(default_factory=time.perf_counter)
    enabled: bool = True

    def advance(self, n: int = 1, note: str = "") -> None:
        """Count ``n`` more finished items and redraw."""
        self.done += n
        if not self.enabled:
            return
        stream = self.stream or sys.stderr
        elapsed = time.perf_counter() - self.start
        rate = self.done / elapsed if elapsed > 0 else 0.0
        left = (self.total - self.done) / rate if rate > 0 else float("nan")
        width = 24
        filled = int(width * self.done / max(self.total, 1))
        bar = "#" * filled + "." * (width - filled)
        eta = f"{left:5.1f} s left" if left == left else "   ?  s left"
        end = "\n" if self.done >= self.total else ""
        stream.write(f"\r{self.label:<22s} [{bar}] {self.done}/{self.total} "
                     f"{rate:5.2f}/s {eta} {note[:30]:<30s}{end}")
        stream.flush()


def _context():
    return mp.get_context("fork") if sys.platform.startswith("linux") else mp.get_context("spawn")


def run_tasks(tasks: Sequence[tuple[Callable[..., Any], tuple]], jobs: int = 1,
              progress: Progress | None = None) -> list[Any]:
    """Run ``fn(*args)`` for every task; return the results in task order.

    ``jobs > 1`` uses that many worker processes; ``jobs == 1`` runs in this
    process.  Exceptions propagate (after the other tasks are cancelled).
    """
    results: list[Any] = [None] * len(tasks)
    if jobs <= 1 or len(tasks) <= 1:
        for i, (fn, args) in enumerate(tasks):
            results[i] = fn(*args)
            if progress:
                progress.advance()
        return results
    with ProcessPoolExecutor(max_workers=min(jobs, len(tasks)), mp_context=_context()) as pool:
        futures = {pool.submit(fn, *args): i for i, (fn, args) in enumerate(tasks)}
        try:
            for fut in as_completed(futures):
                results[futures[fut]] = fut.result()
                if progress:
                    progress.advance()
        except BaseException:
            for fut in futures:
                fut.cancel()
            raise
    return results
