"""Offscreen rollout videos of a policy snapshot, as animated GIFs (Pillow; no video encoder).

A snapshot (``MOPPO.snapshot`` or an opened ``.npz`` of one) is run deterministically (the Gaussian
mean, observations normalised by the snapshot's own statistics, as in the evaluation protocol)
for one episode of the task's single gymnasium env, seeded by ``seed``; every ``every``-th frame
is rendered offscreen by MuJoCo and the frames are written as a looping GIF at real-time speed.
MuJoCo needs an offscreen GL backend: ``MUJOCO_GL`` defaults to ``egl`` here (``osmesa`` also
works where installed). Rendering never fails a run: without a renderer, or for MMSD (not a
physical simulation), :func:`render_rollout` returns no video and a one-line note the page shows
instead.
"""

from __future__ import annotations

import json
import os
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np

from pbmorl.core.atomic import atomic_write

os.environ.setdefault("MUJOCO_GL", "egl")

__all__ = ["render_rollout", "policy_action", "snapshot_actor"]


def snapshot_actor(snapshot: Any, obs_clip: float, norm_eps: float
                   ) -> Callable[[np.ndarray], np.ndarray]:
    """The deterministic policy of a snapshot as a function of one raw observation (obs_dim,)
    to its action (act_dim,): the actor's mean under the snapshot's own network, its hidden
    nonlinearity the metadata's ``activation`` (tanh where absent: PGMORL's network, as
    ``MOPPO.restore`` reads it) over every ``policy/a_w<i>`` layer it holds. The arrays are read
    once (an opened ``.npz`` decompresses on every access), not at every step."""
    from pbmorl.core.moppo.policy import ACTIVATIONS

    act = ACTIVATIONS[json.loads(str(snapshot["meta"])).get("activation", "tanh")]
    n = 1
    while f"policy/a_w{n + 1}" in snapshot:
        n += 1
    layers = [(np.asarray(snapshot[f"policy/a_w{i}"]), np.asarray(snapshot[f"policy/a_b{i}"])[0])
              for i in range(1, n + 1)]
    mean, std = np.asarray(snapshot["obs_rms/mean"]), np.sqrt(snapshot["obs_rms/var"] + norm_eps)

    def actor(obs: np.ndarray) -> np.ndarray:
        x = np.clip((obs - mean) / std, -obs_clip, obs_clip)
        for w, b in layers[:-1]:
            x = act(x @ w + b)
        return x @ layers[-1][0] + layers[-1][1]

    return actor


def policy_action(snapshot: Any, obs: np.ndarray, obs_clip: float, norm_eps: float
                  ) -> np.ndarray:
    """The deterministic action (act_dim,) of a snapshot's policy for one raw observation
    (obs_dim,), :func:`snapshot_actor` for one step (rollouts build the actor once)."""
    return snapshot_actor(snapshot, obs_clip, norm_eps)(obs)


def render_rollout(task_id: str, snapshot: Any, path: str | os.PathLike, obs_clip: float = 10.0,
                   norm_eps: float = 1e-8, seed: int = 0, width: int = 240, height: int = 180,
                   max_frames: int = 80) -> dict[str, Any]:
    """Render one episode of ``snapshot`` on ``task_id`` to the GIF ``path``.

    Returns:
        {"video": the file's name or None, "note": why there is no video (or ""), "returns":
        the episode's objective vector (list) or None}. An existing ``path`` is reused (videos
        are deterministic, so a resumed session shows the same one).
    """
    import envs  # noqa: F401  (registers the tasks)
    from envs.registry import task_spec

    spec = task_spec(task_id)
    meta = json.loads(str(snapshot["meta"]))
    if meta.get("condition_dim", 0):
        return {"video": None, "note": "no video: conditioned policies are not rendered",
                "returns": None}
    if not spec.mujoco_physics:
        return {"video": None, "note": f"no video: {task_id} is not a physical simulation",
                "returns": None}
    path = os.fspath(path)
    if os.path.exists(path):
        return {"video": os.path.basename(path), "note": "", "returns": None}
    try:
        import gymnasium as gym
        from PIL import Image

        with warnings.catch_warnings():  # the registered spec lists no render modes
            warnings.simplefilter("ignore", UserWarning)
            env = gym.make(task_id, render_mode="rgb_array", width=width, height=height)
        try:
            obs, _ = env.reset(seed=seed)
            actor = snapshot_actor(snapshot, obs_clip, norm_eps)
            every = max(1, int(np.ceil(spec.horizon / max_frames)))
            frames, total, t = [], np.zeros(spec.n_obj), 0
            done = False
            while not done:
                if t % every == 0:
                    frames.append(Image.fromarray(np.asarray(env.render())))
                action = actor(np.asarray(obs))
                obs, reward, terminated, truncated, _ = env.step(action)
                total += reward
                t += 1
                done = terminated or truncated
        finally:
            env.close()
        duration = int(round(1000 * every * (spec.dt or 0.04)))
        atomic_write(path, lambda fh: frames[0].save(fh, format="GIF", save_all=True,
                                                     append_images=frames[1:],
                                                     duration=duration, loop=0), binary=True)
        return {"video": os.path.basename(path), "note": "", "returns": total.tolist()}
    except Exception as err:  # no renderer (GL) or anything else: a placeholder, not a failure
        return {"video": None, "note": f"no renderer: {type(err).__name__}: {err}"[:300],
                "returns": None}
