"""The ``sstopt`` command's entry (sstopt/_entry.py): Ctrl-C while the command line imports.

The console script and ``python -m sstopt`` call :func:`sstopt._entry.main`,
which installs the interrupt handling (docs/interface.md, "Interrupts") before
it imports :mod:`sstopt.cli`.  The signal is raised by the child process
itself at a chosen import (a meta-path finder of the test's own script, no
hook in the package), so it lands inside the command line's imports every
time; before this entry, the same signal printed a KeyboardInterrupt traceback.
"""

from __future__ import annotations

import gc
import os
import signal
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: The child: raise ``SIG`` in itself when the module ``TARGET`` is first looked up.
CHILD = """
import os, signal, sys
SIG, TARGET = int(sys.argv[1]), sys.argv[2]

class Trip:
    def find_spec(self, name, path=None, target=None):
        if name == TARGET:
            sys.meta_path.remove(self)
            os.kill(os.getpid(), SIG)
        return None

sys.meta_path.insert(0, Trip())
from sstopt._entry import main
sys.exit(main(["config", "keys"]))
"""


@pytest.mark.parametrize("target", ["sstopt.cli", "argparse"])     # the CLI, one of its imports
@pytest.mark.parametrize("sig,expected", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_while_the_command_line_imports_gives_one_line(target, sig, expected):
    proc = subprocess.run([sys.executable, "-c", CHILD, str(int(sig)), target],
                          capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONUNBUFFERED": "1"})
    assert proc.returncode == expected, proc.stderr[-3000:]
    assert proc.stderr == "sstopt: interrupted\n"          # no traceback, one line
    assert proc.stdout == ""                                 # the command never ran


def test_the_entry_runs_the_command_line_and_restores_the_handlers(capsys):
    from sstopt._entry import main

    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    assert main(["--version"]) == 0
    assert "0.1.0" in capsys.readouterr().out
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before


def test_the_console_script_and_python_m_use_the_entry():
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts["sstopt"] == "sstopt._entry:main"
    main_py = (ROOT / "src" / "sstopt" / "__main__.py").read_text()
    assert "from ._entry import main" in main_py


EXITING = r"""
import atexit, gc, sys
sys.argv = ["sstopt", "--version"]
from sstopt._entry import main
atexit.register(lambda: print("FROZEN", gc.get_freeze_count() > 0))
sys.exit(main())
"""


def test_the_program_freezes_the_collector_before_it_exits_a_caller_keeps_it():
    """Without argv (the program) the shutdown skips the cycle search; with argv nothing changes."""
    from sstopt._entry import main

    before = gc.get_freeze_count()
    assert main(["--version"]) == 0
    assert gc.get_freeze_count() == before
    proc = subprocess.run([sys.executable, "-c", EXITING], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "0.1.0" in proc.stdout                   # the output is complete
    assert proc.stdout.strip().endswith("FROZEN True")


THREADS = r"""
import os, sys
sys.argv = ["sstopt", "--version"]
from sstopt._entry import THREAD_DEFAULTS, main
main()
print(" ".join(f"{k}={os.environ.get(k)}" for k in sorted(THREAD_DEFAULTS)))
"""


@pytest.mark.parametrize("user", [None, "2"])
def test_the_program_runs_single_threaded_blas_unless_the_user_says_otherwise(user):
    """THREAD_DEFAULTS fill what the environment leaves unset; a set value is kept."""
    from sstopt._entry import THREAD_DEFAULTS

    assert set(THREAD_DEFAULTS) == {"OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                                    "MKL_NUM_THREADS"}
    env = {k: v for k, v in os.environ.items() if k not in THREAD_DEFAULTS}
    if user is not None:
        env["OMP_NUM_THREADS"] = user
    proc = subprocess.run([sys.executable, "-c", THREADS], capture_output=True, text=True,
                          timeout=120, env=env)
    assert proc.returncode == 0, proc.stderr[-2000:]
    omp = user or "1"
    assert proc.stdout.splitlines()[-1] == (f"MKL_NUM_THREADS=1 OMP_NUM_THREADS={omp} "
                                            f"OPENBLAS_NUM_THREADS=1")


def test_a_caller_in_python_keeps_its_environment(monkeypatch, capsys):
    from sstopt._entry import main

    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    assert main(["--version"]) == 0
    assert "OPENBLAS_NUM_THREADS" not in os.environ
