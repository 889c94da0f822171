"""One atomic file write for the whole suite: a temporary file in the target's folder, flushed and
fsynced, then renamed over the target; the temporary file is removed if anything fails, so a
reader sees the old file or the new one, never a torn one."""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import IO, Any

__all__ = ["atomic_write", "atomic_write_text"]


def atomic_write(path: str | os.PathLike, write: Callable[[IO[Any]], None], binary: bool = False,
                 tmp: str | None = None, mode: int | None = None) -> None:
    """Call ``write(fh)`` on a temporary file beside ``path`` (``tmp``, default
    ``.<name>.tmp-<pid>``), fsync it, give it permissions ``mode`` (e.g. ``0o600``; default the
    umask's) and rename it to ``path``; creates the folder."""
    path = os.fspath(path)
    folder, name = os.path.split(path)
    os.makedirs(folder or ".", exist_ok=True)
    tmp = tmp or os.path.join(folder, f".{name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "wb" if binary else "w") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        if mode is not None:
            os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_text(path: str | os.PathLike, text: str, mode: int | None = None) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically (:func:`atomic_write`)."""
    atomic_write(path, lambda fh: fh.write(text.encode("utf-8")), binary=True, mode=mode)
