"""Vehicle sizing: maximise the payload over design keys, the trajectory inside the loop.

- :mod:`.spec`: the sizing file (``[base]``, ``[design]``) and its validation;
- :mod:`.model`: one design point (certified inner solve, payload, adjoint gradient);
- :mod:`.orbit`: the to-orbit mission's design point (payload in orbit, its gradient);
- :mod:`.optimizer`: the outer SLSQP loop, its KKT certificate and the handling of
  designs that cannot reach orbit;
- the report is :mod:`sstopt.report.sizing`, the command :mod:`sstopt.cli.size`.

The names below are imported lazily (``sstopt --help`` loads only the parser).
"""

from __future__ import annotations

import importlib
from typing import Any

_LAZY = {
    "DESIGN_KEYS": ".spec", "DesignVariable": ".spec", "SizingError": ".spec",
    "SizingSpec": ".spec", "load_sizing": ".spec", "parse_sizing": ".spec",
    "default_sizing": ".spec", "needs_flown_heat": ".spec", "ROCKET_DESIGN_KEYS": ".spec",
    "DesignEvaluation": ".model", "SizingModel": ".model", "homogeneity_residual": ".model",
    "payload_of": ".model", "SizingResult": ".optimizer", "size": ".optimizer",
}

__all__ = list(_LAZY)


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name], __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
