"""The case's ``solver.*`` keys mapped onto the solvers' options (docs/interface.md).

The solvers know no case: their options are plain dataclasses
(:mod:`sstopt.solvers.options`).  This module, on the application side, says
which option each key sets (:data:`CASE_KEYS`) and reads the keys' defaults
from those options, so that each default is declared once.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from ..dotted import get_dotted, replace_dotted
from ..solvers.options import DirectOptions

__all__ = ["CASE_KEYS", "case_default", "direct_options", "solver_options"]


def _screen(n: int) -> tuple[int, ...]:
    """The screening meshes of ``solver.screen_intervals = n``: n and 1.5 n intervals."""
    return (int(n), int(n) * 3 // 2)


#: ``solver.<key>`` of a case -> (the :class:`DirectOptions` field it sets, dotted for a
#: field of a nested group; the conversion from the key's value).
CASE_KEYS: dict[str, tuple[str, Any]] = {
    "screen_intervals": ("screen_intervals", _screen),
    "collocation_degree": ("degree", int),
    "mesh_tol": ("refinement.objective_tol", float),
    "max_refinements": ("refinement.max_refinements", int),
    "nlp_tol": ("nlp_tol", float),
    "max_iter": ("max_iter", int),
    "resim_tol": ("tolerances.resim", float),
    "time_limit_s": ("time_limit_s", float),
    "max_nodes": ("refinement.max_nodes", int),
    "memory_limit_mb": ("memory_limit_mb", float),
}

#: Keys whose option holds several values, of which the key gives the first.
_FIRST_OF = frozenset({"screen_intervals"})


def case_default(key: str) -> Any:
    """The default of ``solver.<key>``: read from :class:`DirectOptions` (one source)."""
    value = get_dotted(DirectOptions(), CASE_KEYS[key][0])
    return value[0] if key in _FIRST_OF else value


def direct_options(section: Any) -> DirectOptions:
    """The :class:`DirectOptions` a ``solver`` section asks for (any object with the keys)."""
    options = DirectOptions()
    for key, (field_name, convert) in CASE_KEYS.items():
        if hasattr(section, key):
            options = replace_dotted(options, field_name, convert(getattr(section, key)))
    return options


def solver_options(options_class: type, section: Any) -> Any:
    """The options of ``options_class`` that a ``solver`` section asks for.

    :class:`DirectOptions` from the keys; an options class with a ``direct`` stage
    (:class:`sstopt.solvers.driver.AutoOptions`) gets them for that stage and its
    defaults otherwise; any other class (the indirect method's), its defaults: no key
    sets them.
    """
    if options_class is DirectOptions:
        return direct_options(section)
    names = {f.name for f in dataclasses.fields(options_class)}
    if "direct" in names:
        return options_class(direct=direct_options(section))
    return options_class()
