"""Watch a stored EP policy: one deterministic episode, rendered offscreen to a GIF (or MP4).

    python -m reproduce.watch RECORD.json [--policy I | --preference fK] [--out FILE.gif|.mp4]
                              [--seed S] [--steps N] [--reevaluate]

Loads the record and its policies file (``<record>.policies.npz``, written beside the record
by :meth:`reproduce.store.RecordStore.save` for runs made locally, :mod:`pbmorl.core.recording`;
without one, the chosen policy a Go2 record keeps in itself, :func:`reproduce.policy_files.
chosen_policy`),
rebuilds the policy (a one-slot :class:`~pbmorl.core.moppo.MOPPO` for the record's task and
config, ``restore(0, arrays)``) and runs one episode of the task's single gymnasium env:
observations normalised by the policy's own statistics, the deterministic action (the
Gaussian mean), as the evaluation protocol does. It prints the episode's objective vector
beside the record's stored vector for that EP member. The default seed is the evaluation
protocol's first episode's, so on a task evaluated on one episode the two agree (up to the
single env's ~1e-10 per-step difference from the batched simulator the record was evaluated
on); ``--reevaluate`` also reruns the protocol itself (batched, all its episodes), which gives
the stored vector exactly.

Which member: ``--policy I`` (its index in ``ep_objectives``); else, with ``--preference fK``,
the member that sets ε* for it: the one closest to the golden policy
(:func:`reproduce.tables.golden_for`, :func:`pbmorl.core.metrics.epsilon`); else the policy the run
chose where its record names one (``extra["chosen"]``: the Go2's profile DMs, Scalarized PPO),
the only member of a one-member EP, or the ε*-setting member for the record's own preference.
A-posteriori records (preference ``none``) with several members need ``--policy`` or
``--preference``; tasks without a golden value (the Go2, mmsd-ref) need ``--policy``.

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
from collections.abc import Mapping, Sequence  # noqa: E402
from dataclasses import dataclass, replace  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

from reproduce.video import VideoError, check_output, write_video  # noqa: E402

__all__ = ["WatchError", "Episode", "choose_member", "rebuild", "run_episode", "write_video",
           "check_output", "main", "NO_GL", "RERUN_HINT", "KEEPS_NO_POLICIES"]

NO_GL = ("no offscreen OpenGL for MuJoCo: install EGL (Debian: apt-get install libegl1 "
         "libegl-mesa0 libgl1; scripts/setup.sh does) and set MUJOCO_GL=egl, or install OSMesa "
         "(libosmesa6) and set MUJOCO_GL=osmesa")
RERUN_HINT = ("records keep their EP policies only when the run was made locally by a version "
              "that writes them; rerun the record's grid locally into a fresh record folder, e.g. "
              "`python -m reproduce.table2 --budget smoke --only MO-Swimmer-v2 --runs "
              "local/runs` (a finished record is never rerun: use a new --runs folder or move "
              "the record aside), then watch the new record")


# algorithms whose records never get a policies file (pbmorl.core.recording)
KEEPS_NO_POLICIES = {"MOIA": "its output is open-loop action schedules, not policies",
                     "PD-MORL": "its policies are TD3 networks, not MOPPO slots"}


class WatchError(VideoError):
    """A problem the command reports in one line (exit status 2); a video that cannot be
    written (:class:`~reproduce.video.VideoError`) is one too."""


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


def _preference_objective(preference: str, m: int) -> int | None:
    """Objective index of an 'f1'..'f3' / 'fz1'..'fz3' preference; None for others."""
    head, tail = preference[:-1], preference[-1:]
    if head in ("f", "fz") and tail.isdigit() and 1 <= int(tail) <= m:
        return int(tail) - 1
    return None


def choose_member(result: Any, stored: Sequence[int], policy: int | None,
                  preference: str | None) -> tuple[int, str]:
    """The EP index to watch and why (module docstring). ``stored``: the indices with a policy.

    Raises:
        WatchError: an index out of range, no stored policy for it, no way to choose one.
    """
    import envs
    from pbmorl.core.metrics import epsilon

    F = np.asarray(result.ep_objectives, dtype=float)
    n = len(F)
    if n == 0:
        raise WatchError("the record's EP is empty: no policy to watch")
    if policy is not None:
        if not 0 <= policy < n:
            raise WatchError(f"--policy {policy} is out of range: the EP has {n} member(s), "
                             f"0..{n - 1}")
        i, why = policy, "--policy"
    else:
        spec = envs.task_spec(result.task_id)
        chosen = result.extra.get("chosen")
        target = chosen.get("objectives") if isinstance(chosen, dict) else None
        hits = (np.flatnonzero((F == np.asarray(target, dtype=float)).all(axis=1))
                if target is not None and len(target) == F.shape[1] else np.zeros(0, int))
        pref = preference or (result.extra.get("run_spec") or {}).get("preference")
        if preference is None and hits.size:
            i, why = int(hits[0]), "the policy the run chose (extra['chosen'])"
        elif preference is None and n == 1:
            i, why = 0, "the EP's only member"
        elif spec.golden is None:
            raise WatchError(f"{result.task_id} has no golden value (no ε*) to choose a member "
                             f"by: pass --policy I (0..{n - 1})")
        elif pref in (None, "none"):
            raise WatchError(f"an a-posteriori record (no preference): pass --policy I "
                             f"(0..{n - 1}) or --preference f1..f{spec.n_obj}")
        else:
            obj = _preference_objective(pref, spec.n_obj)
            if obj is None:
                raise WatchError(f"preference {pref!r} names no objective (f1..f{spec.n_obj}):"
                                 f" pass --policy I (0..{n - 1})")
            from reproduce.tables import golden_for
            eps = epsilon(F, obj, golden_for(result.task_id, obj, result), spec.eps_scale)
            i = int(np.argmin(eps))
            why = f"sets ε* for {pref}: ε = {eps[i]:.6g}"
    if i not in stored:
        raise WatchError(f"EP member {i} has no stored policy ({result.algorithm} keeps "
                         f"{'none' if not stored else 'policies of members ' + str(list(stored))})"
                         )
    return i, why


def rebuild(result: Any, arrays: Mapping[str, Any]) -> Any:
    """A one-slot MOPPO for the record's task and MOPPO config holding the stored policy."""
    from pbmorl.core.moppo import MOPPO, MOPPOConfig, config_from_dict
    from pbmorl.core.recording import restore_policy

    meta = json.loads(str(arrays["meta"]))
    source = json.loads(str(arrays["source"])) if "source" in arrays else {}
    cfg = config_from_dict(MOPPOConfig, (result.config or {}).get("moppo") or {})
    options = source.get("env_options", (result.config or {}).get("env_options") or {})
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


def _load(path: str) -> tuple[Any, str | None]:
    from pbmorl.core.interface import RunResult
    try:
        with open(path) as fh:
            raw = json.load(fh)
        return RunResult.from_dict(raw), raw.get("checksum")
    except FileNotFoundError:
        raise WatchError(f"no record {path}") from None
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise WatchError(f"{path} is not a readable run record ({type(err).__name__}: "
                         f"{err})") from None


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


def _from_record(args: argparse.Namespace) -> tuple[Any, Mapping[str, Any], int, str]:
    """The record, the chosen member's arrays, its EP index and why it was chosen."""
    from reproduce.policy_files import chosen_policy
    from reproduce.store import load_policies, policies_path

    result, checksum = _load(args.record)
    pref = (result.extra.get("run_spec") or {}).get("preference", "?")
    print(f"record: {args.record} ({result.algorithm} on {result.task_id}, seed {result.seed}, "
          f"preference {pref}; EP of {len(result.ep_objectives)})")
    ppath = policies_path(args.record)
    kept = chosen_policy(result) if not os.path.exists(ppath) else None
    if kept is not None and args.preference is None and args.policy in (None, kept[0]):
        return result, kept[1], kept[0], "the policy the run chose, kept in its record"
    if not os.path.exists(ppath):
        if result.algorithm in KEEPS_NO_POLICIES:
            raise WatchError(f"{result.algorithm} keeps no policies to watch: "
                             f"{KEEPS_NO_POLICIES[result.algorithm]}")
        raise WatchError(f"no policies file {ppath}: {RERUN_HINT}")
    try:
        index = load_policies(ppath, members=[])
    except ValueError as err:
        raise WatchError(str(err)) from None
    if checksum is not None and index.record_checksum != checksum:
        raise WatchError(f"{ppath} was written with another record (its record checksum "
                         f"differs): {RERUN_HINT}")
    stored = list(index.available)
    i, why = choose_member(result, stored, args.policy, args.preference)
    return result, load_policies(ppath, members=[i]).members[i], i, why


def _from_cell(args: argparse.Namespace) -> tuple[Any, Mapping[str, Any], int, str]:
    """A table cell's policy file (:mod:`reproduce.cell_policies`) as a one-member record."""
    from types import SimpleNamespace

    from reproduce.cell_policies import CELL_FORMAT
    try:
        with np.load(args.record, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except FileNotFoundError:
        raise WatchError(f"no cell policy file {args.record}") from None
    except (OSError, ValueError) as err:
        raise WatchError(f"{args.record} is not a readable .npz ({err})") from None
    cell = json.loads(str(arrays.get("cell", "{}")))
    if cell.get("format") != CELL_FORMAT:
        raise WatchError(f"{args.record} is not a {CELL_FORMAT} file (a table cell's policy)")
    if args.policy not in (None, 0):
        raise WatchError("a cell policy file holds one policy: --policy must be 0 or left out")
    result = SimpleNamespace(task_id=cell["task"], seed=int(cell["seed"]),
                             algorithm=cell["algorithm"], config=cell["config"],
                             ep_objectives=np.asarray([arrays["objectives"]], dtype=float),
                             extra={"run_spec": {"preference": cell["preference"]}})
    print(f"cell: {cell['table']} {cell['task']} {cell['preference']} {cell['column']} "
          f"(budget {cell['budget']}, protocol {cell['protocol']}): seed {cell['seed']}, "
          + ("" if cell.get("eps_star") is None else f"ε* = {cell['eps_star']:.6g}, ")
          + f"EP member {cell['ep_index']} of {cell['record']}")
    return result, arrays, 0, f"the policy behind the cell, EP member {cell['ep_index']}"


def watch(args: argparse.Namespace) -> None:
    try:
        import envs
    except RuntimeError as err:  # MuJoCo refuses an unknown MUJOCO_GL at import
        if "MUJOCO_GL" not in str(err):
            raise
        raise WatchError(f"{NO_GL} ({err})") from None
    from pbmorl.core.moppo.evaluate import Evaluator

    if args.out is not None:
        check_output(args.out)  # before the episode runs
    if args.record.endswith(".npz"):
        result, arrays, i, why = _from_cell(args)
    else:
        result, arrays, i, why = _from_record(args)
    spec = envs.task_spec(result.task_id)
    render = spec.mujoco_physics
    video = args.out
    source = json.loads(str(arrays["source"])) if "source" in arrays else {}
    meta = json.loads(str(arrays["meta"]))
    print(f"EP member {i} ({why}); trained on weight {_fmt(meta['weight'])}")
    trainer = rebuild(result, arrays)
    seed = args.seed if args.seed is not None else int(source.get("eval_seed",
                                                                  trainer.eval_seed))
    options = source.get("eval_env_options", {})
    ep = run_episode(trainer, result.task_id, options, seed, args.steps,
                     (args.width, args.height) if render else None, args.frames)
    names = ", ".join(spec.objective_names)
    print(f"episode objectives ({names}), seed {seed}, {ep.length} steps"
          f"{'; ' + ep.note if ep.note else ''}: {_fmt(ep.objectives)}")
    stored_F = np.asarray(result.ep_objectives[i], dtype=float)
    episodes = int(source.get("eval_episodes", 0)) or None
    protocol = (f"mean of {episodes} episode(s) from seed {source.get('eval_seed')}"
                if episodes else "the evaluation protocol's")
    print(f"stored objectives ({protocol}): {_fmt(stored_F)}")
    print(f"max |episode - stored| = {float(np.abs(ep.objectives - stored_F).max()):.3g}")
    if args.reevaluate:
        ev = Evaluator(result.task_id, 1, episodes or (trainer.cfg.eval_episodes or 1),
                       int(source.get("eval_seed", trainer.eval_seed)), options)
        F, _ = trainer.evaluate_on(ev)
        same = bool(np.array_equal(F[0], stored_F))
        print(f"re-evaluated (evaluation protocol): {_fmt(F[0])}; "
              f"{'equal to' if same else 'DIFFERS from'} the stored vector")
    if not render:
        print(f"no video: {result.task_id} is not a physical simulation")
        return
    if video is None:
        stem = os.path.splitext(os.path.basename(args.record))[0]
        video = f"{stem}.ep{i}.gif"
    write_video(ep.frames, video, ep.frame_dt)
    print(f"video: {video} ({len(ep.frames)} frames, {args.width}x{args.height})")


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
