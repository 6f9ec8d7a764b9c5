"""The ``sstopt`` command and ``python -m sstopt``: the interrupt handling first, then the CLI.

The console script imports this module and calls :func:`main`, whose first
statement installs the handling of SIGINT and SIGTERM
(:func:`sstopt.interrupt.install`); only then are the command line
(:mod:`sstopt.cli`) and its imports loaded.  An interrupt that arrives while
they are still importing ends like any other: one line on stderr and exit
130 (143 for SIGTERM), no traceback.  Before it, only the interpreter's own
start-up (``site``), the package ``sstopt`` (lazy) and :mod:`sstopt.interrupt`
are imported.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from . import interrupt

if TYPE_CHECKING:
    from collections.abc import Sequence

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line (:func:`sstopt.cli.main`); returns the exit status.

    The signal handlers are installed before the command line is imported and
    restored on return, so that a caller in Python keeps its own handling.
    """
    restore = interrupt.install()
    try:
        from .cli import main as cli_main  # noqa: PLC0415  (after the handlers, on purpose)

        return cli_main(argv)
    except KeyboardInterrupt as exc:        # while the command line was importing
        return interrupt.stopped(exc)
    finally:
        restore()
