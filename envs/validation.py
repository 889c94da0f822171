"""Checks on what callers pass to the simulators: clear errors that name the problem."""

from __future__ import annotations

import numbers

import numpy as np

__all__ = ["check_actions", "check_num_envs"]


def check_num_envs(num_envs: object) -> int:
    """Return ``num_envs`` as an int ≥ 1, or raise naming the bad value."""
    if isinstance(num_envs, bool) or not isinstance(num_envs, numbers.Integral):
        raise TypeError(f"num_envs must be a positive integer, got {num_envs!r}")
    if num_envs < 1:
        raise ValueError(f"num_envs must be >= 1, got {num_envs}")
    return int(num_envs)


def check_actions(actions: object, shape: tuple[int, ...], task_id: str) -> np.ndarray:
    """Validate an action array and return it as a fresh float64 array of ``shape``.

    Raises:
        TypeError: the array is not of a real floating dtype (ints, bools, objects are refused,
            so that a wrongly typed policy output is not silently cast).
        ValueError: the shape is not ``shape``, or an entry is NaN or infinite.
    """
    arr = np.asarray(actions)
    if arr.dtype.kind != "f":
        raise TypeError(
            f"{task_id}: actions must be a floating-point array (float32 or float64), "
            f"got dtype {arr.dtype}"
        )
    if arr.shape != shape:
        raise ValueError(f"{task_id}: actions must have shape {shape}, got {arr.shape}")
    arr = arr.astype(np.float64, copy=True)
    finite = np.isfinite(arr)
    if not finite.all():
        bad = np.argwhere(~finite)
        where = bad[0, 0] if arr.ndim == 2 else int(bad[0, 0])
        what = f"env copy {where}" if arr.ndim == 2 else f"component {where}"
        raise ValueError(
            f"{task_id}: actions contain NaN or inf ({len(bad)} entries, first at {what})"
        )
    return arr
