"""``python -m reproduce.watch`` reads every policy file the suite writes, titles its GIF and
prints no raw warnings (issue 35, item 4)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from pbmorl.algorithm import PBMORL
from pbmorl.core.decision import SimulatedDM, prefers_objective
from pbmorl.core.interface import Budget
from reproduce.grid.policy_files import policies_path, save_run
from reproduce.runs import watch

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TINY = {"moppo": {"num_envs": 2, "num_steps": 32, "num_minibatches": 4, "update_epochs": 2,
                  "torch_threads": 1}, "n_queries": 4, "iterations_per_round": 1}
HOPPER_CELL = os.path.join(ROOT, "results", "smoke", "policies", "table6",
                           "MO-Hopper-v2_f1_PBMORL.npz")
PPO_CELL = os.path.join(ROOT, "results", "go2-4m", "policies", "table1",
                        "Go2-v0_none_Scalarized-PPO-basic-reward-0.5-0.5-s0.npz")


def _cli(args: list[str], cwd: str = ROOT) -> subprocess.CompletedProcess:
    proc = subprocess.run([sys.executable, "-m", "reproduce.watch", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=300,
                          env={**os.environ, "OMP_NUM_THREADS": "1", "MUJOCO_GL": "egl"})
    if proc.returncode == 2 and "no offscreen OpenGL" in proc.stderr:
        pytest.skip(f"no offscreen GL here: {proc.stderr.strip()}")
    return proc


def _episode(out: str) -> list[float]:
    line = next(ln for ln in out.splitlines() if ln.startswith("episode objectives"))
    return json.loads(line[line.rindex("["):])


@pytest.fixture(scope="module")
def session(tmp_path_factory) -> str:
    """A finished browser session on MO-Swimmer-v2 (4 answers by a scripted person)."""
    from pbmorl.interactive.scripted import post, server_url, wait_for

    root = str(tmp_path_factory.mktemp("session") / "s")
    proc = subprocess.Popen(
        [sys.executable, "-m", "pbmorl.interactive", "--task", "MO-Swimmer-v2", "--budget",
         "1920", "--config", json.dumps(TINY), "--session", root, "--quiet", "--no-video",
         "--exit-when-done"], cwd=ROOT, env={**os.environ, "OMP_NUM_THREADS": "1"},
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        url = server_url(root, proc.pid)
        for i in range(4):
            wait_for(url, lambda s, i=i: s["phase"] == "question"
                     and s["question"]["index"] == i, proc=proc)
            assert post(url, "/api/answer", {"query": i, "answer": "left"})[0] == 200
        assert proc.wait(timeout=300) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
    return root


@pytest.mark.parametrize("rel", ["final/p00.npz", "queries/q001/right.npz"])
def test_a_browser_sessions_policy_files_are_watched(session, tmp_path, rel):
    gif = tmp_path / "s.gif"
    proc = _cli([os.path.join(session, rel), "--frames", "4", "--out", str(gif)])
    assert proc.returncode == 0, proc.stderr
    if rel.startswith("final"):
        shown = json.load(open(os.path.join(session, "final", "final.json")))[0]["F"]
    else:
        shown = json.load(open(os.path.join(session, "queries", "q001", "query.json")))[
            "right"]["F"]
    # one evaluation episode from the protocol's seed: the vector the page showed
    np.testing.assert_allclose(_episode(proc.stdout), shown, rtol=1e-6, atol=1e-6)
    assert gif.stat().st_size > 1000


def test_a_run_saved_from_python_is_watched_with_its_policies(tmp_path, capsys):
    run = PBMORL().run("MO-Swimmer-v2", Budget(1920), 0, SimulatedDM(prefers_objective(0)),
                       TINY, progress=False)
    plain = tmp_path / "plain.json"
    run.save(plain)
    assert watch.main([str(plain), "--policy", "0"]) == 2
    err = capsys.readouterr().err
    assert "save_run(run" in err and "RunResult.save keeps no policies" in err
    path = tmp_path / "run.json"
    assert save_run(run, path) == policies_path(path)
    proc = _cli([str(path), "--policy", "0", "--frames", "4", "--out", str(tmp_path / "r.gif")])
    assert proc.returncode == 0, proc.stderr
    np.testing.assert_allclose(_episode(proc.stdout), run.ep_objectives[0], rtol=1e-6,
                               atol=1e-6)
    # a policies file passed by itself: the record to pass instead
    assert watch.main([policies_path(path)]) == 2
    assert f"pass the record itself, python -m reproduce.watch {path}" in \
        capsys.readouterr().err


def test_an_unknown_npz_says_which_files_to_pass(tmp_path, capsys):
    other = tmp_path / "x.npz"
    np.savez(other, a=np.zeros(2))
    assert watch.main([str(other)]) == 2
    err = capsys.readouterr().err
    assert "none of the policy files watch reads" in err and "final/pNN.npz" in err


def test_the_gif_is_titled_with_task_policy_and_objectives_and_no_raw_warning(tmp_path):
    from PIL import Image

    gif = tmp_path / "h.gif"
    proc = _cli([HOPPER_CELL, "--frames", "3", "--out", str(gif)])
    assert proc.returncode == 0, proc.stderr
    assert "\x1b[" not in proc.stderr and "Warning" not in proc.stderr, proc.stderr
    speed, jump = _episode(proc.stdout)
    with Image.open(gif) as im:
        comment = im.info["comment"].decode()
        frame = np.asarray(im.convert("RGB"))
    assert comment.splitlines()[0] == "MO-Hopper-v2: table6 f1 PBMORL cell (seed 0)"
    assert f"speed {speed:.4g}, jump {jump:.4g}" in comment
    band = frame[:26]  # the title band: dark, with white text in it
    assert np.median(band) < 40 and (band > 200).all(axis=-1).sum() > 50


def test_a_scalarised_ppo_cell_policy_of_the_go2_is_watched(tmp_path):
    """Its policy trained on one scalar reward (m = 1): rebuilt with that reward's options."""
    proc = _cli([PPO_CELL, "--steps", "5", "--frames", "2", "--out", str(tmp_path / "p.gif")])
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert len(_episode(proc.stdout)) == 2  # evaluated on the task's two objectives
