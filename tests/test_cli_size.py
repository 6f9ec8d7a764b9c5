"""`sstopt size` as a process: Ctrl-C stops it within 2 s, exit 130, one line, no files."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "size_engine_heat.toml"


def test_ctrl_c_stops_size_with_130_and_one_line(tmp_path):
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1] / "src")}
    p = subprocess.Popen([sys.executable, "-m", "sstopt", "size", str(EXAMPLE), "--out",
                          str(out)], stderr=subprocess.PIPE, stdout=subprocess.PIPE,
                         text=True, env=env)
    # Wait until the work is under way: the first sizing iteration done, the next
    # trajectory solves running (inside IPOPT, which catches SIGINT itself).  The whole
    # sizing takes about a second, so the signal follows at once: it must come before the
    # report is written.
    lines = []
    for line in p.stderr:
        lines.append(line)
        if line.startswith("size: iteration 1"):
            break
    t0 = time.monotonic()
    p.send_signal(signal.SIGINT)
    rest = p.communicate(timeout=30)[1]
    elapsed = time.monotonic() - t0
    assert p.returncode == 130
    assert elapsed < 2.0
    # progress lines printed before the signal arrived come first; the interrupt
    # itself adds exactly one line, the last, and no traceback
    tail = (rest or "").strip().splitlines()
    assert tail[-1] == "sstopt: interrupted"
    assert all(line.startswith("size: ") for line in tail[:-1]), tail
    assert "Traceback" not in (rest or "")
    assert not out.exists()               # the report is written only after the work
