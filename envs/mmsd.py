"""The multi-microgrid system design (MMSD) task: presets ``mmsd-v1`` and ``mmsd-ref``.

Source: ``shared/spec/mmsd.md``. Paper App. B.2.2 (eqs. 8–14) and COLA-Laboratory/PBMORL
``environments/mmsd.py`` (class ``MMSDENV``), data ``mmsdData/{base_load,vn}.txt``.

- ``mmsd-ref`` (task ``MMSD-ref-v1``, §2 and §5): the reference behaviour exactly, quirks 1–7
  included (loader shift behind ``ref_loader_shift``, saturated utility, unobserved storage,
  penalties on all objectives, offset rewards, f3 summed over steps). Allowed fixes only: no
  prints, package-relative data, s(0) from the env's seeded generator, extra ``info`` entries.
- ``mmsd-v1`` (task ``MMSD-v1``, §6, the suite's default): feasible by construction, rewards
  normalised so that each episode return lies in [0, 1], the storage objective is the eq. 8
  terminal form. A documented choice of the spec, not the paper's code.

The core is vectorised over B copies and serves both the single gymnasium env (B = 1) and the
batched simulator. Units: power in kW, price λ in the data's currency per kW.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from importlib import resources
from typing import Any, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from envs.batched import BatchedEnv
from envs.registry import UnknownTaskError, task_spec
from envs.validation import check_actions, check_num_envs

__all__ = ["MMSDConfig", "MMSDCore", "MMSDEnv", "BatchedMMSDEnv", "PRESETS", "load_data"]

Preset = Literal["mmsd-v1", "mmsd-ref"]
PRESET_NAMES: tuple[str, ...] = ("mmsd-v1", "mmsd-ref")

# shared constants (mmsd.md §2): utility slope ω, curvature α, storage bounds u, l = u/2
OMEGA = np.array([3.4442, 3.7174, 1.3810])
ALPHA = 0.5
U_STORE = np.array([250.0, 200.0])
L_STORE = U_STORE / 2.0
PG_RESET = np.array([165.0, 163.0, 60.0])
LAMBDA_RESET = 3.5


def load_data() -> np.ndarray:
    """The 49 × 7 data table (t, b1, b2, b3, v1, v2, v3) in kW, t = 0..48."""
    text = resources.files("envs").joinpath("data/mmsd_load.csv").read_text()
    lines = [ln for ln in text.splitlines() if ln and not ln.startswith("#")]
    return np.loadtxt(lines[1:], delimiter=",")


def _h(lam: np.ndarray) -> np.ndarray:
    """Demand response h_i(λ) of eqs. 13–14, (B,) → (B, 3)."""
    lam2 = lam * lam
    return np.stack(
        [0.01 * lam2 - 0.12 * lam + 0.26, -0.01 * lam2 + 0.13, -0.01 * lam2 + 0.02 * lam + 0.08],
        axis=-1,
    )


@dataclass(frozen=True)
class MMSDConfig:
    """Configuration of one MMSD instance.

    Attributes:
        preset: ``"mmsd-v1"`` or ``"mmsd-ref"``.
        horizon: T, steps per episode (v1: 12 or up to 48; ref: 12).
        random_initial_storage: v1 only; s(0) = l + U(0, 0.1(u − l)) instead of l.
        action_mode: v1 only; ``"level"`` (actions set λ and p^g in their feasible ranges) or
            ``"delta"`` (the paper's Δ-actions, step 8 of §6).
        forecast_obs: v1 only; append b_i(k+1)/700 and v_i(k+1)/150 to the observation.
        ref_loader_shift: ref only; reproduce the reference loader's column shift (quirk 1).
        beta, lambda_band, ramp: the grid cost β, the price band and the ramp limits c_i.
    """

    preset: Preset = "mmsd-v1"
    horizon: int = 12
    random_initial_storage: bool = False
    action_mode: Literal["level", "delta"] = "level"
    forecast_obs: bool = False
    ref_loader_shift: bool = True
    beta: float = 0.03
    lambda_band: tuple[float, float] = (3.0, 4.0)
    ramp: tuple[float, float] = (50.0, 40.0)

    def __post_init__(self) -> None:
        if self.preset not in PRESET_NAMES:
            raise UnknownTaskError(
                f"unknown MMSD preset {self.preset!r}; known presets: {', '.join(PRESET_NAMES)}"
            )
        if self.action_mode not in ("level", "delta"):
            raise ValueError(f"action_mode must be 'level' or 'delta', got {self.action_mode!r}")
        max_t = 12 if self.preset == "mmsd-ref" else 48
        if isinstance(self.horizon, bool) or not isinstance(self.horizon, int) or not (
            1 <= self.horizon <= max_t
        ):
            raise ValueError(f"{self.preset}: horizon must be an int in [1, {max_t}]")
        lo, hi = self.lambda_band
        if not (0 < lo < hi):
            raise ValueError(f"lambda_band must satisfy 0 < low < high, got {self.lambda_band}")

    @property
    def obs_dim(self) -> int:
        if self.preset == "mmsd-ref":
            return 5
        return 13 if self.forecast_obs else 7


PRESETS: dict[str, MMSDConfig] = {
    "mmsd-v1": MMSDConfig(preset="mmsd-v1"),
    "mmsd-ref": MMSDConfig(preset="mmsd-ref", beta=0.01, lambda_band=(1.5, 5.5), ramp=(25.0, 20.0)),
}

_REF_PENALTY = np.array([95.0, 200.0, 3.8])  # weights of a violation on (r1, r2, r3)


class MMSDCore:
    """B copies of MMSD, vectorised. All arrays carry a leading batch axis.

    Args:
        config: the instance configuration.
        num_envs: B.
    """

    def __init__(self, config: MMSDConfig, num_envs: int) -> None:
        self.config = config
        self.num_envs = check_num_envs(num_envs)
        data = load_data()
        self.base = data[:, 1:4].copy()  # b_i(t), (49, 3)
        self.renew = data[:, 4:7].copy()  # v_i(t), (49, 3)
        if config.preset == "mmsd-ref" and config.ref_loader_shift:
            # quirk 1: the reference loader drops the first value of rows 2 and 3
            for col, shift in ((1, 1), (2, 2)):
                self.base[: 49 - shift, col] = data[shift:, 1 + col]
                self.renew[: 49 - shift, col] = data[shift:, 4 + col]
        self.T = config.horizon
        self.lam_lo, self.lam_hi = config.lambda_band
        self.ramp = np.array(config.ramp)
        self.t = np.zeros(num_envs, dtype=np.int64)
        self.s = np.tile(L_STORE, (num_envs, 1))
        self.lam = np.full(num_envs, LAMBDA_RESET)
        self.pg = np.tile(PG_RESET, (num_envs, 1))
        self.cum = np.zeros((num_envs, 4))  # ref: running sums of λ and p^g
        self.s0 = self.s.copy()
        if config.preset == "mmsd-v1":
            self._bounds()

    # --- mmsd-v1 ----------------------------------------------------------------------------
    @staticmethod
    def utility_v1(p: np.ndarray) -> np.ndarray:
        """Continuous per-unit utility U(p) of §6 step 4, q = p/100, capped at w²/(2α)."""
        q = p / 100.0
        cap = OMEGA / ALPHA
        return 100.0 * np.where(q <= cap, OMEGA * q - ALPHA * q * q / 2.0, OMEGA**2 / (2 * ALPHA))

    def _bounds(self) -> None:
        """Per-t normalisation bounds C_lo/C_hi and G_lo/G_hi on a 401-point λ grid (§6 step 6)."""
        beta = self.config.beta
        grid = np.linspace(self.lam_lo, self.lam_hi, 401)
        n_t = self.base.shape[0]
        self.c_lo, self.c_hi = np.zeros(n_t), np.ones(n_t)
        self.g_lo, self.g_hi = np.zeros(n_t), np.ones(n_t)
        for t in range(1, n_t):
            pd = (1.0 + _h(grid)) * self.base[t]
            n = pd - self.renew[t]
            c = (self.utility_v1(pd) - grid[:, None] * pd).sum(axis=1)
            self.c_lo[t], self.c_hi[t] = c.min(), c.max()
            p3 = np.maximum(n[:, 2], 0.0)
            p_lo = np.maximum(n[:, :2] - self.ramp, 0.0).sum(axis=1) + p3
            p_hi = (n[:, :2] + self.ramp).sum(axis=1) + p3

            def g(p: np.ndarray) -> np.ndarray:
                return grid * p - beta * p * p

            self.g_hi[t] = g(np.clip(grid / (2 * beta), p_lo, p_hi)).max()
            self.g_lo[t] = np.minimum(g(p_lo), g(p_hi)).min()

    def _observe_v1(self, ids: np.ndarray) -> np.ndarray:
        t = self.t[ids]
        parts = [
            (t / self.T)[:, None],
            ((self.lam[ids] - self.lam_lo) / (self.lam_hi - self.lam_lo))[:, None],
            self.pg[ids] / 300.0,
            (self.s[ids] - L_STORE) / (U_STORE - L_STORE),
        ]
        if self.config.forecast_obs:
            nxt = np.minimum(t + 1, self.base.shape[0] - 1)
            parts += [self.base[nxt] / 700.0, self.renew[nxt] / 150.0]
        return np.concatenate(parts, axis=1)

    def _step_v1(self, a: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        a = np.clip(a, -1.0, 1.0)
        t = self.t + 1
        b, v = self.base[t], self.renew[t]
        if self.config.action_mode == "level":
            lam = self.lam_lo + (a[:, 0] + 1.0) / 2.0 * (self.lam_hi - self.lam_lo)
        else:
            lam = np.clip(self.lam + 0.25 * a[:, 0], self.lam_lo, self.lam_hi)
        pd = (1.0 + _h(lam)) * b
        n = pd - v
        s_prev = self.s.copy()
        lo = np.maximum.reduce([L_STORE - s_prev + n[:, :2], n[:, :2] - self.ramp,
                                np.zeros_like(s_prev)])
        hi = np.maximum(lo, np.minimum(U_STORE - s_prev + n[:, :2], n[:, :2] + self.ramp))
        if self.config.action_mode == "level":
            pg12 = lo + (a[:, 1:] + 1.0) / 2.0 * (hi - lo)
        else:
            pg12 = np.clip(self.pg[:, :2] + 0.25 * self.ramp * a[:, 1:], lo, hi)
        self.s = s_prev + pg12 - n[:, :2]
        pg = np.concatenate([pg12, np.maximum(n[:, 2:], 0.0)], axis=1)
        total = pg.sum(axis=1)
        consumer = (self.utility_v1(pd) - lam[:, None] * pd).sum(axis=1)
        grid = lam * total - self.config.beta * total * total
        r1 = np.clip((consumer - self.c_lo[t]) / (self.c_hi[t] - self.c_lo[t]), 0.0, 1.0) / self.T
        r2 = np.clip((grid - self.g_lo[t]) / (self.g_hi[t] - self.g_lo[t]), 0.0, 1.0) / self.T
        span = (U_STORE - L_STORE).sum()
        r3 = (self.s.sum(axis=1) - s_prev.sum(axis=1)) / span
        r3 = r3 + np.where(t == 1, (s_prev.sum(axis=1) - L_STORE.sum()) / span, 0.0)
        self.t, self.lam, self.pg = t, lam, pg
        # copies: reset() writes into self.lam / self.pg in place, an info must not change after
        info = {"price": lam.copy(), "demand": pd, "generation": pg.copy(),
                "storage": self.s.copy(), "consumer_value": consumer, "grid_value": grid}
        return np.stack([r1, r2, r3], axis=1), info

    # --- mmsd-ref ---------------------------------------------------------------------------
    @staticmethod
    def utility_ref(p: np.ndarray) -> np.ndarray:
        """The reference's discontinuous U (eq. 10 as coded): w·p − α p²/2 on [0, w/α], else w/α."""
        cap = OMEGA / ALPHA
        inside = (p >= 0.0) & (p <= cap)
        return np.where(inside, OMEGA * p - ALPHA / 2.0 * p * p, cap)

    def _observe_ref(self, ids: np.ndarray) -> np.ndarray:
        c = self.cum[ids]
        return np.concatenate(
            [c[:, :1] / 66.0, c[:, 1:] / 3600.0, (self.t[ids] / 12.0)[:, None]], axis=1
        )

    def _step_ref(self, a: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        t = self.t + 1
        b, v = self.base[t], self.renew[t]
        x = np.clip((a + 2.5) / 2.5, 0.0, 2.0)
        lam = 1.5 + 2.0 * x[:, 2]  # always inside [1.5, 5.5]: the band penalty is dead code
        pd = (1.0 + _h(lam)) * b
        pg12 = x[:, :2] * (b[:, :2] - v[:, :2])  # levels scaled by net base load
        s_prev = self.s
        s_new = s_prev + pg12 - pd[:, :2] + v[:, :2]
        delta = np.abs(s_new - s_prev)
        pg = np.concatenate([pg12, (pd[:, 2] - v[:, 2])[:, None]], axis=1)
        total = pg.sum(axis=1)
        r = np.stack(
            [
                (self.utility_ref(pd) - lam[:, None] * pd).sum(axis=1),
                lam * total - 0.01 * total * total,
                s_new.sum(axis=1),  # before clipping (quirk 7: summed every step)
            ],
            axis=1,
        )
        excess = np.maximum(0.0, s_new - U_STORE) + np.maximum(0.0, L_STORE - s_new)
        ramp_excess = delta - self.ramp  # fires only beyond the 1-unit tolerance
        for i in range(2):
            for amount, fires in ((excess[:, i], excess[:, i] > 1.0),
                                  (ramp_excess[:, i], ramp_excess[:, i] > 1.0)):
                pen = np.maximum(1.0, amount[:, None] * _REF_PENALTY)
                r -= np.where(fires[:, None], pen, 0.0)
        self.s = np.clip(s_new, L_STORE, U_STORE)
        self.cum += np.concatenate([lam[:, None], pg], axis=1)
        self.t, self.lam, self.pg = t, lam, pg
        obj = np.stack(
            [
                np.maximum(0.0, (20000.0 + r[:, 0]) / 44.4) / 450.0,
                np.maximum(0.0, (20000.0 + r[:, 1]) / 44.4) / 450.0,
                r[:, 2] / 450.0,
            ],
            axis=1,
        )
        info = {
            "fail": np.stack([self.s[:, 0], self.s[:, 1], lam], axis=1),
            "time": t.copy(),
            "origin": np.stack([total, lam * total - 0.01 * total * total], axis=1),
            "storage": self.s.copy(),
        }
        return obj, info

    # --- shared -----------------------------------------------------------------------------
    def reset(self, ids: np.ndarray, rngs: list[np.random.Generator]) -> np.ndarray:
        """Reset copies ``ids``, drawing s(0) from ``rngs[i]`` where the preset is random."""
        self.t[ids] = 0
        self.lam[ids] = LAMBDA_RESET
        self.pg[ids] = PG_RESET
        ref = self.config.preset == "mmsd-ref"
        for i in ids:
            if ref:  # s1 = 125 + U(0, 25), s2 = 100 + U(0, 20)
                self.s[i] = L_STORE + rngs[i].random(2) * np.array([25.0, 20.0])
            elif self.config.random_initial_storage:
                self.s[i] = L_STORE + rngs[i].random(2) * 0.1 * (U_STORE - L_STORE)
            else:
                self.s[i] = L_STORE
        self.cum[ids] = np.array([3.0, 150.0, 150.0, 150.0])
        self.s0[ids] = self.s[ids]
        return self.observe(ids)

    def observe(self, ids: np.ndarray) -> np.ndarray:
        if self.config.preset == "mmsd-ref":
            return self._observe_ref(ids)
        return self._observe_v1(ids)

    def step(self, a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict]:
        """Step every copy; returns obs (B, obs_dim), objectives (B, 3), terminated, info.

        ``info["terminal_storage"]`` is S(T) = Σ_j s_j(T) for the copies that terminated on this
        step and NaN for the others (the batched env's ``last_info``); :class:`MMSDEnv` reports it
        only on its terminal step.
        """
        if self.config.preset == "mmsd-ref":
            obj, info = self._step_ref(a)
        else:
            obj, info = self._step_v1(a)
        terminated = self.t >= self.T
        info["terminal_storage"] = np.where(terminated, self.s.sum(axis=1), np.nan)
        return self.observe(np.arange(self.num_envs)), obj, terminated, info


def _config_for(task_id: str, preset: str | None, overrides: dict[str, Any]) -> MMSDConfig:
    spec = task_spec(task_id)
    if spec.kind != "mmsd":
        raise UnknownTaskError(f"{task_id!r} is not an MMSD task")
    name = preset or ("mmsd-ref" if task_id == "MMSD-ref-v1" else "mmsd-v1")
    if name not in PRESETS:
        raise UnknownTaskError(f"unknown MMSD preset {name!r}; known presets: {', '.join(PRESETS)}")
    unknown = set(overrides) - set(MMSDConfig.__dataclass_fields__) - {"preset"}
    if unknown:
        raise TypeError(f"unknown MMSD option(s): {', '.join(sorted(unknown))}")
    return replace(PRESETS[name], **overrides)


class MMSDEnv(gym.Env):
    """One MMSD copy as a gymnasium env (objective vector as reward, ``info['obj']`` too).

    ``step``'s info holds ``price``, ``demand``, ``generation``, ``storage`` and ``obj`` on every
    step (mmsd-ref adds its own entries) and ``terminal_storage`` (S(T), kW) only on the step that
    terminates the episode: every value is finite, so the env passes gymnasium's ``check_env``.

    Args:
        task_id: ``"MMSD-v1"`` or ``"MMSD-ref-v1"``.
        preset: overrides the task's preset (``"mmsd-v1"`` or ``"mmsd-ref"``).
        **options: fields of :class:`MMSDConfig` (horizon, action_mode, ...).
    """

    metadata = {"render_modes": []}

    def __init__(self, task_id: str = "MMSD-v1", preset: str | None = None, **options: Any):
        self.config = _config_for(task_id, preset, options)
        self.task = task_spec(task_id)
        self.core = MMSDCore(self.config, 1)
        ref = self.config.preset == "mmsd-ref"
        bound = np.inf if ref else 1.0
        self.action_space = spaces.Box(-bound, bound, shape=(3,), dtype=np.float64)
        self.observation_space = spaces.Box(
            -np.inf, np.inf, shape=(self.config.obs_dim,), dtype=np.float64
        )
        self.reward_space = spaces.Box(
            np.array(self.task.reward_low), np.array(self.task.reward_high), dtype=np.float64
        )
        self.reward_dim = 3

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        obs = self.core.reset(np.array([0]), [self.np_random])
        return obs[0], {"storage": self.core.s[0].copy()}

    def step(self, action: np.ndarray):
        a = check_actions(action, (3,), self.task.task_id)[None]
        obs, obj, terminated, info = self.core.step(a)
        out = {k: np.asarray(v)[0].copy() for k, v in info.items()}
        if not terminated[0]:
            del out["terminal_storage"]  # NaN before the end; NaN ≠ NaN breaks info comparisons
        out["obj"] = obj[0].copy()
        return obs[0], obj[0], bool(terminated[0]), False, out


class BatchedMMSDEnv(BatchedEnv):
    """B copies of MMSD in one vectorised numpy core (no physics engine involved)."""

    def __init__(
        self, task_id: str, num_envs: int, seed: int = 0, preset: str | None = None,
        **options: Any,
    ) -> None:
        config = _config_for(task_id, preset, options)
        super().__init__(task_spec(task_id), num_envs, seed)
        self.config = config
        self.core = MMSDCore(config, self.num_envs)
        self.obs_dim = config.obs_dim
        self.horizon = config.horizon  # episodes terminate at t = T
        if config.preset == "mmsd-v1":
            self.action_low, self.action_high = -np.ones(3), np.ones(3)
        self.last_info: dict[str, np.ndarray] = {}

    def _reset_copies(self, ids: np.ndarray) -> np.ndarray:
        return self.core.reset(ids, self._rngs)

    def _advance(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        obs, obj, terminated, self.last_info = self.core.step(actions)
        return obs, obj, terminated
