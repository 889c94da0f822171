"""Where a MOPPO iteration spends its wall time: an optional profile by phase.

:func:`attach_profile` wraps, on one trainer instance only, the methods that make up an iteration
with timers (``time.perf_counter``); a trainer without it runs the unwrapped methods, so the
profile costs nothing when off. Times are exclusive: a phase entered inside another pauses the
outer one, so the phases sum to the profiled wall time. ``evaluation`` absorbs everything inside
it (its physics and inference included), so that the share of the evaluation protocol reads as
one figure.

Phases (:data:`PHASES`):

- ``physics``: MuJoCo's batched calls (``step``, ``forward``, ``reset`` of ``mujoco.batch``).
- ``kernels``: the task's observation, objective and action kernels (``envs.kernels``).
- ``env``: the rest of the simulator's ``step()`` (action checks, episode bookkeeping,
  auto-reset draws).
- ``inference``: the policies' numpy forward passes in rollouts (actions, values).
- ``normalisation``: observation and return normalisers.
- ``gae``: per-objective GAE, the scalarisation of the advantages and the rollout's conversion to
  per-slot tensors (what :meth:`MOPPO.update` does before PPO).
- ``update``: the PPO epochs (forward, backward, clipping, Adam).
- ``evaluation``: the evaluation protocol after each iteration (everything inside it).
- ``rollout``: the collector's own Python between those calls (buffer writes, episode counts).
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from typing import Any

__all__ = ["PHASES", "PhaseProfile", "attach_profile"]

PHASES = ("physics", "kernels", "env", "inference", "normalisation", "gae", "update",
          "evaluation", "rollout")
_ABSORBING = "evaluation"
_BATCH_CALLS = ("step", "forward", "reset")
_KERNEL_CALLS = ("prepare_action", "step_outputs", "position", "observe", "initial_state")


class PhaseProfile:
    """Exclusive wall-clock seconds per phase, accumulated over the profiled calls.

    Attributes:
        seconds: phase → seconds (every name of :data:`PHASES`).
    """

    def __init__(self) -> None:
        self.seconds: dict[str, float] = dict.fromkeys(PHASES, 0.0)
        self._stack: list[list[Any]] = []  # [phase, start of its current stretch]
        self._undo: list[Callable[[], None]] = []

    def timed(self, phase: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        """``fn`` with its calls charged to ``phase`` (inner phases excepted)."""
        if phase not in self.seconds:
            raise ValueError(f"unknown phase {phase!r}; phases: {', '.join(PHASES)}")

        @functools.wraps(fn)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            stack = self._stack
            if stack and stack[-1][0] == _ABSORBING:
                return fn(*args, **kwargs)
            now = time.perf_counter()
            if stack:  # pause the outer phase
                outer = stack[-1]
                self.seconds[outer[0]] += now - outer[1]
            stack.append([phase, now])
            try:
                return fn(*args, **kwargs)
            finally:
                end = time.perf_counter()
                self.seconds[phase] += end - stack.pop()[1]
                if stack:
                    stack[-1][1] = end
        return wrapper

    def wrap(self, obj: Any, name: str, phase: str) -> None:
        """Replace method ``name`` of the instance ``obj`` by its timed version (undone by
        :meth:`detach`). Objects without it are left as they are."""
        fn = getattr(obj, name, None)
        if fn is None:
            return
        had = name in vars(obj)
        setattr(obj, name, self.timed(phase, fn))
        self._undo.append((lambda: setattr(obj, name, fn)) if had
                          else (lambda: delattr(obj, name)))

    def shares(self) -> dict[str, float]:
        """phase → share of the profiled wall time (sums to 1; all zero before any call)."""
        total = sum(self.seconds.values())
        return {k: (v / total if total > 0 else 0.0) for k, v in self.seconds.items()}

    def detach(self) -> None:
        """Restore every wrapped method (the trainer runs unprofiled again)."""
        while self._undo:
            self._undo.pop()()


class _Proxy:
    """An object whose methods ``calls`` (``"__call__"``: calling it) are charged to ``phase``;
    every other attribute is the object's own."""

    def __init__(self, obj: Any, profile: PhaseProfile, phase: str, calls: tuple[str, ...]
                 ) -> None:
        self._obj = obj
        self._call = profile.timed(phase, obj) if "__call__" in calls else None
        for name in calls:
            if name != "__call__":
                setattr(self, name, profile.timed(phase, getattr(obj, name)))

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        assert self._call is not None
        return self._call(*args, **kwargs)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._obj, name)


def _proxy(profile: PhaseProfile, owner: Any, attr: str, phase: str, calls: tuple[str, ...]
           ) -> None:
    """Put a :class:`_Proxy` of ``owner.attr`` in its place (undone by ``detach``)."""
    obj = getattr(owner, attr, None)
    if obj is None or isinstance(obj, _Proxy):
        return
    setattr(owner, attr, _Proxy(obj, profile, phase, calls))
    profile._undo.append(lambda: setattr(owner, attr, obj))


def _instrument_sim(profile: PhaseProfile, sim: Any) -> None:
    """Physics, kernels and the rest of ``step()`` of one batched simulator."""
    profile.wrap(sim, "step", "env")
    profile.wrap(sim, "reset_copies", "env")
    _proxy(profile, sim, "batch", "physics", _BATCH_CALLS)
    kernel = getattr(sim, "kernel", None)
    for name in _KERNEL_CALLS if kernel is not None else ():
        profile.wrap(kernel, name, "kernels")


def attach_profile(trainer: Any) -> PhaseProfile:
    """Profile ``trainer`` (a :class:`~pbmorl.core.moppo.population.MOPPO`) by phase from now on;
    its numbers are unchanged. Returns the profile; ``profile.detach()`` ends it."""
    p = PhaseProfile()
    p.wrap(trainer, "collect_rollouts", "gae")  # less the collector inside it: GAE
    p.wrap(trainer.collector, "collect", "rollout")
    p.wrap(trainer, "update", "gae")  # less PPO inside it: scalarisation, tensors
    p.wrap(trainer, "ppo_update", "update")
    p.wrap(trainer, "evaluate", "evaluation")
    p.wrap(trainer.policy, "act_np", "inference")
    p.wrap(trainer.policy, "value_np", "inference")
    p.wrap(trainer.obs_norm, "normalize", "normalisation")
    _proxy(p, trainer.collector, "ret_norm", "normalisation", ("__call__",))
    _instrument_sim(p, trainer.collector.sim)
    return p
