"""One process per session (issue #19): the session folder's lock, with real server processes
(tiny runs, as in test_interactive_run.py) and in-process checks of the lock itself."""

from __future__ import annotations

import errno
import json
import os
import signal
import socket
import subprocess
import sys
import time

import pytest

from pbmorl.interactive.scripted import get_state, post, server_url, wait_for

TINY_MOPPO = {"num_envs": 2, "num_steps": 32, "num_minibatches": 4, "update_epochs": 2,
              "torch_threads": 1}
CONFIG = {"moppo": TINY_MOPPO, "n_queries": 4, "iterations_per_round": 1}
TASK, BUDGET = "MMSD-v1", 21 * 64 * 5
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ENV = {**os.environ, "OMP_NUM_THREADS": "1"}
HOST = socket.gethostname()


def _cmd(session):
    return [sys.executable, "-m", "pbmorl.interactive", "--task", TASK, "--budget", str(BUDGET),
            "--seed", "2", "--config", json.dumps(CONFIG), "--session", str(session), "--quiet",
            "--exit-when-done"]


def _default_sigint() -> None:
    """A background job of a non-interactive shell (as CI may run the tests) inherits SIGINT
    ignored, and Python then keeps it ignored: give the server the terminal's Ctrl-C."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _launch(session):
    return subprocess.Popen(_cmd(session), cwd=ROOT, env=ENV, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, preexec_fn=_default_sigint)


def _files(root):
    """Every file of the session directory with its bytes and modification time."""
    out = {}
    for d, _, names in os.walk(root):
        for n in names:
            p = os.path.join(d, n)
            with open(p, "rb") as f:
                out[os.path.relpath(p, root)] = (f.read(), os.stat(p).st_mtime_ns)
    return out


def _dead_pid():
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def _stop(proc):
    if proc.poll() is None:
        proc.kill()
        proc.wait()


def test_a_second_server_on_one_session_refuses_and_writes_nothing(tmp_path):
    first = _launch(tmp_path)
    try:
        url = server_url(str(tmp_path), first.pid)
        wait_for(url, lambda s: s["phase"] == "question", proc=first)
        assert post(url, "/api/answer", {"query": 0, "answer": "left"})[0] == 200
        wait_for(url, lambda s: s["phase"] == "question" and s["question"]["index"] == 1,
                 proc=first)
        before = _files(tmp_path)
        assert len(before["answers.jsonl"][0].splitlines()) == 1
        t0 = time.monotonic()
        second = subprocess.Popen(_cmd(tmp_path), cwd=ROOT, env=ENV, stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE, text=True)
        try:
            out, err = second.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            second.kill()
            out, err = second.communicate()
            pytest.fail(f"a second server on the session started and kept running: {out}{err}")
        assert second.returncode == 3, (out, err)
        assert time.monotonic() - t0 < 20  # it refuses before the slow imports
        assert out == ""  # no "open http://..." line: it never served
        assert err.startswith(f"error: session {tmp_path} is in use by another "
                              f"pbmorl.interactive process: pid {first.pid} on host {HOST}")
        assert url in err and "Close session" in err and f"kill {first.pid}" in err
        assert "rerun this command to resume" in err and "another --session" in err
        assert _files(tmp_path) == before  # the answers log (and all else) untouched
        assert get_state(url)["question"]["index"] == 1  # the first one still serves
        lock = json.loads(before["lock"][0])
        assert lock["pid"] == first.pid and lock["host"] == HOST
        first.send_signal(signal.SIGTERM)  # a clean stop releases the lock
        out, _ = first.communicate(timeout=180)
        assert first.returncode == 0 and "rerun the same command to resume" in out, out
        assert not os.path.exists(tmp_path / "lock")
    finally:
        _stop(first)


def test_a_killed_servers_stale_lock_is_broken_with_a_note(tmp_path):
    first = _launch(tmp_path)
    try:
        server_url(str(tmp_path), first.pid)
        assert json.load(open(tmp_path / "lock"))["pid"] == first.pid
    finally:
        _stop(first)  # kill -9: no cleanup, the lock file stays (the OS dropped the flock)
    assert json.load(open(tmp_path / "lock"))["pid"] == first.pid
    second = _launch(tmp_path)
    try:
        url = server_url(str(tmp_path), second.pid)
        wait_for(url, lambda s: s["phase"] == "question", proc=second)
        assert json.load(open(tmp_path / "lock"))["pid"] == second.pid
        second.send_signal(signal.SIGINT)  # Ctrl-C releases the lock
        out, _ = second.communicate(timeout=180)
    finally:
        _stop(second)
    assert second.returncode == 0, out
    notes = [line for line in out.splitlines() if "stale lock" in line]
    assert len(notes) == 1, out
    assert notes[0].startswith(f"note: broke a stale lock on session {tmp_path}: pid "
                               f"{first.pid} on host {HOST} (since "), notes
    assert notes[0].endswith(" is gone (it did not exit cleanly)"), notes
    assert "resuming session" in out and "rerun the same command to resume" in out
    assert not os.path.exists(tmp_path / "lock")


# --- the lock itself, in process ---------------------------------------------------------------
def test_lock_records_its_owner_refuses_others_and_is_removed_on_release(tmp_path):
    from pbmorl.interactive.lock import SessionBusyError, SessionLock

    lock = SessionLock(tmp_path)
    assert lock.acquire() is None and lock.held
    owner = json.load(open(tmp_path / "lock"))
    assert owner["pid"] == os.getpid() and owner["host"] == HOST
    with pytest.raises(SessionBusyError, match=f"pid {os.getpid()} on host {HOST}"):
        SessionLock(tmp_path).acquire()  # another open file: flock refuses it too
    lock.release()
    lock.release()
    assert not os.path.exists(tmp_path / "lock")
    with SessionLock(tmp_path) as again:
        assert again.held
    assert not os.path.exists(tmp_path / "lock")


def test_lock_of_a_live_process_refuses_and_dies_with_it(tmp_path):
    from pbmorl.interactive.lock import SessionBusyError, SessionLock

    code = ("import sys, time; from pbmorl.interactive.lock import SessionLock; "
            f"SessionLock({str(tmp_path)!r}).acquire(); print('held', flush=True); "
            "time.sleep(120)")
    holder = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT, env=ENV,
                              stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline() == "held\n"
        with pytest.raises(SessionBusyError, match=f"pid {holder.pid} on host {HOST}") as info:
            SessionLock(tmp_path).acquire()
        assert f"kill {holder.pid}" in str(info.value)
    finally:
        _stop(holder)  # SIGKILL: the OS releases the flock
    lock = SessionLock(tmp_path)
    note = lock.acquire()
    assert note.startswith(f"note: broke a stale lock on session {tmp_path}: pid {holder.pid} "
                           f"on host {HOST}") and "is gone" in note and "\n" not in note
    lock.release()


def test_a_stale_lock_file_is_broken(tmp_path):
    from pbmorl.interactive.lock import SessionLock

    dead = _dead_pid()
    (tmp_path / "lock").write_text(json.dumps({"pid": dead, "host": HOST}))
    lock = SessionLock(tmp_path)
    assert lock.acquire() == (f"note: broke a stale lock on session {tmp_path}: pid {dead} on "
                              f"host {HOST} is gone (it did not exit cleanly)")
    assert json.load(open(tmp_path / "lock"))["pid"] == os.getpid()
    lock.release()


def test_without_flock_the_pid_decides(tmp_path, monkeypatch):
    import fcntl

    from pbmorl.interactive.lock import SessionBusyError, SessionLock

    def no_flock(fd, op):
        raise OSError(errno.ENOLCK, "No locks available")
    monkeypatch.setattr(fcntl, "flock", no_flock)
    path = tmp_path / "lock"
    path.write_text(json.dumps({"pid": os.getppid(), "host": HOST}))  # a live process here
    with pytest.raises(SessionBusyError, match=f"pid {os.getppid()} on host {HOST}.*no flock"):
        SessionLock(tmp_path).acquire()
    path.write_text(json.dumps({"pid": 1234, "host": "elsewhere"}))  # cannot be checked
    with pytest.raises(SessionBusyError, match="kill 1234 on host elsewhere"):
        SessionLock(tmp_path).acquire()
    dead = _dead_pid()
    path.write_text(json.dumps({"pid": dead, "host": HOST}))
    lock = SessionLock(tmp_path)
    assert "is gone" in lock.acquire()
    lock.release()
    assert not path.exists()
