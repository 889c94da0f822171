"""Our MOPPO against Stable-Baselines3 PPO: ``python -m reproduce.learning_check``.

Both learners train on MO-HalfCheetah-v2 with weight (1, 0), i.e. on the forward-speed objective
f1, for the same budget (default 10^6 env steps) and seeds, with PGMORL's hyperparameters:
4 envs × 2048 steps, 32 minibatches (256), 10 epochs, γ = 0.995, λ = 0.95, clip 0.2 (ratio and
value), value coefficient 0.5, no entropy bonus, grad-norm 0.5, Adam lr 3e-4 decaying linearly,
separate 64-64 tanh actor and critic with orthogonal init and state-independent log-std 0, running
observation normalisation and reward scaling by the running return std (SB3's VecNormalize).
After every update both are evaluated by the suite's protocol: one deterministic episode, their
own observation statistics, undiscounted raw objectives.

Known differences that remain: SB3 standardises advantages per minibatch (PGMORL per batch) and
its critic is scalar (ours has one output per objective, trained on both objectives).

Each (learner, seed) curve is written to ``results/learning_check/runs/`` when it finishes, so an
interrupted check resumes; the summary, the combined CSV and the figure are rebuilt from them.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Sequence

import gymnasium
import numpy as np
import pandas as pd
import torch

import envs  # noqa: F401  (registers the tasks)
from pbmorl.core.atomic import atomic_write
from pbmorl.core.moppo import MOPPO, MOPPOConfig

__all__ = ["run_ours", "run_sb3", "main"]

TASK = "MO-HalfCheetah-v2"
WEIGHT = np.array([1.0, 0.0])
OUT = os.path.join("results", "learning_check")


def run_ours(seed: int, env_steps: int) -> pd.DataFrame:
    """Our MOPPO, one slot; a row per evaluation after each iteration."""
    cfg = MOPPOConfig(torch_threads=1).resolve(TASK)
    iterations = env_steps // cfg.batch_size
    trainer = MOPPO(TASK, WEIGHT[None], cfg, seed=seed, total_iterations=iterations, nthread=1)
    rows = []
    for it in range(iterations):
        step = trainer.step()
        rows.append({"learner": "ours", "seed": seed, "iteration": it,
                     "env_steps": (it + 1) * cfg.batch_size,
                     "f1": step.objectives[0, 0], "f2": step.objectives[0, 1]})
    return pd.DataFrame(rows)


class _Scalarize(gymnasium.Wrapper):
    """Scalar reward w·F for SB3; the raw objective vector stays in ``info['obj']``."""

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, float(WEIGHT @ reward), terminated, truncated, info


def _evaluate_sb3(model, vecnorm) -> np.ndarray:
    env = gymnasium.make(TASK)
    obs, _ = env.reset(seed=0)
    total = np.zeros(2)
    while True:
        z = vecnorm.normalize_obs(obs[None])
        action, _ = model.predict(z, deterministic=True)
        obs, r, term, trunc, _ = env.step(action[0].astype(np.float32))
        total += r
        if term or trunc:
            return total


def run_sb3(seed: int, env_steps: int) -> pd.DataFrame:
    """Stable-Baselines3 PPO with the same hyperparameters; a row per update."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    torch.set_num_threads(1)
    n_envs, n_steps = 4, 2048
    venv = DummyVecEnv([lambda: _Scalarize(gymnasium.make(TASK)) for _ in range(n_envs)])
    venv.seed(seed)
    venv = VecNormalize(venv, norm_obs=True, norm_reward=True, clip_obs=10.0, clip_reward=10.0,
                        gamma=0.995, epsilon=1e-8)
    model = PPO(
        "MlpPolicy", venv, n_steps=n_steps, batch_size=n_envs * n_steps // 32, n_epochs=10,
        gamma=0.995, gae_lambda=0.95, clip_range=0.2, clip_range_vf=0.2, ent_coef=0.0,
        vf_coef=0.5, max_grad_norm=0.5, learning_rate=lambda progress: 3e-4 * progress,
        policy_kwargs={"net_arch": {"pi": [64, 64], "vf": [64, 64]},
                       "activation_fn": torch.nn.Tanh, "log_std_init": 0.0, "ortho_init": True},
        seed=seed, device="cpu", verbose=0,
    )
    rows: list[dict] = []

    class EvalAfterUpdate(BaseCallback):
        def _record(self) -> None:
            F = _evaluate_sb3(self.model, venv)
            rows.append({"learner": "sb3", "seed": seed, "iteration": len(rows),
                         "env_steps": self.model.num_timesteps, "f1": F[0], "f2": F[1]})

        def _on_rollout_start(self) -> None:
            if self.model.num_timesteps > 0:  # the previous rollout has been trained on
                self._record()

        def _on_step(self) -> bool:
            return True

        def _on_training_end(self) -> None:
            self._record()

    iterations = env_steps // (n_envs * n_steps)
    model.learn(total_timesteps=iterations * n_envs * n_steps, callback=EvalAfterUpdate())
    return pd.DataFrame(rows)


def summarize(curves: pd.DataFrame, last: int = 5) -> dict:
    """Final f1 per learner: per seed the mean of the last ``last`` evaluations, then mean and
    std over seeds; 'within_spread' when the means differ by at most the larger seed std."""
    final = (curves.sort_values("iteration").groupby(["learner", "seed"]).tail(last)
             .groupby(["learner", "seed"])["f1"].mean())
    out: dict = {"task": TASK, "weight": WEIGHT.tolist(), "last_evaluations": last}
    for learner in final.index.get_level_values(0).unique():
        vals = final[learner].to_numpy()
        out[learner] = {"seeds": final[learner].index.tolist(), "final_f1": vals.tolist(),
                        "mean": float(vals.mean()), "std": float(vals.std(ddof=1))
                        if len(vals) > 1 else 0.0}
    if "ours" in out and "sb3" in out:
        diff = abs(out["ours"]["mean"] - out["sb3"]["mean"])
        out["difference"] = diff
        out["within_spread"] = bool(diff <= max(out["ours"]["std"], out["sb3"]["std"]))
    return out


def plot(curves: pd.DataFrame, path_stem: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for learner, color in (("ours", "tab:blue"), ("sb3", "tab:orange")):
        sub = curves[curves.learner == learner]
        if sub.empty:
            continue
        grid = sub.pivot_table(index="env_steps", columns="seed", values="f1")
        mean, lo, hi = grid.mean(axis=1), grid.min(axis=1), grid.max(axis=1)
        label = "our MOPPO" if learner == "ours" else "SB3 PPO"
        ax.plot(grid.index, mean, color=color, label=f"{label} (mean of {grid.shape[1]} seeds)")
        ax.fill_between(grid.index, lo, hi, color=color, alpha=0.2)
    ax.set_xlabel("training env steps")
    ax.set_ylabel("f1 (forward speed objective), episode return")
    ax.set_title(f"{TASK}, weight (1, 0): evaluation after every update")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    for ext in ("png", "pdf"):
        fig.savefig(f"{path_stem}.{ext}", dpi=120)
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m reproduce.learning_check",
                                     description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--learners", nargs="+", default=["ours", "sb3"], choices=["ours", "sb3"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--env-steps", type=int, default=1_000_000)
    parser.add_argument("--out", default=OUT)
    args = parser.parse_args(argv)
    if args.env_steps < 8192:
        parser.error("--env-steps must cover at least one rollout (8192 steps)")
    runs_dir = os.path.join(args.out, "runs")
    os.makedirs(runs_dir, exist_ok=True)
    for learner in args.learners:
        for seed in args.seeds:
            path = os.path.join(runs_dir, f"{learner}_seed{seed}_{args.env_steps}.csv")
            if os.path.exists(path):
                print(f"{path} exists, skipped", flush=True)
                continue
            t0 = time.perf_counter()
            curve = (run_ours if learner == "ours" else run_sb3)(seed, args.env_steps)
            curve["wall_time_s"] = time.perf_counter() - t0
            atomic_write(path, lambda fh, c=curve: c.to_csv(fh, index=False))
            print(f"{learner} seed {seed}: final f1 {curve.f1.iloc[-1]:.1f} "
                  f"({curve.wall_time_s.iloc[0]:.0f} s)", flush=True)
    files = sorted(f for f in os.listdir(runs_dir) if f.endswith(f"_{args.env_steps}.csv"))
    curves = pd.concat([pd.read_csv(os.path.join(runs_dir, f)) for f in files])
    command = "python -m reproduce.learning_check " + " ".join(
        sys.argv[1:] if argv is None else list(argv))
    stem = os.path.join(args.out, "halfcheetah_w10")
    with open(stem + ".csv", "w") as fh:
        fh.write(f"# command: {command.strip()}\n")
        curves.to_csv(fh, index=False)
    summary = {**summarize(curves), "env_steps": args.env_steps, "command": command.strip()}
    with open(stem + "_summary.json", "w") as fh:
        json.dump(summary, fh, indent=2)
    plot(curves, stem)
    print(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
