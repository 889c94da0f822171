"""The interactive server's safety and the session log, without training (fast)."""

from __future__ import annotations

import http.client
import json
import socket
import threading

import numpy as np
import pytest

from pbmorl.interactive.scripted import get_state, post
from pbmorl.interactive.server import SessionState, start_server
from pbmorl.interactive.session import Session, SessionMismatchError

ARGS = {"task": "MMSD-v1", "budget": 100, "seed": 0, "config": {}}
LEFT, RIGHT = [0.25, 0.5, 0.125], [0.5, 0.25, 0.375]


@pytest.fixture
def served(tmp_path):
    session = Session(tmp_path / "s", ARGS)
    state = SessionState(session, {"n_queries": 4})
    server, url = start_server(state)
    yield session, state, server, url
    state.stop()
    server.shutdown()
    server.server_close()


def ask(state, index=0):
    state.ask({"index": index, "left": {"F": LEFT, "video": None, "policy": None, "note": ""},
               "right": {"F": RIGHT, "video": None, "policy": None, "note": ""}})


def raw(server, request: bytes) -> tuple[int, bytes]:
    with socket.create_connection(server.server_address, timeout=5) as s:
        s.sendall(request)
        data = b""
        while chunk := s.recv(65536):
            data += chunk
            if b"\r\n\r\n" in data:
                head, _, body = data.partition(b"\r\n\r\n")
                length = [int(h.split(b":")[1]) for h in head.split(b"\r\n")
                          if h.lower().startswith(b"content-length")]
                if length and len(body) >= length[0]:
                    break
    return int(data.split(b" ")[1]), data.partition(b"\r\n\r\n")[2]


def test_binds_localhost_only(served, tmp_path):
    session, state, server, url = served
    assert server.server_address[0] == "127.0.0.1" and url.startswith("http://127.0.0.1:")
    for host in ("0.0.0.0", "", "::", "192.168.1.2", "localhost"):
        with pytest.raises(ValueError, match="127.0.0.1 only"):
            start_server(state, host=host)


def test_every_request_needs_the_token_and_a_local_host(served):
    session, state, server, url = served
    port = server.server_address[1]
    token = url.split("token=")[1]
    for path in ("/", "/api/state", "/files/queries/q000/left.gif", "/nope"):
        for query in ("", "?token=wrong", f"?token={token}x", f"?token={token}&token=x"):
            status, body = raw(server, f"GET {path}{query} HTTP/1.1\r\nHost: 127.0.0.1:{port}"
                                       "\r\nConnection: close\r\n\r\n".encode())
            assert status == 403 and b"token" in body
        status, _ = raw(server, b"POST /api/answer HTTP/1.1\r\nHost: 127.0.0.1:%d\r\n"
                                b"Content-Length: 2\r\nConnection: close\r\n\r\n{}" % port)
        assert status == 403
    status, body = raw(server, f"GET /api/state?token={token} HTTP/1.1\r\nHost: evil.example"
                               "\r\nConnection: close\r\n\r\n".encode())
    assert status == 403 and b"Host" in body
    status, body = raw(server, f"GET /api/state HTTP/1.1\r\nHost: localhost:{port}\r\n"
                               f"X-Session-Token: {token}\r\nConnection: close\r\n\r\n".encode())
    assert status == 200 and json.loads(body)["phase"] == "starting"
    status, body = raw(server, f"GET /?token={token} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n"
                               "Connection: close\r\n\r\n".encode())
    assert status == 200 and b"left-better" in body and b"http://" not in body.replace(
        b"http://www.w3.org/2000/svg", b"")  # no external assets


def test_malformed_answers_get_400(served):
    session, state, server, url = served
    ask(state)
    for body in (b"not json", b"\xff\xfe", b"[1, 2]", b'{"query": 0}',
                 b'{"query": 0, "answer": "left", "extra": 1}', b'{"query": "0", "answer": "left"}',
                 b'{"query": true, "answer": "left"}', b'{"query": -1, "answer": "left"}',
                 b'{"query": 0, "answer": "LEFT"}', b'{"query": 0, "answer": 1}'):
        status, reply = post(url, "/api/answer", body)
        assert status == 400 and reply["error"], body
    port, token = server.server_address[1], url.split("token=")[1]
    status, _ = raw(server, f"POST /api/answer?token={token} HTTP/1.1\r\nHost: 127.0.0.1:{port}"
                            "\r\nConnection: close\r\n\r\n".encode())
    assert status == 400  # no Content-Length
    status, _ = post(url, "/api/answer", b"x" * 5000)
    assert status == 413
    conn = http.client.HTTPConnection(*server.server_address, timeout=5)
    conn.request("PUT", f"/api/answer?token={token}", body=b"{}")
    assert conn.getresponse().status == 405
    assert session.answers == []


def test_an_answer_is_recorded_once(served):
    session, state, server, url = served
    status, reply = post(url, "/api/answer", {"query": 0, "answer": "left"})
    assert status == 409 and reply["current"] is None  # no question yet
    ask(state)
    status, reply = post(url, "/api/answer", {"query": 1, "answer": "left"})
    assert status == 409 and reply["current"] == 0  # not the current question
    results = []
    threads = [threading.Thread(target=lambda: results.append(
        post(url, "/api/answer", {"query": 0, "answer": "right"}))) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sorted(s for s, _ in results) == [200] + [409] * 7  # double submission: once
    assert all(r["duplicate"] and r["recorded"] == "right" for s, r in results if s == 409)
    status, reply = post(url, "/api/answer", {"query": 0, "answer": "left"})  # a replay
    assert status == 409 and reply["duplicate"] is False and reply["recorded"] == "right"
    assert state.wait_answer(0) == -1
    lines = open(session.path("answers.jsonl")).read().splitlines()
    assert [json.loads(x) for x in lines] == [{"index": 0, "pair": [LEFT, RIGHT], "answer": -1}]
    assert get_state(url)["queries_used"] == 1
    status, _ = post(url, "/api/stop", b"")
    assert status == 200 and state.wait_answer(1) is None and state.stopped


def test_files_only_from_the_session_media(served):
    session, state, server, url = served
    session.save_npz("queries/q000/left.npz", {"a": np.arange(3)})
    base, token = url.split("/?token=")
    conn = http.client.HTTPConnection(*server.server_address, timeout=5)
    conn.request("GET", f"/files/queries/q000/left.npz?token={token}")
    r = conn.getresponse()
    assert r.status == 200 and "attachment" in r.getheader("Content-Disposition")
    r.read()
    for rel in ("run.json", "answers.jsonl", "server.json", "queries/../run.json",
                "queries/%2e%2e/run.json", "final/../../etc/passwd", "queries/q000/nope.npz"):
        conn.request("GET", f"/files/{rel}?token={token}")
        r = conn.getresponse()
        assert r.status == 404, rel
        r.read()


def test_session_log_resume_and_mismatch(tmp_path):
    s = Session(tmp_path, ARGS)
    s.append_answer(0, (np.array(LEFT), np.array(RIGHT)), 1)
    with pytest.raises(SessionMismatchError):
        s.append_answer(2, (np.array(LEFT), np.array(RIGHT)), 1)
    with open(s.path("answers.jsonl"), "a") as f:
        f.write('{"index": 1, "pai')  # a torn write
    s2 = Session(tmp_path, {"task": None, "budget": None, "seed": None, "config": None})
    assert s2.resumed and s2.args["task"] == "MMSD-v1" and len(s2.answers) == 1
    assert s2.logged(0, (LEFT, RIGHT)) == 1 and s2.logged(1, (LEFT, RIGHT)) is None
    with pytest.raises(SessionMismatchError, match="diverged"):
        s2.logged(0, (RIGHT, LEFT))
    with pytest.raises(SessionMismatchError, match="task"):
        Session(tmp_path, {**ARGS, "task": "MO-Swimmer-v2"})
    with pytest.raises(SessionMismatchError, match="needs"):
        Session(tmp_path / "new", {**ARGS, "task": None})
