"""A scripted person over HTTP (tests and demos): find a running session's server, read its
state, post answers. Only the standard library; the same requests the page makes."""

from __future__ import annotations

import json
import os
import time
import urllib.error
import urllib.request
from typing import Any

__all__ = ["server_url", "get_state", "post", "wait_for"]


def server_url(session_dir: str, pid: int | None = None, timeout: float = 120.0) -> str:
    """The page URL from ``server.json`` (written by a server with process id ``pid``)."""
    path = os.path.join(session_dir, "server.json")
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            with open(path, encoding="utf-8") as f:
                info = json.load(f)
            if pid is None or info["pid"] == pid:
                return info["url"]
        except (OSError, ValueError, KeyError):
            pass
        time.sleep(0.1)
    raise TimeoutError(f"no server.json from pid {pid} in {session_dir}")


def _api(url: str, path: str) -> str:
    base, token = url.split("/?token=")
    return f"{base}{path}?token={token}"


def get_state(url: str) -> dict[str, Any]:
    with urllib.request.urlopen(_api(url, "/api/state"), timeout=10) as r:
        return json.load(r)


def post(url: str, path: str, body: Any) -> tuple[int, dict[str, Any]]:
    """POST JSON (or raw bytes) to ``path``; returns (status, JSON reply), 4xx included."""
    data = body if isinstance(body, bytes) else json.dumps(body).encode()
    req = urllib.request.Request(_api(url, path), data=data, method="POST",
                                 headers={"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(req, timeout=10) as r:
            return r.status, json.load(r)
    except urllib.error.HTTPError as err:
        return err.code, json.load(err)


def wait_for(url: str, pred, timeout: float = 300.0, proc=None) -> dict[str, Any]:
    """Poll the state until ``pred(state)``; fails early if ``proc`` (a Popen) exited."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if proc is not None and proc.poll() is not None:
            raise RuntimeError(f"the server exited with {proc.returncode}")
        state = get_state(url)
        if pred(state):
            return state
        time.sleep(0.1)
    raise TimeoutError("the state never matched")
