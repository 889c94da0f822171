"""One process per session directory: an exclusive lock on ``DIR/lock`` (issue #19).

Two servers on one session would both log answers (contradictory ones, and a log that no
longer resumes), so ``python -m pbmorl.interactive`` takes this lock before it writes anything
or binds a port, and a second command on the same ``--session`` refuses with the holder's pid,
host and what to do.

Design: ``fcntl.flock(LOCK_EX | LOCK_NB)`` on ``DIR/lock``, a file held open for the process's
lifetime. The kernel owns the lock, so it cannot go stale: it goes away with the process however
the process ends (``kill -9`` and crashes included), and two processes racing for it cannot both
win (unlike "check a pid, then write a file"). The file's content (JSON: pid, host, start time)
only names the holder in the refusal. A clean release (normal exit, Ctrl-C, SIGTERM: the command
turns SIGTERM into ``KeyboardInterrupt`` so its cleanup runs) deletes the file while still
holding the lock; whoever took the lock checks that the path still names the file it locked
(else it retries), so a release never lets two holders in. A file left behind is therefore a
stale lock of a process that died without cleanup: the next command takes it over with a
one-line note naming the old pid and host (and whether that pid is gone on this host).

Where the file system has no ``flock`` (``ENOLCK``/``EOPNOTSUPP``, e.g. some network mounts) it
falls back to the pid check: a lock naming a live pid on this host, or any pid on another host
(which cannot be checked from here), refuses; one naming a gone pid on this host is broken.
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import socket
import time
from typing import Any

__all__ = ["SessionLock", "SessionBusyError", "LOCK_NAME"]

LOCK_NAME = "lock"
_NO_FLOCK = {errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOTSUP, errno.EINVAL}


class SessionBusyError(RuntimeError):
    """Another live process holds the session's lock (the message says who and what to do)."""


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's live process
        return True
    return True


def _read(fd: int) -> dict[str, Any]:
    try:
        data = json.loads(os.pread(fd, 4096, 0).decode("utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def _who(owner: dict[str, Any]) -> str:
    if not owner.get("pid"):
        return "an unknown process (its lock file names none)"
    since = f" (since {owner['started']})" if owner.get("started") else ""
    return f"pid {owner['pid']} on host {owner.get('host', '?')}{since}"


class SessionLock:
    """The exclusive lock of the session directory ``root`` (see the module docstring).

    ``acquire`` returns a one-line note when it broke a stale lock (else None) and raises
    :class:`SessionBusyError` when another process holds it; ``release`` is idempotent. Also a
    context manager.
    """

    def __init__(self, root: str | os.PathLike) -> None:
        self.root = os.path.abspath(os.fspath(root))
        self.path = os.path.join(self.root, LOCK_NAME)
        self.fd: int | None = None
        self.host = socket.gethostname()

    @property
    def held(self) -> bool:
        return self.fd is not None

    def acquire(self) -> str | None:
        if self.fd is not None:
            return None
        for _ in range(100):  # retried only when a releasing holder deleted the file under us
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                flock = True
            except BlockingIOError:
                owner = self._owner(fd)
                os.close(fd)
                raise SessionBusyError(self._busy_message(owner)) from None
            except OSError as err:
                if err.errno not in _NO_FLOCK:
                    os.close(fd)
                    raise
                flock = False
            try:
                same = os.path.samestat(os.fstat(fd), os.stat(self.path))
            except FileNotFoundError:
                same = False
            if not same:
                os.close(fd)
                continue
            try:
                return self._take(fd, flock)
            except BaseException:
                os.close(fd)
                raise
        raise SessionBusyError(f"could not lock {self.path}: it keeps being replaced")

    def _owner(self, fd: int) -> dict[str, Any]:
        """The holder's record; it may be a moment from being written (the holder has the lock
        before its pid is in the file)."""
        end = time.monotonic() + 1.0
        owner = _read(fd)
        while not owner.get("pid") and time.monotonic() < end:
            time.sleep(0.05)
            owner = _read(fd)
        return owner

    def _take(self, fd: int, flock: bool) -> str | None:
        old = _read(fd)
        note = None
        if old.get("pid") and old.get("pid") != os.getpid():
            local = old.get("host") == self.host
            alive = local and _pid_alive(int(old["pid"]))
            if not flock and (alive or not local):
                raise SessionBusyError(self._busy_message(old) + " (this file system has no "
                                       "flock: the lock was judged by its pid)")
            state = ("is gone" if local and not alive else
                     "no longer holds it" if local else "did not release it")
            note = (f"note: broke a stale lock on session {self.root}: {_who(old)} {state} "
                    f"(it did not exit cleanly)")
        elif os.fstat(fd).st_size and not old:
            note = f"note: broke a stale lock on session {self.root} (unreadable lock file)"
        record = {"pid": os.getpid(), "host": self.host,
                  "started": time.strftime("%Y-%m-%d %H:%M:%S")}
        data = (json.dumps(record) + "\n").encode()
        os.ftruncate(fd, 0)
        os.pwrite(fd, data, 0)
        os.fsync(fd)
        self.fd = fd
        return note

    def _busy_message(self, owner: dict[str, Any]) -> str:
        pid = owner.get("pid")
        url = ""
        try:
            with open(os.path.join(self.root, "server.json"), encoding="utf-8") as f:
                server = json.load(f)
            if pid and server.get("pid") == pid and server.get("url"):
                url = f" ({server['url']})"
        except (OSError, ValueError, AttributeError):
            pass
        local = owner.get("host") in (None, self.host)
        kill = (f"kill {pid}" if pid and local else
                f"kill {pid} on host {owner['host']}" if pid else "stop that process")
        return (f"session {self.root} is in use by another pbmorl.interactive process: "
                f"{_who(owner)}. Answer on its page{url}, or stop it first (\"Close session\" "
                f"on its page, Ctrl-C in its terminal, or {kill}) and rerun this command to "
                f"resume; for a separate run use another --session. Nothing was written.")

    def release(self) -> None:
        """Delete the lock file (while still holding the lock), then unlock."""
        fd, self.fd = self.fd, None
        if fd is None:
            return
        try:
            try:
                if os.path.samestat(os.fstat(fd), os.stat(self.path)):
                    os.unlink(self.path)
            except FileNotFoundError:
                pass
        finally:
            os.close(fd)  # closing the last descriptor drops the flock

    def __enter__(self) -> SessionLock:
        self.acquire()
        return self

    def __exit__(self, *exc: Any) -> None:
        self.release()
