"""The session directory: everything a person's run needs to resume, in plain files.

Layout of ``DIR``::

    run.json           the run's arguments (task, budget, seed, PBMORL config, video settings)
    answers.jsonl      append-only answer log, one JSON line per answered query
    queries/qNNN/      per shown query: left.npz / right.npz (MOPPO snapshot format, loadable
                       with ``MOPPO.load_slot``), left.gif / right.gif, query.json
    final/             the preferred policies (pNN.npz, pNN.gif) and final.json listing them
    result.json        the RunResult when the run has ended
    token              the session token (mode 0600), made with ``secrets.token_urlsafe``
    server.json        the running server's URL (with the token; mode 0600)
    lock               while a process uses the session: its pid and host (see
                       :mod:`pbmorl.interactive.lock`; one process per session)

The token belongs to the session, not to one server start, so a page left open in the browser
keeps working when the server is restarted (at the same port when it is free).

Resuming is deterministic replay: PBMORL is deterministic for a fixed seed and answers, so a
restarted session trains again from the start and answers the logged queries from the log
(checking each logged pair against the one asked), until the first unanswered question, which is
shown again. Replay costs the training time up to that question. Every file is written
atomically (a temporary file then ``os.replace``); a log line is one ``write`` followed by
``fsync``, and a torn last line (a crash mid-write) is dropped on load.
"""

from __future__ import annotations

import json
import os
import secrets
import threading
from typing import Any

import numpy as np

from pbmorl.core.atomic import atomic_write, atomic_write_text

__all__ = ["Session", "SessionMismatchError", "atomic_write_text", "SESSION_FORMAT"]

SESSION_FORMAT = "pbmorl-interactive-v1"
ANSWERS = ("left", "right", "indifferent")  # as the page names them; left is F1
ANSWER_VALUE = {"left": 1, "right": -1, "indifferent": 0}
VALUE_ANSWER = {v: k for k, v in ANSWER_VALUE.items()}


class SessionMismatchError(ValueError):
    """The session directory belongs to another run, or its log disagrees with the replay."""


class Session:
    """A session directory (see the module docstring).

    Args:
        root: the directory (created if missing).
        args: the run's arguments; stored on first use, and on resume each one given must equal
            the stored one (``None`` values are ignored and filled from the store).
    """

    def __init__(self, root: str | os.PathLike, args: dict[str, Any]) -> None:
        self.root = os.path.abspath(os.fspath(root))
        os.makedirs(self.root, exist_ok=True)
        self._lock = threading.Lock()
        run = os.path.join(self.root, "run.json")
        if os.path.exists(run):
            with open(run, encoding="utf-8") as f:
                stored = json.load(f)
            if stored.get("format") != SESSION_FORMAT:
                raise SessionMismatchError(f"{run}: not a {SESSION_FORMAT} session")
            for key, value in args.items():
                if value is not None and stored.get(key) != value:
                    raise SessionMismatchError(
                        f"session {self.root} was started with {key}={stored.get(key)!r}, not "
                        f"{value!r}; omit the option to resume it, or use another --session")
            self.args = stored
            self.resumed = True
        else:
            missing = [k for k, v in args.items() if v is None]
            if missing:
                raise SessionMismatchError(f"a new session needs {', '.join(missing)}")
            self.args = {"format": SESSION_FORMAT, **args}
            atomic_write_text(run, json.dumps(self.args, indent=1))
            self.resumed = False
        self.answers = self._load_answers()

    def token(self) -> str:
        """The session token (created, mode 0600, on first use)."""
        path = self.path("token")
        if not os.path.exists(path):
            atomic_write_text(path, secrets.token_urlsafe(24), mode=0o600)
        with open(path, encoding="utf-8") as f:
            return f.read().strip()

    def path(self, *parts: str) -> str:
        return os.path.join(self.root, *parts)

    # --- answer log -------------------------------------------------------------------------
    def _load_answers(self) -> list[dict[str, Any]]:
        log = self.path("answers.jsonl")
        if not os.path.exists(log):
            return []
        with open(log, encoding="utf-8") as f:
            text = f.read()
        lines = text.split("\n")
        complete, torn = lines[:-1], lines[-1]
        out = []
        for i, line in enumerate(complete):
            entry = json.loads(line)
            if entry.get("index") != i or entry.get("answer") not in VALUE_ANSWER:
                raise SessionMismatchError(f"{log}: line {i + 1} is not answer {i}")
            out.append(entry)
        if torn:  # a crash mid-write: drop the partial line
            atomic_write_text(log, "".join(line + "\n" for line in complete))
        return out

    def append_answer(self, index: int, pair: tuple[np.ndarray, np.ndarray], answer: int
                      ) -> dict[str, Any]:
        """Append answer ``index`` (it must be the next one) durably; returns the entry."""
        with self._lock:
            if index != len(self.answers):
                raise SessionMismatchError(f"answer {index} is not the next ({len(self.answers)})")
            entry = {"index": index, "pair": [np.asarray(F, dtype=float).tolist() for F in pair],
                     "answer": int(answer)}
            data = (json.dumps(entry) + "\n").encode()
            fd = os.open(self.path("answers.jsonl"), os.O_WRONLY | os.O_APPEND | os.O_CREAT,
                         0o644)
            try:
                os.write(fd, data)
                os.fsync(fd)
            finally:
                os.close(fd)
            self.answers.append(entry)
            return entry

    def logged(self, index: int, pair: tuple[np.ndarray, np.ndarray]) -> int | None:
        """The logged answer of query ``index`` (None if not logged); raises when the logged
        pair is not ``pair`` (the replay diverged: another code version or config)."""
        if index >= len(self.answers):
            return None
        entry = self.answers[index]
        if not np.array_equal(np.array(entry["pair"], dtype=float),
                              np.array([np.asarray(F, dtype=float) for F in pair])):
            raise SessionMismatchError(
                f"replay diverged at query {index}: the log has {entry['pair']}, the run asks "
                f"{[np.asarray(F).tolist() for F in pair]}")
        return int(entry["answer"])

    # --- files ------------------------------------------------------------------------------
    def save_npz(self, rel: str, arrays: dict[str, Any]) -> str:
        path = self.path(rel)
        os.makedirs(os.path.dirname(path), exist_ok=True)
        if not os.path.exists(path):
            atomic_write(path, lambda fh: np.savez(fh, **arrays), binary=True)
        return path

    def write_json(self, rel: str, obj: Any, mode: int | None = None) -> None:
        path = self.path(rel)
        os.makedirs(os.path.dirname(path), exist_ok=True)
        atomic_write_text(path, json.dumps(obj, indent=1), mode)

    def read_json(self, rel: str) -> Any:
        with open(self.path(rel), encoding="utf-8") as f:
            return json.load(f)
