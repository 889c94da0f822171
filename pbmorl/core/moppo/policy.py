"""A population of K actor-critics with stacked parameters: one batched forward for all tasks.

Architecture (PGMORL's MOPG, tasks.md §7): separate actor and critic MLPs obs → 64 → 64 (tanh),
orthogonal init with gain √2 and zero bias; critic head Linear(64, m), a vector value with one
output per objective; actor a diagonal Gaussian whose mean is Linear(64, act) (orthogonal, gain 1)
and whose log-std is state-independent, learned, initialised to 0 (std 1, also rsl_rl's
``init_noise_std``). Other widths and depths (rsl_rl's legged robots: 512 → 256 → 128) and ELU
hidden units are options, and so is ``torch.nn.Linear``'s default initialisation (``init="torch"``,
which rsl_rl keeps).

All parameters of all slots live in one flat (K, P) tensor; each layer is a view of it. The
optimiser and gradient clipping then work on one tensor, and rollouts and evaluations run the
same parameters through numpy (no autograd, a fraction of torch's per-call cost on these small
matrices) through views that share the tensor's memory.

Shapes: K slots, n inputs per slot. obs (K, n, obs_dim), actions (K, n, act_dim),
log-probabilities (K, n), values (K, n, m).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import torch

__all__ = ["PolicyPopulation", "Conditioned", "PARAM_NAMES", "param_names", "ACTIVATIONS"]


def param_names(n_hidden: int = 2) -> tuple[str, ...]:
    """The layers' names in the order of the flat parameter, for ``n_hidden`` hidden layers:
    the actor's weights and biases, its log-std, then the critic's."""
    def net(prefix: str) -> list[str]:
        return [f"{prefix}_{kind}{i}" for i in range(1, n_hidden + 2) for kind in ("w", "b")]

    return (*net("a"), "log_std", *net("c"))


PARAM_NAMES = param_names(2)  # PGMORL's network
_LOG_SQRT_2PI = 0.5 * math.log(2 * math.pi)
def _elu(x: np.ndarray) -> np.ndarray:
    """ELU with α = 1 (Clevert et al. 2016), as ``torch.nn.functional.elu``."""
    return np.where(x > 0, x, np.expm1(np.minimum(x, 0)))


ACTIVATIONS = {"tanh": np.tanh, "elu": _elu}  # MOPPOConfig.activation → numpy nonlinearity
# a group of slots' layers (:meth:`PolicyPopulation.layers`): name → (k, ...) view, and under
# "log_std" the slots' slice (that layer is sliced at each use)
Layers = dict[str, Any]


def _orthogonal(fan_in: int, fan_out: int, gain: float, gen: torch.Generator) -> torch.Tensor:
    """An orthogonal (fan_in, fan_out) matrix scaled by ``gain`` (Saxe et al. 2014), float64."""
    a = torch.randn(max(fan_in, fan_out), min(fan_in, fan_out), generator=gen,
                    dtype=torch.float64)
    q, r = torch.linalg.qr(a)
    q = q * torch.sign(torch.diagonal(r))  # the unique, uniformly distributed factor
    return gain * (q if fan_in >= fan_out else q.T)


class PolicyPopulation(torch.nn.Module):
    """K independent Gaussian actor-critics.

    Args:
        K: slots. obs_dim, act_dim: sizes. m: objectives.
        hidden: hidden-layer width (two layers, PGMORL's) or the widths, one per layer.
        generator: torch generator for the initialisation, or one per slot. dtype: parameter
            precision. activation: ``"tanh"`` or ``"elu"``.
    """

    def __init__(self, K: int, obs_dim: int, act_dim: int, m: int, hidden: int | tuple[int, ...],
                 generator: torch.Generator | list[torch.Generator],
                 dtype: torch.dtype = torch.float32, activation: str = "tanh",
                 init: str = "orthogonal") -> None:
        super().__init__()
        self.K, self.obs_dim, self.act_dim, self.m, self.hidden = K, obs_dim, act_dim, m, hidden
        self.widths = (hidden, hidden) if isinstance(hidden, int) else tuple(hidden)
        if activation not in ACTIVATIONS:
            raise ValueError(f"activation must be one of {sorted(ACTIVATIONS)}, "
                             f"got {activation!r}")
        self.activation = activation
        if init not in ("orthogonal", "torch"):
            raise ValueError(f"init must be 'orthogonal' or 'torch', got {init!r}")
        self.init = init
        self.dtype = dtype
        self.n_layers = len(self.widths) + 1  # per network, the head included
        self.param_names = param_names(len(self.widths))
        self.shapes: dict[str, tuple[int, ...]] = {"log_std": (1, act_dim)}
        for prefix, head in (("a", act_dim), ("c", m)):
            sizes = (obs_dim, *self.widths, head)
            for i in range(1, self.n_layers + 1):
                self.shapes[f"{prefix}_w{i}"] = (sizes[i - 1], sizes[i])
                self.shapes[f"{prefix}_b{i}"] = (1, sizes[i])
        self.offsets: dict[str, tuple[int, int]] = {}
        off = 0
        for name in self.param_names:
            size = math.prod(self.shapes[name])
            self.offsets[name] = (off, off + size)
            off += size
        self._sizes = [hi - lo for lo, hi in self.offsets.values()]
        self.flat = torch.nn.Parameter(torch.zeros(K, off, dtype=dtype))
        self._np = self.flat.detach().numpy()  # shares memory with the parameter
        self._views: dict[str, torch.Tensor] = {}
        self._views_key: tuple[int, bool] | None = None
        gens = generator if isinstance(generator, list) else [generator] * K
        for k in range(K):
            self.reinitialize(k, gens[k])

    def __getstate__(self) -> dict:
        """Pickled without the cached layer views (they belong to an autograd graph)."""
        state = dict(super().__getstate__())
        state["_views"], state["_views_key"] = {}, None
        return state

    def __setstate__(self, state: dict) -> None:
        """Unpickled (a checkpoint): the numpy alias of the parameters is made again, since
        pickling copies it apart from ``flat``."""
        state.setdefault("activation", "tanh")  # checkpoints written before the options
        state.setdefault("init", "orthogonal")
        if "param_names" not in state:
            w = state["hidden"]
            state["widths"] = (w, w) if isinstance(w, int) else tuple(w)
            state["n_layers"] = len(state["widths"]) + 1
            state["param_names"] = param_names(len(state["widths"]))
        super().__setstate__(state)
        self._np = self.flat.detach().numpy()

    def view(self, name: str) -> torch.Tensor:
        """Layer ``name`` of all slots as a (K, ...) view of the flat parameter (autograd-aware).

        All layers come from one ``torch.split`` of the flat parameter, made again whenever the
        parameters change in place (an optimiser step) or the grad mode changes: between two
        steps the forward passes share it, and backward assembles the (K, P) gradient with one
        concatenation instead of one zero-padded copy per layer and use (the same values).
        ``log_std`` is the exception: each call gets its own slice, as the log-density and the
        entropy used it before, so that their gradients add in the same order (an entropy bonus
        makes them three terms)."""
        if name == "log_std":
            lo, hi = self.offsets[name]
            return self.flat[:, lo:hi].view(self.K, *self.shapes[name])
        key = (self.flat._version, torch.is_grad_enabled())
        if key != self._views_key:
            parts = torch.split(self.flat, self._sizes, dim=1)
            self._views = {n: p.view(self.K, *self.shapes[n])
                           for n, p in zip(self.param_names, parts, strict=True)}
            self._views_key = key
        return self._views[name]

    def numpy_view(self, name: str) -> np.ndarray:
        """Layer ``name`` as a numpy view of the current parameters (no autograd)."""
        lo, hi = self.offsets[name]
        return self._np[:, lo:hi].reshape(self.K, *self.shapes[name])

    @torch.no_grad()
    def reinitialize(self, k: int, generator: torch.Generator) -> None:
        """Give slot k a fresh random policy (PGMORL's initialisation)."""
        g2 = math.sqrt(2.0)
        self.flat[k] = 0.0
        for prefix, head_gain in (("a", 1.0), ("c", g2)):
            for i in range(1, self.n_layers + 1):
                fi, fo = self.shapes[f"{prefix}_w{i}"]
                lo, hi = self.offsets[f"{prefix}_w{i}"]
                if self.init == "torch":  # torch.nn.Linear's: U(±1/√fan_in), bias too
                    bound = 1.0 / math.sqrt(fi)
                    w = (torch.rand(fi * fo, generator=generator, dtype=torch.float64) * 2 - 1)
                    self.flat[k, lo:hi] = (w * bound).to(self.dtype)
                    blo, bhi = self.offsets[f"{prefix}_b{i}"]
                    b = torch.rand(fo, generator=generator, dtype=torch.float64) * 2 - 1
                    self.flat[k, blo:bhi] = (b * bound).to(self.dtype)
                    continue
                gain = head_gain if i == self.n_layers else g2
                self.flat[k, lo:hi] = _orthogonal(fi, fo, gain, generator).reshape(-1).to(
                    self.dtype)

    # --- torch forward passes (used by the update) ------------------------------------------
    def layers(self, slots: slice) -> Layers:
        """Every layer of slots ``slots`` only, (k, ...) views of the flat parameter from one
        split of its rows (autograd-aware; for an update of a group of slots in its own thread:
        its backward touches no view another thread shares)."""
        parts = torch.split(self.flat[slots], self._sizes, dim=1)
        k = parts[0].shape[0]
        out: Layers = {n: p.view(k, *self.shapes[n])
                       for n, p in zip(self.param_names, parts, strict=True)}
        out["log_std"] = slots  # a slice per use, as in :meth:`view`
        return out

    def _layer(self, name: str, layers: Layers | None) -> torch.Tensor:
        if layers is None:
            return self.view(name)
        if name == "log_std":
            lo, hi = self.offsets[name]
            rows = self.flat[layers["log_std"], lo:hi]
            return rows.view(rows.shape[0], *self.shapes[name])
        return layers[name]

    def _mlp(self, prefix: str, x: torch.Tensor, layers: Layers | None
             ) -> torch.Tensor:
        def v(name: str) -> torch.Tensor:
            return self._layer(f"{prefix}_{name}", layers)

        act = torch.tanh if self.activation == "tanh" else torch.nn.functional.elu
        last = self.n_layers
        for i in range(1, last):
            x = act(torch.baddbmm(v(f"b{i}"), x, v(f"w{i}")))
        return torch.baddbmm(v(f"b{last}"), x, v(f"w{last}"))

    def mean(self, obs: torch.Tensor, layers: Layers | None = None
             ) -> torch.Tensor:
        """Actor mean (K, n, act): the deterministic action of the evaluation protocol
        (``layers``: of a group of slots, :meth:`layers`; obs then (k, n, obs_dim))."""
        return self._mlp("a", obs, layers)

    def value(self, obs: torch.Tensor, layers: Layers | None = None
              ) -> torch.Tensor:
        """Vector value (K, n, m), in the units of the normalised rewards."""
        return self._mlp("c", obs, layers)

    def log_prob(self, mean: torch.Tensor, actions: torch.Tensor,
                 layers: Layers | None = None) -> torch.Tensor:
        """Diagonal-Gaussian log density of ``actions`` (K, n, act) → (K, n)."""
        log_std = self._layer("log_std", layers)
        z = (actions - mean) / log_std.exp()
        return (-0.5 * z * z - log_std - _LOG_SQRT_2PI).sum(-1)

    def entropy(self, layers: Layers | None = None) -> torch.Tensor:
        """(K,) entropy of each slot's Gaussian (state-independent)."""
        return (self._layer("log_std", layers)[:, 0] + 0.5 + _LOG_SQRT_2PI).sum(-1)

    # --- numpy forward passes (rollouts and evaluation) -------------------------------------
    def _mlp_np(self, prefix: str, x: np.ndarray) -> np.ndarray:
        v = self.numpy_view
        act = ACTIVATIONS[self.activation]
        last = self.n_layers
        for i in range(1, last):
            x = act(x @ v(f"{prefix}_w{i}") + v(f"{prefix}_b{i}"))
        return x @ v(f"{prefix}_w{last}") + v(f"{prefix}_b{last}")

    def mean_np(self, obs: np.ndarray) -> np.ndarray:
        """:meth:`mean` in numpy, in the parameters' precision."""
        return self._mlp_np("a", obs.astype(self._np.dtype, copy=False))

    def value_np(self, obs: np.ndarray) -> np.ndarray:
        """:meth:`value` in numpy."""
        return self._mlp_np("c", obs.astype(self._np.dtype, copy=False))

    def act_np(self, obs: np.ndarray, rng: np.random.Generator
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Sample actions: (actions (K, n, act), log-probs (K, n), values (K, n, m))."""
        x = obs.astype(self._np.dtype, copy=False)
        mean = self._mlp_np("a", x)
        log_std = self.numpy_view("log_std")
        noise = rng.standard_normal(mean.shape, dtype=self._np.dtype)
        actions = mean + noise * np.exp(log_std)
        log_prob = (-0.5 * noise * noise - log_std - _LOG_SQRT_2PI).sum(-1)
        return actions, log_prob, self._mlp_np("c", x)

    # --- slots ------------------------------------------------------------------------------
    @torch.no_grad()
    def copy_slot(self, src: int, dst: int) -> None:
        self.flat[dst] = self.flat[src]

    def slot_state(self, k: int) -> dict[str, np.ndarray]:
        """Slot k's parameters as float64 numpy arrays (no slot axis)."""
        return {name: self.numpy_view(name)[k].astype(np.float64) for name in self.param_names}

    @torch.no_grad()
    def load_slot_state(self, k: int, state: dict[str, np.ndarray]) -> None:
        for name in self.param_names:
            arr = np.asarray(state[name])
            if arr.shape != self.shapes[name]:
                raise ValueError(f"parameter {name}: expected shape {self.shapes[name]}, "
                                 f"got {arr.shape}")
            lo, hi = self.offsets[name]
            self.flat[k, lo:hi] = torch.as_tensor(arr.reshape(-1), dtype=self.dtype)


class Conditioned:
    """A population whose networks also read a conditioning input c (e.g. a preference w):
    the input of slot k's copy i is [normalised obs, c_ki]. Offers the numpy passes the rollout
    collector and the evaluator call, so they run a conditioned population unchanged.

    Args:
        policy: a population built with input size obs_dim + c_dim.
        condition: (K, n, c_dim) or (K, 1, c_dim), broadcast over each slot's inputs.
    """

    def __init__(self, policy: PolicyPopulation, condition: np.ndarray) -> None:
        self.policy = policy
        self.condition = np.asarray(condition)
        if self.condition.ndim != 3 or self.condition.shape[0] != policy.K:
            raise ValueError(f"condition must be (K={policy.K}, n, c_dim), "
                             f"got {self.condition.shape}")

    def inputs(self, obs: np.ndarray) -> np.ndarray:
        """(…, K, n, obs_dim) observations → (…, K, n, obs_dim + c_dim) network inputs."""
        c = np.broadcast_to(self.condition.astype(obs.dtype, copy=False),
                            obs.shape[:-1] + self.condition.shape[-1:])
        x = np.concatenate([obs, c], axis=-1)
        if x.shape[-1] != self.policy.obs_dim:
            raise ValueError(f"inputs have {x.shape[-1]} features, the population reads "
                             f"{self.policy.obs_dim}")
        return x

    def numpy_view(self, name: str) -> np.ndarray:
        return self.policy.numpy_view(name)

    def mean_np(self, obs: np.ndarray) -> np.ndarray:
        return self.policy.mean_np(self.inputs(obs))

    def value_np(self, obs: np.ndarray) -> np.ndarray:
        return self.policy.value_np(self.inputs(obs))

    def act_np(self, obs: np.ndarray, rng: np.random.Generator
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.policy.act_np(self.inputs(obs), rng)
