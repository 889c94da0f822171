"""Offscreen snapshots of a Go2 policy (Fig. 2B): frames of one deterministic test run.

MuJoCo renders offscreen through EGL (``MUJOCO_GL=egl``, Debian ``libegl1``, which the setup
installs) or OSMesa (``MUJOCO_GL=osmesa``, ``libosmesa6``); ``MUJOCO_GL`` must be set before
MuJoCo is first imported, which the figure modules do. Where no renderer works,
:func:`policy_frames` returns no frames and a message saying what to install.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from envs.go2 import Go2Env
from pbmorl.interactive.render import snapshot_actor

__all__ = ["policy_frames", "NO_RENDERER"]

NO_RENDERER = ("no offscreen renderer: install libegl1 (and set MUJOCO_GL=egl) or libosmesa6 "
               "(MUJOCO_GL=osmesa) before MuJoCo is imported")


def policy_frames(policy: dict[str, Any], times_s: Sequence[float], seed: int = 0,
                  width: int = 320, height: int = 240, task_id: str = "Go2-v0",
                  obs_clip: float = 10.0, norm_eps: float = 1e-8
                  ) -> tuple[list[np.ndarray], str]:
    """Run ``policy`` (a decoded snapshot, :func:`pbmorl.core.snapshots.decode_policy`) for one
    episode from the seeded reset and render the frame at each of ``times_s`` (s).

    Returns:
        (frames (height, width, 3) uint8, one per time reached before a fall; note): the note
        is "" or why frames are missing (no renderer, the robot fell at t s).
    """
    env = Go2Env(task_id, render_mode="rgb_array", width=width, height=height)
    obs, _ = env.reset(seed=seed)
    try:
        env.render()
    except Exception as err:  # no GL platform: a message, not a failure
        env.close()
        return [], f"{NO_RENDERER} ({type(err).__name__}: {str(err)[:120]})"
    steps = sorted({int(round(t / env.dt)) for t in times_s})
    frames, note = [], ""
    actor = snapshot_actor(policy, obs_clip, norm_eps)
    try:
        for t in range(max(steps) + 1):
            if t in steps:
                frames.append(env.render())
            obs, _, terminated, _, _ = env.step(actor(obs))
            if terminated:
                note = f"fell at t = {(t + 1) * env.dt:.2f} s"
                break
    finally:
        env.close()
    return frames, note
