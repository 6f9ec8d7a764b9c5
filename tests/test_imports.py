"""What ``sstopt solve --json`` imports (issue 13): no scipy, no matplotlib.

scipy costs about 0.5 s of import (scipy.interpolate alone pulls scipy.special,
scipy.optimize and numpy.f2py) and matplotlib more, for a whole-process solve
of about a second: the solve path must not load them.  Structural checks in a
fresh interpreter (never a timing): the modules the command imports, and the
command itself run to the end on the baseline (method auto: the direct solve,
the indirect polish, its checks and the JSON summary).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"

#: Heavy packages the solve path must not import.
HEAVY = ("scipy", "matplotlib")

#: Standard modules only a misspelt key (difflib) or a compilation (subprocess: the C
#: compiler; its identity is remembered in the cache) needs: imported on those paths only.
LAZY = ("difflib", "subprocess")

_REPORT = """
import json, sys
heavy = sorted({m.split(".")[0] for m in sys.modules} & set(HEAVY + LAZY))
print("IMPORTED " + json.dumps(heavy))
"""


def _run(code: str) -> tuple[list[str], str]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(SRC), *filter(None, [os.environ.get("PYTHONPATH")])]),
        "OMP_NUM_THREADS": "1", "SSTOPT_COMPILE": "off"}
    prog = f"HEAVY = {HEAVY!r}\nLAZY = {LAZY!r}\n{code}\n{_REPORT}"
    out = subprocess.run([sys.executable, "-c", prog], capture_output=True, text=True,
                         env=env, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    line = next(v for v in out.stdout.splitlines() if v.startswith("IMPORTED "))
    return json.loads(line.removeprefix("IMPORTED ")), out.stdout


def test_solve_modules_import_no_scipy_matplotlib_difflib_or_subprocess():
    heavy, _ = _run("import sstopt.cli, sstopt.config.loader, sstopt.solvers.driver, "
                    "sstopt.solvers.indirect, sstopt.report.export, sstopt.solution")
    assert heavy == []


def test_solve_json_runs_without_scipy_matplotlib_difflib_or_subprocess():
    code = ("import contextlib, io\n"
            "from sstopt.cli import main\n"
            "buf = io.StringIO()\n"
            "with contextlib.redirect_stdout(buf):\n"
            "    rc = main(['solve', '--json'])\n"
            "print('SUMMARY ' + buf.getvalue().strip())\n"
            "assert rc == 0, rc\n")
    heavy, stdout = _run(code)
    summary = json.loads(next(v for v in stdout.splitlines()
                              if v.startswith("SUMMARY ")).removeprefix("SUMMARY "))
    assert summary["status"] == "optimal"
    assert "Polished from the direct solution" in summary["message"]   # the polish ran
    assert heavy == []
