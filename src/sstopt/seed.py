"""The seed report's printed numbers (``sstopt/data/seed_results.json``).

A transcription of every figure the seed report prints (Tables 1-4, the
sensitivities, the baseline's text).  Units: s, ft, BTU/ft^2, lb, lb/hr/lb;
``W_ratio`` is W(t_f)/W0.  Outputs compare against these values and state the
difference.
"""

from __future__ import annotations

import copy
import functools
import json
from importlib import resources
from typing import Any

__all__ = ["seed_results", "seed_table1"]


@functools.cache
def _load() -> dict[str, Any]:
    text = resources.files("sstopt").joinpath("data", "seed_results.json").read_text("utf-8")
    return json.loads(text)


def seed_results() -> dict[str, Any]:
    """The whole transcription as a dict (a fresh copy; safe to modify)."""
    return copy.deepcopy(_load())


def seed_table1() -> dict[str, dict[str, float]]:
    """Seed Table 1: ``{CFG: {"LD0", "TW0", "SFC0"}}`` for baseline, high_LD, high_TW, low_SFC."""
    return copy.deepcopy(_load()["table1_efficiency_at_initial_condition"])
