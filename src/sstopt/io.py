"""Small file helpers shared by every reader and writer in the package.

Files are written atomically: the bytes go to a temporary file in the same
directory, which is then renamed over the target with :func:`os.replace`.  A
reader therefore sees either the old file or the complete new one, never a
partial write, and an interrupted run leaves no truncated output behind.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import shutil
import sys
import tempfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["atomic_write_bytes", "atomic_write_text", "captured_stderr", "json_safe",
           "not_a_file_reason",
           "output_path_problem", "read_input_text", "staged_directory"]


def not_a_file_reason(path: str | Path) -> str | None:
    """Why ``path`` cannot be read as an input file, in words, or None if it is a regular file."""
    p = Path(path)
    if p.is_file():
        return None
    if p.is_dir():
        return "is a directory"
    if p.exists():
        return "is not a regular file (a device, a pipe or a socket)"
    return "no such file"


def output_path_problem(path: str | os.PathLike[str], kind: str = "directory") -> str | None:
    """Why nothing can be written at ``path``, in words, or None when it can (nothing is left).

    The one check of every command that writes (``--out DIR``, ``--out FILE``,
    ``--db FILE``), before any work.  ``kind`` is ``"directory"`` (created if
    absent, with its parents) or ``"file"`` (written through a temporary file in
    its directory, which must exist).  Writability is probed by creating and
    removing a temporary entry in the nearest existing directory: a permission
    check alone misses read-only and virtual file systems such as ``/proc`` and
    ``/sys``, where even root cannot create files.

    Returns
    -------
    str or None
        A phrase that follows the path in a message (``f"--out {path!r} {problem}"``),
        e.g. ``"exists and is not a directory"``, ``"cannot be written: nothing can be
        created in '/proc' (No such file or directory); allowed: a writable directory"``.
    """
    text = os.fspath(path)
    if not text.strip():
        return f"is empty; allowed: the path of a {kind}"
    if "\0" in text:
        return f"contains a NUL character; allowed: the path of a {kind}"
    too_long = _name_too_long(text)
    if too_long:
        return too_long
    try:
        return _path_problem(Path(text), kind)
    except OSError as exc:                 # e.g. a component that cannot be looked up
        return f"cannot be used: {exc.strerror or exc}; allowed: the path of a {kind}"


#: Longest file name (bytes) of a path component, and of a whole path (POSIX defaults;
#: Linux's ext4, xfs, btrfs and tmpfs all have these).
NAME_MAX, PATH_MAX = 255, 4096
#: What the atomic writers add to the last name for their temporary entry
#: (``.NAME.XXXXXXXX.tmp``, ``.NAME.partial-XXXXXXXX``), bytes.
TEMP_NAME_EXTRA = 24


def _name_too_long(text: str) -> str | None:
    """Why ``text`` is too long a path for this system (see :data:`NAME_MAX`), or None."""
    try:
        raw = os.fsencode(text)
    except UnicodeError:
        return "cannot be encoded as a file name; allowed: the path of a file or directory"
    if len(os.fsencode(os.path.abspath(text))) >= PATH_MAX:
        return f"is longer than {PATH_MAX - 1} bytes; allowed: a shorter path"
    parts = [q for q in raw.split(b"/") if q]
    for i, part in enumerate(parts):
        limit = NAME_MAX - (TEMP_NAME_EXTRA if i == len(parts) - 1 else 0)
        if len(part) > limit:
            return (f"has a name of {len(part)} bytes; allowed: at most {limit} bytes per "
                    f"name")
    return None


def _path_problem(p: Path, kind: str) -> str | None:
    """:func:`output_path_problem` of a path whose text is usable."""
    if kind == "file":
        if p.is_dir():
            return "is a directory; give a file name"
        if p.exists() and not p.is_file():
            return "exists and is not a regular file"
        target = p.absolute().parent
        if not target.is_dir():
            return f"is in a directory that does not exist ({str(p.parent)!r})"
    else:
        if p.exists() and not p.is_dir():
            return "exists and is not a directory"
        target = p if p.is_dir() else None
        if target is None:
            for parent in p.absolute().parents:
                if parent.exists():
                    if not parent.is_dir():
                        return f"cannot be created: {str(parent)!r} is not a directory"
                    target = parent
                    break
        if target is None:  # pragma: no cover - "/" always exists
            return "has no existing ancestor directory"
    try:
        probe = tempfile.mkdtemp(prefix=".sstopt-probe-", dir=target)
    except OSError as exc:
        return (f"cannot be written: nothing can be created in {str(target)!r} "
                f"({exc.strerror or exc}); allowed: a writable directory")
    with contextlib.suppress(OSError):
        Path(probe).rmdir()
    return None


def read_input_text(path: str | Path, what: str, error: type[Exception]) -> str:
    """The UTF-8 text of the input file ``path``, or ``error`` with one line naming it.

    Parameters
    ----------
    path : str or Path
        The file named by the user.
    what : str
        What the file is, for the message (e.g. ``"sweep file"``).
    error : exception class
        Raised as ``error(message, key=str(path))`` (a :class:`~sstopt.config.loader.ConfigError`
        or one of its subclasses) when the file is missing, not a regular file or unreadable.
    """
    reason = not_a_file_reason(path)
    if reason is not None:
        raise error(f"{what} {str(path)!r}: {reason}", key=str(path))
    try:
        return Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"{what} {str(path)!r}: cannot read it ({exc})", key=str(path)) from None


def json_safe(obj: Any) -> Any:
    """``obj`` with numpy scalars and arrays made plain, and NaN/inf replaced by ``None``.

    Mappings become dicts with string keys, tuples and arrays become lists;
    the result passes ``json.dumps(..., allow_nan=False)``.
    """
    if isinstance(obj, Mapping):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, (np.integer, np.floating)):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes, *, durable: bool = True
                       ) -> Path:
    """Write ``data`` to ``path`` atomically and return the path.

    The parent directory must exist.  The temporary file lives in the same
    directory (so the final rename never crosses a file system) and is
    removed if anything fails before the rename.  ``durable`` (default) also
    flushes the data to the disk before the rename (``fsync``), so that a crash
    of the machine leaves the old file or the new one; ``False`` for files a
    cache can lose (a reader still never sees a partial file while the machine runs).
    """
    target = Path(path)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            if durable:
                os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return target


def atomic_write_text(path: str | os.PathLike[str], text: str, encoding: str = "utf-8", *,
                      durable: bool = True) -> Path:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_write_bytes`)."""
    return atomic_write_bytes(path, text.encode(encoding), durable=durable)


@contextlib.contextmanager
def staged_directory(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Build a directory's files in a hidden sibling; publish them only on success.

    Yields the staging directory (``.NAME.partial-XXXX`` next to ``path``).  On
    a normal exit its files move into ``path``: a ``path`` that did not exist
    is created by one rename; into an existing one each file is moved with
    :func:`os.replace`, so a reader sees the earlier complete file or the new
    one.  On any exception (including an interrupt) the staging directory is
    removed and ``path`` is left exactly as it was: an interrupted run leaves
    no empty or half-filled output folder.
    """
    target = Path(path)
    parent = target.absolute().parent
    parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=f".{target.name or 'out'}.partial-", dir=parent))
    try:
        yield stage
        if not target.exists():
            os.chmod(stage, 0o755)
            os.replace(stage, target)
            return
        for item in sorted(stage.iterdir()):
            dest = target / item.name
            if item.is_dir() and dest.is_dir():
                shutil.rmtree(dest)
            os.replace(item, dest)
        stage.rmdir()
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise


@contextlib.contextmanager
def captured_stderr(sink: list[str]) -> Iterator[None]:
    """Capture what native code writes on file descriptor 2 meanwhile into ``sink``.

    The numerical libraries (CVODES, through CasADi) print their diagnostics themselves,
    on the descriptor or through CasADi's binding on ``sys.stderr``: a user would see
    lines such as "Internal t = ... t + h = t on the next step" interleaved with the
    command's own output.  The descriptor is pointed at a temporary file and
    ``sys.stderr`` at a buffer for the duration, and what was written is appended to
    ``sink`` (one string, when anything was), for the caller to report in its own words.
    Restored on every exit (an interrupt included).
    """
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError, AttributeError):      # no descriptor 2: nothing to capture
        yield
        return
    python = io.StringIO()    # CasADi's Python binding writes its messages to sys.stderr
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            with contextlib.redirect_stderr(python):
                yield
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            text = python.getvalue() + tmp.read().decode("utf-8", errors="replace")
            if text.strip():
                sink.append(text)
