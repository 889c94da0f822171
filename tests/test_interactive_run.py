"""PBMORL's optional query context, the web decision maker and resume by replay (tiny runs)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from pbmorl.algorithm import PBMORL
from pbmorl.core.decision import (
    ConsoleDM,
    QueryContext,
    SimulatedDM,
    fuzzy_preference,
    wants_context,
)
from pbmorl.core.interface import Budget, RunResult
from pbmorl.interactive.scripted import post, server_url, wait_for

TINY_MOPPO = {"num_envs": 2, "num_steps": 32, "num_minibatches": 4, "update_epochs": 2,
              "torch_threads": 1}
CONFIG = {"moppo": TINY_MOPPO, "n_queries": 4, "iterations_per_round": 1}
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def budget(task, iterations=5):
    return 6 * 64 * iterations if task == "MO-Swimmer-v2" else 21 * 64 * iterations


class ContextDM(SimulatedDM):
    wants_context = True

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.contexts: list[QueryContext] = []

    def receive_context(self, ctx):
        self.contexts.append(ctx)


def test_context_is_given_only_when_asked_for_and_changes_nothing():
    assert not wants_context(SimulatedDM(fuzzy_preference([0.5, 0.5])))
    assert not wants_context(ConsoleDM())
    task, util = "MO-Swimmer-v2", fuzzy_preference([0.6, 0.4])
    plain = PBMORL().run(task, Budget(budget(task)), 3, SimulatedDM(util), CONFIG,
                         progress=False)
    dm = ContextDM(util)
    ctx_run = PBMORL().run(task, Budget(budget(task)), 3, dm, CONFIG, progress=False)
    assert ctx_run.queries == plain.queries
    np.testing.assert_array_equal(ctx_run.ep_objectives, plain.ep_objectives)
    assert len(dm.contexts) == 5 and dm.contexts[-1].pair is None
    for i, (ctx, q) in enumerate(zip(dm.contexts, plain.queries, strict=False)):
        assert ctx.query_index == i and ctx.n_queries == 4 and ctx.env_steps == q["env_steps"]
        assert [list(F) for F in ctx.pair] == q["pair"]
        for F in ctx.pair:
            meta = json.loads(str(ctx.snapshot(F)["meta"]))
            assert meta["format"] == "pbmorl-policy-v1" and meta["task_id"] == task
        assert (ctx.ep_mean is None) == (i == 0)
    # a shown policy's snapshot is the policy: loaded into a fresh trainer it evaluates to F
    from pbmorl.core.moppo import MOPPO, MOPPOConfig

    F = dm.contexts[2].pair[1]
    fresh = MOPPO(task, np.array([[0.5, 0.5]]), MOPPOConfig(**TINY_MOPPO), seed=3)
    fresh.restore(0, dm.contexts[2].snapshot(F))
    np.testing.assert_allclose(fresh.evaluate()[0][0], F, rtol=1e-9)
    final = dm.contexts[-1]
    np.testing.assert_array_equal(final.ep, plain.ep_objectives)
    assert all(final.snapshot(F) is not None for F in final.ep)
    assert final.ep_mean.shape == (len(final.ep),)


def _launch(session, task, extra=()):
    cmd = [sys.executable, "-m", "pbmorl.interactive", "--task", task, "--budget",
           str(budget(task)), "--seed", "2", "--config", json.dumps(CONFIG),
           "--session", str(session), "--quiet", "--exit-when-done", *extra]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)


def _answer(url, person, index, proc):
    state = wait_for(url, lambda s: s["phase"] == "question" and s["question"]["index"] == index,
                     proc=proc)
    q = state["question"]
    value = int(person.compare(np.array(q["left"]["F"]), np.array(q["right"]["F"])))
    name = {1: "left", -1: "right", 0: "indifferent"}[value]
    assert post(url, "/api/answer", {"query": index, "answer": name})[0] == 200
    return q


def test_killed_server_resumes_at_the_same_question(tmp_path):
    task, util = "MMSD-v1", fuzzy_preference([0.5, 0.3, 0.2])
    person = SimulatedDM(util)  # the scripted person: answers by the hidden utility
    proc = _launch(tmp_path, task)
    try:
        url = server_url(str(tmp_path), proc.pid)
        for i in range(2):
            _answer(url, person, i, proc)
        shown = wait_for(url, lambda s: s["phase"] == "question" and s["question"]["index"] == 2,
                         proc=proc)["question"]
    finally:
        proc.kill()
        proc.wait()
    proc = _launch(tmp_path, task)
    try:
        url = server_url(str(tmp_path), proc.pid)
        state = wait_for(url, lambda s: s["phase"] == "question", proc=proc)
        assert state["question"] == shown and state["catching_up"] == 2
        assert url.split("token=")[1] == open(tmp_path / "token").read()  # the session's token
        assert oct(os.stat(tmp_path / "token").st_mode & 0o777) == "0o600"
        status, reply = post(url, "/api/answer", {"query": 1, "answer": "left"})
        assert status == 409 and "already answered" in reply["error"]  # replay after restart
        for i in (2, 3):
            _answer(url, person, i, proc)
        out, _ = proc.communicate(timeout=300)
        assert proc.returncode == 0, out
    finally:
        if proc.poll() is None:
            proc.kill()
    result = RunResult.load(tmp_path / "result.json")
    direct = PBMORL().run(task, Budget(budget(task)), 2, SimulatedDM(util), CONFIG,
                          progress=False)
    assert result.queries == direct.queries
    np.testing.assert_array_equal(result.ep_objectives, direct.ep_objectives)
    final = json.load(open(tmp_path / "final" / "final.json"))
    assert 1 <= len(final) <= 3 and all(os.path.exists(tmp_path / p["policy"]) for p in final)
    assert final[0]["note"].startswith("no video")  # MMSD is not rendered
    again = _launch(tmp_path, task)  # a finished session is served again without training
    out, _ = again.communicate(timeout=120)
    assert again.returncode == 0 and "done: result" in out
    assert RunResult.load(tmp_path / "result.json").to_json() == result.to_json()


def test_console_fallback_logs_and_resumes(tmp_path):
    task = "MMSD-v1"
    base = [sys.executable, "-m", "pbmorl.interactive", "--task", task, "--budget",
            str(budget(task)), "--seed", "1", "--config", json.dumps(CONFIG), "--session",
            str(tmp_path), "--quiet", "--console"]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    first = subprocess.run(base, cwd=ROOT, env=env, input="1\n2\n", text=True,
                           capture_output=True, timeout=300)
    assert first.returncode == 0 and "rerun to resume" in first.stderr
    assert "Query 2" in first.stdout and "Query 4" not in first.stdout
    assert len(open(tmp_path / "answers.jsonl").read().splitlines()) == 2
    second = subprocess.run(base[:3] + base[11:], cwd=ROOT, env=env, input="=\n1\n",
                            text=True, capture_output=True, timeout=300)
    assert second.returncode == 0, second.stdout + second.stderr
    assert "resuming" in second.stdout and "Query 3" in second.stdout
    assert "Query 1\n" not in second.stdout  # logged queries are not asked again
    result = RunResult.load(tmp_path / "result.json")
    assert [q["answer"] for q in result.queries] == [1, -1, 0, 1]


def test_closing_the_session_stops_the_run_cleanly(tmp_path):
    proc = _launch(tmp_path, "MMSD-v1")
    try:
        url = server_url(str(tmp_path), proc.pid)
        wait_for(url, lambda s: s["phase"] == "question", proc=proc)
        assert post(url, "/api/stop", b"") == (200, {"stopped": True})
        out, _ = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0 and "rerun the same command to resume" in out
    assert not os.path.exists(tmp_path / "result.json")
    assert os.path.exists(tmp_path / "queries" / "q000" / "left.npz")


def test_rollout_video_or_a_clear_placeholder(tmp_path, monkeypatch):
    import gymnasium

    from pbmorl.core.moppo import MOPPO
    from pbmorl.interactive.render import render_rollout

    snap = MOPPO("MO-Swimmer-v2", np.array([[0.5, 0.5]]), seed=0).snapshot(0)
    out = render_rollout("MO-Swimmer-v2", snap, tmp_path / "a.gif", width=48, height=36,
                         max_frames=5)
    if out["video"] is None:
        pytest.skip(f"no offscreen renderer here: {out['note']}")
    data = open(tmp_path / "a.gif", "rb").read()
    assert data[:6] == b"GIF89a" and out["note"] == "" and len(out["returns"]) == 2

    def no_gl(*args, **kwargs):
        raise RuntimeError("no OpenGL platform")
    monkeypatch.setattr(gymnasium, "make", no_gl)
    out = render_rollout("MO-Swimmer-v2", snap, tmp_path / "b.gif")
    assert out["video"] is None and out["note"].startswith("no renderer: RuntimeError")
    mmsd = MOPPO("MMSD-v1", np.array([[0.4, 0.3, 0.3]]), seed=0).snapshot(0)
    assert render_rollout("MMSD-v1", mmsd, tmp_path / "c.gif")["note"].startswith("no video")
