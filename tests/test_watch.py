"""``python -m reproduce.watch``: a stored EP policy's episode, rendered headless to a GIF, with
its objective vector beside the record's, and precise errors."""

from __future__ import annotations

import ctypes.util
import dataclasses
import json
import os
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest

import envs
from baselines.ra import RA
from pbmorl.core.interface import Budget, RunResult
from pbmorl.core.metrics import epsilon
from reproduce.grid.runner import execute
from reproduce.grid.store import RecordStore, RunSpec, write_policies
from reproduce.runs import watch
from reproduce.runs.video import mp4_backend

TINY = {"num_envs": 2, "num_steps": 32, "num_minibatches": 4, "update_epochs": 1,
        "torch_threads": 1}
TASK = "MO-Swimmer-v2"
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture(scope="module")
def pbmorl_record(tmp_path_factory) -> tuple[str, RunResult]:
    """A tiny PBMORL run for f1 on MO-Swimmer-v2, stored with its policies."""
    spec = RunSpec("PBMORL", TASK, "f1", 0, "tiny", 3 * 64,
                   {"moppo": TINY, "iterations_per_round": 1, "n_queries": 2,
                    "seeding_share": 0.02})
    result = execute(spec)
    store = RecordStore(tmp_path_factory.mktemp("runs"))
    store.save(spec, result)
    return store.path(spec), result


@pytest.fixture(scope="module")
def mmsd_record(tmp_path_factory) -> tuple[str, RunResult]:
    """A tiny RA run on MMSD-v1 (no rendering), stored with its policies."""
    spec = RunSpec("RA", "MMSD-v1", "none", 0, "tiny", 64, {"moppo": TINY})
    result = RA().run("MMSD-v1", spec.run_budget, 0, config={"moppo": TINY}, progress=False)
    result.extra.update({"run_spec": spec.to_dict(), "run_spec_hash": spec.spec_hash})
    store = RecordStore(tmp_path_factory.mktemp("runs"))
    store.save(spec, result)
    return store.path(spec), result


def _cli(args: list[str], **env: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "reproduce.watch", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=300,
                          env={**os.environ, "OMP_NUM_THREADS": "1", **env})


def _vector(line_start: str, out: str) -> list[float]:
    line = next(ln for ln in out.splitlines() if ln.startswith(line_start))
    return json.loads(re.search(r"\[[^\]]*\]\s*(;.*)?$", line).group(0).split(";")[0])


def test_watch_writes_a_gif_headless_and_prints_the_objectives(pbmorl_record, tmp_path):
    path, result = pbmorl_record
    gif = tmp_path / "ep.gif"
    proc = _cli([path, "--out", str(gif), "--frames", "12", "--width", "96", "--height", "72",
                 "--reevaluate"], MUJOCO_GL="egl")
    if proc.returncode == 2 and "no offscreen OpenGL" in proc.stderr:
        pytest.skip(f"no offscreen GL here even with MUJOCO_GL=egl: {proc.stderr.strip()}")
    assert proc.returncode == 0, proc.stderr
    # the default member sets ε* for the record's preference (f1)
    spec = envs.task_spec(TASK)
    eps = epsilon(result.ep_objectives, 0, spec.golden[0], spec.eps_scale)
    i = int(np.argmin(eps))
    assert f"EP member {i} (sets ε* for f1" in proc.stdout
    assert _vector("stored objectives", proc.stdout) == result.ep_objectives[i].tolist()
    episode = _vector("episode objectives", proc.stdout)
    # one evaluation episode from the protocol's seed on the single env: the stored vector
    np.testing.assert_allclose(episode, result.ep_objectives[i], rtol=1e-6, atol=1e-6)
    assert "equal to the stored vector" in proc.stdout  # --reevaluate: exactly
    data = gif.read_bytes()
    assert data[:6] in (b"GIF87a", b"GIF89a") and len(data) > 1000
    from PIL import Image
    with Image.open(gif) as im:
        assert im.size == (96, 72) and im.n_frames >= 10
    assert f"video: {gif}" in proc.stdout
    assert not [p for p in os.listdir(tmp_path) if p != "ep.gif"]  # no temp left


def test_watch_picks_and_bounds_the_member(pbmorl_record, tmp_path, capsys):
    path, result = pbmorl_record
    n = len(result.ep_objectives)
    assert watch.main([path, "--policy", str(n), "--out", str(tmp_path / "x.gif")]) == 2
    err = capsys.readouterr().err
    assert f"--policy {n} is out of range: the EP has {n} member(s), 0..{n - 1}" in err
    assert watch.main([path, "--policy", "-1"]) == 2
    assert "out of range" in capsys.readouterr().err
    a_posteriori = RunResult("RA", TASK, 0, Budget(1), {}, result.ep_objectives,
                             result.ep_weights, extra={"run_spec": {"preference": "none"}})
    with pytest.raises(watch.WatchError, match=r"a-posteriori .* --policy I \(0\.\.\d+\) or "
                                               r"--preference f1\.\.f2"):
        watch.choose_member(a_posteriori, list(range(n)), None, None)
    i, why = watch.choose_member(a_posteriori, list(range(n)), None, "f2")
    assert i == int(np.argmax(result.ep_objectives[:, 1])) and "ε* for f2" in why
    with pytest.raises(watch.WatchError, match="has no stored policy"):
        watch.choose_member(a_posteriori, [], 0, None)
    # the policy a run chose (the Go2's DMs, Scalarized PPO), a one-member EP, no golden value
    chosen = dataclasses.replace(a_posteriori, extra={
        "run_spec": {"preference": "none"},
        "chosen": {"objectives": result.ep_objectives[n - 1].tolist()}})
    assert watch.choose_member(chosen, list(range(n)), None, None)[0] == n - 1
    one = dataclasses.replace(a_posteriori, ep_objectives=result.ep_objectives[:1],
                              ep_weights=result.ep_weights[:1])
    assert watch.choose_member(one, [0], None, None) == (0, "the EP's only member")
    go2 = dataclasses.replace(a_posteriori, task_id="Go2-v0")
    with pytest.raises(watch.WatchError, match=r"Go2-v0 has no golden value .* --policy I"):
        watch.choose_member(go2, list(range(n)), None, None)


def test_watch_without_a_policies_file_says_how_to_get_one(pbmorl_record, tmp_path, capsys):
    path, _ = pbmorl_record
    alone = tmp_path / "record.json"
    shutil.copy(path, alone)
    assert watch.main([str(alone)]) == 2
    err = capsys.readouterr().err
    assert f"no policies file {tmp_path / 'record.policies.npz'}" in err
    assert "rerun the record's grid locally" in err


def test_watch_says_which_algorithms_keep_no_policies(pbmorl_record, tmp_path, capsys):
    path, _ = pbmorl_record
    with open(path) as fh:
        record = json.load(fh)
    moia = tmp_path / "moia.json"
    moia.write_text(json.dumps({**record, "algorithm": "MOIA"}))
    assert watch.main([str(moia)]) == 2
    assert "MOIA keeps no policies to watch: its output is open-loop action schedules" in (
        capsys.readouterr().err)


def test_watch_refuses_policies_of_another_record(pbmorl_record, tmp_path, capsys):
    path, result = pbmorl_record
    copy = tmp_path / "record.json"
    shutil.copy(path, copy)
    write_policies(tmp_path / "record.policies.npz", result, "0" * 64)
    assert watch.main([str(copy)]) == 2
    assert "was written with another record" in capsys.readouterr().err
    with open(path) as fh:  # the right checksum, but member 0's policy missing
        checksum = json.load(fh)["checksum"]
    partial = dataclasses.replace(result, policies=[None] + result.policies[1:])
    write_policies(tmp_path / "record.policies.npz", partial, checksum)
    assert watch.main([str(copy), "--policy", "0"]) == 2
    assert "EP member 0 has no stored policy" in capsys.readouterr().err


def test_watch_names_the_video_formats(pbmorl_record, tmp_path, capsys):
    path, _ = pbmorl_record
    assert watch.main([path, "--out", str(tmp_path / "x.avi")]) == 2
    assert "must be a .gif or an .mp4 file" in capsys.readouterr().err
    if mp4_backend() is not None:
        pytest.skip("an MP4 encoder is installed here")
    assert watch.main([path, "--out", str(tmp_path / "x.mp4")]) == 2
    err = capsys.readouterr().err
    assert "no MP4 encoder" in err and "imageio-ffmpeg" in err and "--out FILE.gif" in err
    assert not os.listdir(tmp_path)


def test_watch_on_mmsd_prints_the_objectives_without_a_video(mmsd_record, capsys):
    path, result = mmsd_record
    assert watch.main([path, "--policy", "0"]) == 0
    out = capsys.readouterr().out
    assert "no video: MMSD-v1 is not a physical simulation" in out
    np.testing.assert_allclose(_vector("episode objectives", out), result.ep_objectives[0],
                               rtol=0, atol=1e-9)
    assert _vector("stored objectives", out) == result.ep_objectives[0].tolist()


@pytest.mark.skipif(ctypes.util.find_library("OSMesa") is not None,
                    reason="OSMesa is installed: MUJOCO_GL=osmesa would render")
def test_watch_without_offscreen_gl_names_the_package(pbmorl_record, tmp_path):
    path, _ = pbmorl_record
    proc = _cli([path, "--policy", "0", "--out", str(tmp_path / "x.gif"), "--steps", "5"],
                MUJOCO_GL="osmesa")
    assert proc.returncode == 2
    assert "watch: error: no offscreen OpenGL for MuJoCo" in proc.stderr
    assert "libegl1" in proc.stderr and "MUJOCO_GL=egl" in proc.stderr
    assert not os.listdir(tmp_path)
