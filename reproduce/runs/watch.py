"""Watch a stored EP policy: one deterministic episode, rendered offscreen to a GIF (or MP4).

    python -m reproduce.watch RECORD.json|POLICY.npz [--policy I | --preference fK]
                              [--out FILE.gif|.mp4] [--seed S] [--steps N] [--reevaluate]

Reads every policy file the suite writes (:mod:`reproduce.runs.watch_sources`): a run record (a
grid's, or one saved from Python with :func:`reproduce.grid.policy_files.save_run`), a table cell's
policy, or a browser session's ``final/pNN.npz`` and ``queries/qNNN/left.npz``; another file gets a
message naming the file to pass. The video's title names the task, the policy and the episode's
objective values. For a record, it loads the record and its policies file
(``<record>.policies.npz``, written beside the record by
:meth:`reproduce.grid.store.RecordStore.save` for runs made locally, :mod:`pbmorl.core.recording`;
without one, the chosen policy a Go2 record keeps in itself,
:func:`reproduce.grid.policy_files.chosen_policy`), rebuilds the policy (a one-slot
:class:`~pbmorl.core.moppo.MOPPO` for the record's task and config, ``restore(0, arrays)``) and runs
one episode of the task's single gymnasium env: observations normalised by the policy's own
statistics, the deterministic action (the Gaussian mean), as the evaluation protocol does. It prints
the episode's objective vector beside the record's stored vector for that EP member. The default
seed is the evaluation protocol's first episode's, so on a task evaluated on one episode the two
agree (up to the single env's ~1e-10 per-step difference from the batched simulator the record was
evaluated on); ``--reevaluate`` also reruns the protocol itself (batched, all its episodes), which
gives the stored vector exactly.

Which member: ``--policy I`` (its index in ``ep_objectives``); else, with ``--preference fK``,
the member that sets ε* for it: the one closest to the golden policy
(:func:`reproduce.report.tables.golden_for`, :func:`pbmorl.core.metrics.epsilon`); else the
policy the run chose where its record names one (``extra["chosen"]``: the Go2's profile DMs,
Scalarized PPO), the only member of a one-member EP, or the ε*-setting member for the record's
own preference. A-posteriori records (preference ``none``) with several members need
``--policy`` or ``--preference``; tasks without a golden value (the Go2, mmsd-ref) need
``--policy``.

Rendering: MuJoCo's offscreen GL, ``MUJOCO_GL=egl`` by default (Debian ``libegl1``
``libegl-mesa0``, which ``scripts/setup.sh`` installs; ``MUJOCO_GL=osmesa`` with ``libosmesa6``
also works). GIFs are written with Pillow; MP4 needs an ffmpeg encoder for imageio
(``imageio-ffmpeg`` or ``av``). MMSD is not a physical simulation: its episode is run and its
objective vector printed, without a video.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before MuJoCo is first imported

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import warnings  # noqa: E402
from collections.abc import Mapping, Sequence  # noqa: E402
from dataclasses import dataclass, replace  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

from reproduce.runs.video import VideoError, check_output, write_video  # noqa: E402
from reproduce.runs.watch_sources import (  # noqa: E402
    KEEPS_NO_POLICIES,
    RERUN_HINT,
    Source,
    WatchError,
    choose_member,
    load_source,
)

__all__ = ["WatchError", "Episode", "choose_member", "rebuild", "run_episode", "write_video",
           "check_output", "main", "NO_GL", "RERUN_HINT", "KEEPS_NO_POLICIES"]

NO_GL = ("no offscreen OpenGL for MuJoCo: install EGL (Debian: apt-get install libegl1 "
         "libegl-mesa0 libgl1; scripts/setup.sh does) and set MUJOCO_GL=egl, or install OSMesa "
         "(libosmesa6) and set MUJOCO_GL=osmesa")


@dataclass
class Episode:
    """One watched episode: its objective vector, length, frames (empty without rendering) and
    the control period of a frame step (s)."""

    objectives: np.ndarray
    length: int
    frames: list[np.ndarray]
    frame_dt: float
    note: str = ""


def _fmt(F: Any) -> str:
    return "[" + ", ".join(repr(float(x)) for x in np.asarray(F, dtype=float)) + "]"


def rebuild(result: Any, arrays: Mapping[str, Any]) -> Any:
    """A one-slot MOPPO for the record's task and MOPPO config holding the stored policy."""
    from pbmorl.core.moppo import MOPPO, MOPPOConfig, config_from_dict
    from pbmorl.core.recording import restore_policy

    meta = json.loads(str(arrays["meta"]))
    source = json.loads(str(arrays["source"])) if "source" in arrays else {}
    config = result.config or {}
    cfg = config_from_dict(MOPPOConfig, config.get("moppo") or {})
    options = source.get("env_options", config.get("env_options") or {})
    if not options and "reward" in config and "weights" in config:
        # scalarised PPO trains on one scalar reward (baselines.scalarized_ppo), m = 1
        options = {"reward": config["reward"], "reward_weights": list(config["weights"])}
    options = {k: v for k, v in options.items() if k != "nthread"}
    trainer = MOPPO(result.task_id, np.asarray(meta["weight"], dtype=float),
                    replace(cfg, torch_threads=1), seed=int(result.seed), env_options=options,
                    nthread=1, condition_dim=int(meta.get("condition_dim", 0)))
    # a record's own chosen policy has only the acting arrays: the critic and return
    # statistics, which a rollout does not use, are the fresh slot's
    restore_policy(trainer, 0, {**trainer.slot_state(0), **arrays})
    return trainer


def _single_env(task_id: str, options: Mapping[str, Any], render: tuple[int, int] | None
                ) -> Any:
    import envs
    kw: dict[str, Any] = {}
    if render is not None:
        kw = {"render_mode": "rgb_array", "width": render[0], "height": render[1]}
    with warnings.catch_warnings():  # gymnasium's "MO-Hopper-v2 is out of date, consider v3"
        # (in raw ANSI colours): v2 is one of the paper's tasks, on purpose
        warnings.filterwarnings("ignore", message=r".*is out of date", category=DeprecationWarning)
        return envs.make_single(task_id, dict(options), **kw)


def run_episode(trainer: Any, task_id: str, options: Mapping[str, Any], seed: int,
                steps: int | None = None, render: tuple[int, int] | None = None,
                max_frames: int = 150) -> Episode:
    """One deterministic episode of the trainer's slot 0 on the single env, from
    ``reset(seed=seed)``, for at most ``steps`` steps; with ``render`` (width, height), about
    ``max_frames`` frames spread over it.

    Raises:
        WatchError: no offscreen GL.
    """
    import envs
    spec = envs.task_spec(task_id)
    # MuJoCo and the Go2 end at the horizon (the Go2's own env never truncates); MMSD ends its
    # episodes itself, at a horizon its options may change
    limit = None if spec.ends_at_horizon else spec.horizon
    if steps is not None:
        limit = steps if limit is None else min(steps, limit)
    every = max(1, int(np.ceil((limit or spec.horizon) / max_frames)))
    env = _single_env(task_id, options, render)
    frames: list[np.ndarray] = []
    try:
        obs, _ = env.reset(seed=int(seed))
        if render is not None:
            try:
                first = env.render()
            except Exception as err:  # no GL platform
                raise WatchError(f"{NO_GL} ({type(err).__name__}: {str(err)[:160]})") from None
            frames.append(np.asarray(first))
        total = np.zeros(spec.n_obj)
        t, done = 0, False
        while not done and (limit is None or t < limit):
            raw = np.asarray(obs, dtype=np.float64)[None, None]
            action = np.asarray(trainer.act(raw)[0, 0], dtype=np.float64)
            obs, reward, terminated, truncated, _ = env.step(action)
            total += np.asarray(reward, dtype=np.float64)
            t += 1
            done = bool(terminated or truncated)
            if render is not None and t % every == 0:
                frames.append(np.asarray(env.render()))
    finally:
        env.close()
    note = f"stopped after --steps {steps}" if steps is not None and t == steps and (
        not done and (spec.ends_at_horizon or t < spec.horizon)) else ""
    return Episode(total, t, frames, every * (spec.dt or 0.04), note)


def parse(argv: Sequence[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m reproduce.watch",
                                description="Watch a stored EP policy of a run record.")
    p.add_argument("record", help="a run record (results/runs/.../X.json), or a table cell's "
                                  "policy file (results/<budget>/policies/<table>/X.npz)")
    p.add_argument("--policy", type=int, default=None, metavar="I",
                   help="EP member to watch (index in ep_objectives); default: the member "
                        "setting ε* for the record's preference")
    p.add_argument("--preference", default=None, metavar="fK",
                   help="choose the ε*-setting member for this preference (f1..f3)")
    p.add_argument("--out", default=None, metavar="FILE",
                   help="video file, .gif or .mp4 (default: <record>.ep<I>.gif here)")
    p.add_argument("--seed", type=int, default=None,
                   help="episode seed (default: the evaluation protocol's first episode's)")
    p.add_argument("--steps", type=int, default=None, metavar="N",
                   help="stop after N steps (default: the whole episode)")
    p.add_argument("--width", type=int, default=320)
    p.add_argument("--height", type=int, default=240)
    p.add_argument("--frames", type=int, default=150, help="about this many frames (150)")
    p.add_argument("--reevaluate", action="store_true",
                   help="also rerun the evaluation protocol (batched) for the stored vector")
    args = p.parse_args(argv)
    for name in ("steps", "width", "height", "frames"):
        value = getattr(args, name)
        if value is not None and value < 1:
            p.error(f"--{name} must be >= 1")
    return args


def _title(spec: Any, label: str, F: np.ndarray) -> list[str]:
    """The video's title: the task and which policy, then the episode's objective values."""
    values = ", ".join(f"{name} {value:.4g}" for name, value in
                       zip(spec.objective_names, np.asarray(F, dtype=float), strict=True))
    return [f"{spec.task_id}: {label}", f"this episode: {values}"]


def _compare(args: argparse.Namespace, src: Source, trainer: Any, ep: Episode,
             source: Mapping[str, Any], options: Mapping[str, Any]) -> None:
    """Print the stored vector beside the episode's, and with ``--reevaluate`` the protocol's."""
    from pbmorl.core.moppo.evaluate import Evaluator

    stored_F = np.asarray(src.result.ep_objectives[src.index], dtype=float)
    episodes = int(source.get("eval_episodes", 0)) or None
    if src.stored:
        protocol = (f"mean of {episodes} episode(s) from seed {source.get('eval_seed')}"
                    if episodes else "the evaluation protocol's")
        print(f"stored objectives ({protocol}): {_fmt(stored_F)}")
        print(f"max |episode - stored| = {float(np.abs(ep.objectives - stored_F).max()):.3g}")
    else:
        print("stored objectives: none known for this file (its session folder has no "
              "vector for it)")
    if args.reevaluate:
        ev = Evaluator(src.result.task_id, 1, episodes or (trainer.cfg.eval_episodes or 1),
                       int(source.get("eval_seed", trainer.eval_seed)), options)
        F, _ = trainer.evaluate_on(ev)
        same = src.stored and bool(np.array_equal(F[0], stored_F))
        print(f"re-evaluated (evaluation protocol): {_fmt(F[0])}"
              + ("" if not src.stored else
                 f"; {'equal to' if same else 'DIFFERS from'} the stored vector"))


def watch(args: argparse.Namespace) -> None:
    try:
        import envs
    except RuntimeError as err:  # MuJoCo refuses an unknown MUJOCO_GL at import
        if "MUJOCO_GL" not in str(err):
            raise
        raise WatchError(f"{NO_GL} ({err})") from None

    if args.out is not None:
        check_output(args.out)  # before the episode runs
    src = load_source(args)
    spec = envs.task_spec(src.result.task_id)
    render = spec.mujoco_physics
    source = json.loads(str(src.arrays["source"])) if "source" in src.arrays else {}
    meta = json.loads(str(src.arrays["meta"]))
    print(f"EP member {src.index} ({src.why}); trained on weight {_fmt(meta['weight'])}")
    trainer = rebuild(src.result, src.arrays)
    seed = args.seed if args.seed is not None else int(source.get("eval_seed",
                                                                  trainer.eval_seed))
    options = source.get("eval_env_options", {})
    ep = run_episode(trainer, src.result.task_id, options, seed, args.steps,
                     (args.width, args.height) if render else None, args.frames)
    names = ", ".join(spec.objective_names)
    print(f"episode objectives ({names}), seed {seed}, {ep.length} steps"
          f"{'; ' + ep.note if ep.note else ''}: {_fmt(ep.objectives)}")
    _compare(args, src, trainer, ep, source, options)
    if not render:
        print(f"no video: {src.result.task_id} is not a physical simulation")
        return
    video = args.out
    if video is None:
        stem = os.path.splitext(os.path.basename(args.record))[0]
        video = f"{stem}.ep{src.index}.gif"
    title = _title(spec, src.label, ep.objectives)
    write_video(ep.frames, video, ep.frame_dt, title=title)
    print(f"video: {video} ({len(ep.frames)} frames, {args.width}x{args.height}; titled "
          f"{' / '.join(title)!r})")


def main(argv: Sequence[str] | None = None) -> int:
    args = parse(argv)
    try:
        watch(args)
    except VideoError as err:
        print(f"watch: error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
