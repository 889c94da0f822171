"""The local web server: the page, a JSON state, the answer endpoint and the session's files.

Choices (issue #8):

- stdlib ``ThreadingHTTPServer`` bound to 127.0.0.1 only (:func:`start_server` refuses any other
  host); requests whose ``Host`` header is not 127.0.0.1/localhost at the bound port get 403 (no
  DNS rebinding).
- Every request needs the session token (``secrets.token_urlsafe``, kept in the session) as
  ``?token=`` or an ``X-Session-Token`` header; 403 otherwise.
- ``GET /`` the page; ``GET /api/state`` the state (JSON); ``POST /api/answer`` with
  ``{"query": n, "answer": "left" | "right" | "indifferent"}``: 200 when it answers the current
  question (logged durably before the reply), 400 for a malformed body, 409 for any other
  question. A repeated submission for an answered question is never recorded again: it gets 409
  with ``duplicate: true`` and the recorded answer. ``POST /api/stop`` ends the session (the run
  stops cleanly; restarting resumes). ``GET /files/queries/...`` and ``/files/final/...`` serve
  videos and policy files of the session directory (nothing else).
"""

from __future__ import annotations

import json
import os
import secrets
import sys
import threading
import urllib.parse
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

from pbmorl.interactive.page import PAGE
from pbmorl.interactive.session import ANSWER_VALUE, VALUE_ANSWER, Session

__all__ = ["SessionState", "start_server", "LOCALHOST", "MAX_BODY"]

LOCALHOST = "127.0.0.1"
MAX_BODY = 4096
_TYPES = {".gif": "image/gif", ".png": "image/png", ".json": "application/json",
          ".npz": "application/octet-stream"}


class SessionState:
    """What the page shows, shared by the run's thread and the server's threads (one lock).

    The run's thread publishes progress and questions; :meth:`submit` (a server thread) records
    an answer in the session log, once, and wakes the run's thread waiting in :meth:`wait_answer`.
    """

    def __init__(self, session: Session, info: dict[str, Any]) -> None:
        self.session = session
        self.cond = threading.Condition()
        self.stopped = False
        self.data: dict[str, Any] = {"phase": "starting", "info": info, "question": None,
                                     "catching_up": 0, "queries_used": 0, "env_steps": 0,
                                     "ep": [], "top": [], "final": None, "message": ""}

    def update(self, **fields: Any) -> None:
        with self.cond:
            self.data.update(fields)
            self.cond.notify_all()

    def snapshot(self) -> dict[str, Any]:
        with self.cond:
            return json.loads(json.dumps(self.data))

    def ask(self, question: dict[str, Any]) -> None:
        with self.cond:
            self.data.update(phase="question", question=question, message="")
            self.cond.notify_all()

    def wait_answer(self, index: int) -> int | None:
        """Block until question ``index`` is answered (its value) or the session stops (None)."""
        with self.cond:
            while not self.stopped and len(self.session.answers) <= index:
                self.cond.wait(0.5)
            if len(self.session.answers) > index:
                return int(self.session.answers[index]["answer"])
            return None

    def stop(self) -> None:
        with self.cond:
            self.stopped = True
            if self.data["phase"] == "finished":
                self.data.update(message="session closed; the run is over (its results stay in "
                                         f"{self.session.root})")
            else:
                self.data.update(phase="stopped",
                                 message="session closed; run the same command again to resume")
            self.cond.notify_all()

    def submit(self, body: Any) -> tuple[int, dict[str, Any]]:
        """Validate and record an answer; returns (HTTP status, JSON reply)."""
        if not isinstance(body, dict) or set(body) != {"query", "answer"}:
            return 400, {"error": 'expected {"query": <int>, "answer": "left"|"right"|'
                                  '"indifferent"}'}
        index, answer = body["query"], body["answer"]
        if isinstance(index, bool) or not isinstance(index, int) or index < 0:
            return 400, {"error": f"query must be a non-negative integer, got {index!r}"}
        if answer not in ANSWER_VALUE:
            return 400, {"error": f"answer must be left, right or indifferent, got {answer!r}"}
        with self.cond:
            answers = self.session.answers
            if index < len(answers):
                recorded = VALUE_ANSWER[int(answers[index]["answer"])]
                return 409, {"error": f"query {index} was already answered ({recorded}); it is "
                                      "recorded once", "duplicate": answer == recorded,
                             "recorded": recorded}
            q = self.data["question"]
            if self.stopped or self.data["phase"] != "question" or q is None or \
                    q["index"] != index:
                current = q["index"] if q is not None and self.data["phase"] == "question" \
                    else None
                return 409, {"error": f"query {index} is not the current question",
                             "current": current}
            self.session.append_answer(index, (q["left"]["F"], q["right"]["F"]),
                                       ANSWER_VALUE[answer])
            self.data.update(phase="training", queries_used=index + 1,
                             message=f"answer {index + 1} recorded: {answer}; training")
            self.cond.notify_all()
            return 200, {"recorded": answer, "query": index}


class _Handler(BaseHTTPRequestHandler):
    server: _Server
    protocol_version = "HTTP/1.1"

    def log_message(self, format: str, *args: Any) -> None:  # quiet; errors go in replies
        pass

    def _reply(self, status: int, body: bytes, ctype: str, extra: dict | None = None) -> None:
        self.send_response(status)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.send_header("X-Content-Type-Options", "nosniff")
        self.send_header("Referrer-Policy", "no-referrer")
        for k, v in (extra or {}).items():
            self.send_header(k, v)
        self.end_headers()
        if self.command != "HEAD":
            self.wfile.write(body)

    def _json(self, status: int, obj: Any) -> None:
        self._reply(status, json.dumps(obj).encode(), "application/json")

    def _guard(self) -> urllib.parse.SplitResult | None:
        """The parsed URL when the request passes the Host and token checks, else None."""
        url = urllib.parse.urlsplit(self.path)
        port = self.server.server_address[1]
        if self.headers.get("Host") not in (f"{LOCALHOST}:{port}", f"localhost:{port}"):
            self._json(403, {"error": "bad Host header: this server answers 127.0.0.1 only"})
            return None
        tokens = urllib.parse.parse_qs(url.query).get("token", [])
        token = tokens[0] if len(tokens) == 1 else self.headers.get("X-Session-Token", "")
        if not secrets.compare_digest(token.encode(), self.server.token.encode()):
            self._json(403, {"error": "missing or wrong session token"})
            return None
        return url

    def do_GET(self) -> None:
        url = self._guard()
        if url is None:
            return
        state = self.server.state
        if url.path == "/":
            self._reply(200, PAGE.encode(), "text/html; charset=utf-8",
                        {"Content-Security-Policy": "default-src 'self'; img-src 'self'; "
                         "style-src 'unsafe-inline'; script-src 'unsafe-inline'"})
        elif url.path == "/api/state":
            self._json(200, state.snapshot())
        elif url.path.startswith("/files/"):
            self._file(urllib.parse.unquote(url.path[len("/files/"):]))
        else:
            self._json(404, {"error": f"no such page: {url.path}"})

    do_HEAD = do_GET

    def _file(self, rel: str) -> None:
        root = self.server.state.session.root
        parts = rel.split("/")
        if parts[0] not in ("queries", "final") or any(p in ("", ".", "..") for p in parts):
            self._json(404, {"error": "no such file"})
            return
        path = os.path.realpath(os.path.join(root, *parts))
        ext = os.path.splitext(path)[1]
        if not path.startswith(os.path.realpath(root) + os.sep) or ext not in _TYPES or \
                not os.path.isfile(path):
            self._json(404, {"error": "no such file"})
            return
        with open(path, "rb") as f:
            data = f.read()
        extra = {"Content-Disposition": f'attachment; filename="{os.path.basename(path)}"'} \
            if ext == ".npz" else None
        self._reply(200, data, _TYPES[ext], extra)

    def do_POST(self) -> None:
        url = self._guard()
        if url is None:
            return
        length = self.headers.get("Content-Length")
        if length is None or not length.isdigit() or int(length) > MAX_BODY:
            self._json(400 if length is None or not length.isdigit() else 413,
                       {"error": f"need a Content-Length of at most {MAX_BODY} bytes"})
            self.close_connection = True
            return
        raw = self.rfile.read(int(length))
        if url.path == "/api/answer":
            try:
                body = json.loads(raw.decode("utf-8"))
            except (UnicodeDecodeError, json.JSONDecodeError) as err:
                self._json(400, {"error": f"body is not JSON: {err}"})
                return
            status, reply = self.server.state.submit(body)
            self._json(status, reply)
        elif url.path == "/api/stop":
            self.server.state.stop()
            self._json(200, {"stopped": True})
        else:
            self._json(404, {"error": f"no such endpoint: {url.path}"})

    def _not_allowed(self) -> None:
        self._json(405, {"error": f"method {self.command} not allowed"})

    do_PUT = do_DELETE = do_PATCH = _not_allowed


class _Server(ThreadingHTTPServer):
    daemon_threads = True
    state: SessionState
    token: str

    def handle_error(self, request: Any, client_address: Any) -> None:
        """A client that went away (a closed tab, a reload mid-reply) is no error."""
        if isinstance(sys.exc_info()[1], ConnectionError):
            return
        super().handle_error(request, client_address)


def start_server(state: SessionState, host: str = LOCALHOST, port: int = 0,
                 token: str | None = None) -> tuple[_Server, str]:
    """Serve ``state`` in a daemon thread; returns (server, the page's URL with its token).

    Raises:
        ValueError: ``host`` is not 127.0.0.1.
    """
    if host != LOCALHOST:
        raise ValueError(f"the interactive server binds {LOCALHOST} only, not {host!r}")
    server = _Server((LOCALHOST, port), _Handler)
    server.state, server.token = state, token or secrets.token_urlsafe(24)
    threading.Thread(target=server.serve_forever, name="pbmorl-web", daemon=True).start()
    url = f"http://{LOCALHOST}:{server.server_address[1]}/?token={server.token}"
    return server, url

