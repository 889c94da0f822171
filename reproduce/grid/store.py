"""Run records: a run's identity (:class:`RunSpec`) and its stored record (:class:`RecordStore`).

A run is identified by a :class:`RunSpec` (algorithm, task, preference, seed, budget name and its
env steps B, config, protocol) and stored at :meth:`RunSpec.record_path`,
``results/runs/<budget>/<algorithm>/<task>/<preference>_s<seed>_<config hash>.json`` (the
``paper`` protocol; ``<budget>-equal-compute`` for the other,
:func:`reproduce.grid.budgets.folder_name`): the :class:`~pbmorl.core.interface.RunResult` JSON with
the spec itself in ``extra["run_spec"]``, its hash in ``extra["run_spec_hash"]`` and the machine
it was made on in ``extra["machine"]`` (:mod:`reproduce.grid.machine`; not part of its identity).

- **Cache.** A valid record is a finished run and is not rerun. A record that does not parse, has
  another format, or whose identity or stored spec differs from the spec (e.g. the budget's env
  steps changed) counts as missing: it is rerun, with a warning naming the file.
- **Checksums.** A record carries ``checksum``, the sha256 of its canonical JSON without that
  field; a record whose content does not match it (edited by hand, corrupted) or that has none
  counts as missing and is rerun, with a warning naming the file, like a torn one.
- **Atomic writes.** A record is written to ``.<name>.tmp-<host>-<pid>`` beside it, then renamed.
- **Locks.** Before a run starts, its driver creates ``<record>.lock`` with ``O_CREAT | O_EXCL``
  (host and pid inside) and removes it after the record is written, so two processes never write
  the same record. A lock of a dead process on this host is stale and is broken. A lock of a live
  process (or of another host: never broken, remove it by hand) is respected (what the grid then
  does: :func:`reproduce.grid.runner.run_grid`'s ``locked``).
- **EP policies.** Where a run kept the policies of its EP (:attr:`RunResult.policies`,
  :mod:`pbmorl.core.recording`), :meth:`RecordStore.save` also writes ``<record>.policies.npz``
  beside the record (``X.json`` → ``X.policies.npz``; :func:`policies_path`), before the record
  and atomically like it (``.<name>.tmp-<host>-<pid>``, then a rename): an ``np.savez`` file,
  loadable with ``allow_pickle=False``, holding ``format``, ``record_checksum`` (the record's
  ``checksum``, so a policies file left from another run is recognised), ``members`` (the EP
  indices with a policy) and, for every such EP member i (its index in ``ep_objectives``),
  ``ep<i>/objectives`` and its policy's arrays as ``ep<i>/<key>``. A run that kept none leaves no
  such file (a stale one is removed). Policies are optional: :meth:`RecordStore.load` never reads
  them; :func:`load_policies` and :meth:`RecordStore.load_policies` do.
- **Checkpoints.** A run's in-run checkpoint is not beside its record but in a cache folder
  outside the work tree (:mod:`reproduce.grid.checkpoint_cache`), so it outlives a work tree laid
  anew; :meth:`RecordStore.save` removes it (and its progress file and note) with the record
  written.
"""

from __future__ import annotations

import glob
import hashlib
import json
import os
import re
import socket
import time
import warnings
from dataclasses import asdict, dataclass, field, fields
from typing import Any

from pbmorl.core.atomic import atomic_write
from pbmorl.core.interface import RESULT_FORMAT, RunResult
from reproduce.grid.budgets import check_protocol, folder_name, protocol_budget
from reproduce.grid.checkpoint_cache import checkpoint_file, checkpoint_root, note_path
from reproduce.grid.checksum import content_checksum
from reproduce.grid.policy_files import (
    POLICIES_FORMAT,
    StoredPolicies,
    load_policies,
    policies_path,
    write_policies,
)

__all__ = ["RECORD_ROOT", "RunSpec", "RecordStore", "content_checksum", "POLICIES_FORMAT",
           "StoredPolicies", "policies_path", "write_policies", "load_policies"]

RECORD_ROOT = os.path.join("results", "runs")
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._+()-]*$")  # safe as one path component
_STALE_UNREADABLE_S = 60.0  # an unreadable lock file older than this is stale


def _canonical(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def _sha(obj: Any) -> str:
    return hashlib.sha256(_canonical(obj).encode()).hexdigest()


@dataclass(frozen=True)
class RunSpec:
    """One run of the grid.

    Attributes:
        algorithm: a :data:`reproduce.grid.registry.ALGORITHMS` name, e.g. ``"PBMORL"``.
        task_id: an ``envs.TASKS`` id, e.g. ``"MO-Swimmer-v2"``.
        preference: ``"f1"``..``"f3"`` (the simulated DM) or ``"none"`` (a-posteriori methods).
        seed: the run's seed.
        budget: the budget's name (e.g. ``"smoke"``), a folder of ``results/runs``.
        env_steps: the training budget B: env steps per policy trained in parallel under the
            ``paper`` protocol, of all policies together under ``equal-compute``.
        config: the algorithm's config as plain JSON data (stored canonicalised).
        protocol: ``"paper"`` or ``"equal-compute"`` (:mod:`reproduce.grid.budgets`).
    """

    algorithm: str
    task_id: str
    preference: str
    seed: int
    budget: str
    env_steps: int
    config: dict[str, Any] = field(default_factory=dict)
    protocol: str = "paper"

    def __post_init__(self) -> None:
        check_protocol(self.protocol)
        for name in ("algorithm", "task_id", "preference", "budget"):
            value = getattr(self, name)
            if not isinstance(value, str) or not _NAME.match(value):
                raise ValueError(f"RunSpec.{name} must be a plain name, got {value!r}")
        for name, low in (("seed", 0), ("env_steps", 1)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ValueError(f"RunSpec.{name} must be an int >= {low}, got {value!r}")
        if not isinstance(self.config, dict):
            raise TypeError(f"RunSpec.config must be a dict, got {type(self.config).__name__}")
        try:
            canonical = json.loads(_canonical(self.config))
        except (TypeError, ValueError) as err:
            raise TypeError(f"RunSpec.config must be plain JSON data: {err}") from None
        object.__setattr__(self, "config", canonical)
        object.__setattr__(self, "_sha", _sha(self.to_dict()))

    def __hash__(self) -> int:
        return hash(self._sha)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> RunSpec:
        return cls(**{f.name: d[f.name] for f in fields(cls)})

    @property
    def config_hash(self) -> str:
        """12 hex digits of the sha256 of the canonical JSON of ``config``."""
        return _sha(self.config)[:12]

    @property
    def spec_hash(self) -> str:
        """The sha256 (hex) of the canonical JSON of the whole spec."""
        return str(self._sha)  # type: ignore[attr-defined]

    @property
    def run_budget(self):
        """The :class:`~pbmorl.core.interface.Budget` the run gets (B read by its protocol)."""
        return protocol_budget(self.env_steps, self.protocol)

    @property
    def total_env_steps(self) -> int:
        """Training env steps the run spends in all: B × K under ``paper`` (K its parallel
        policies, :func:`reproduce.grid.registry.parallel_policies`), B under ``equal-compute``."""
        from reproduce.grid.registry import parallel_policies  # the registry imports the algorithms
        k = parallel_policies(self.algorithm, self.task_id, self.config)
        return self.run_budget.total(k)

    def record_path(self, root: str | os.PathLike = RECORD_ROOT) -> str:
        return os.path.join(os.fspath(root), folder_name(self.budget, self.protocol),
                            self.algorithm, self.task_id,
                            f"{self.preference}_s{self.seed}_{self.config_hash}.json")

    def label(self) -> str:
        return (f"{self.algorithm} {self.task_id} {self.preference} seed {self.seed} "
                f"({folder_name(self.budget, self.protocol)})")


# ---------------------------------------------------------------------------- records and locks
def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:  # a zombie (killed, not yet reaped) is dead too
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return True


class RecordStore:
    """Records under ``root``: validated loads, atomic saves, exclusive per-record locks; the
    runs' in-run checkpoints under ``checkpoints`` (None: the cache folder of
    :func:`reproduce.grid.checkpoint_cache.checkpoint_root`, outside the work tree)."""

    def __init__(self, root: str | os.PathLike = RECORD_ROOT,
                 checkpoints: str | os.PathLike | None = None) -> None:
        self.root = os.fspath(root)
        self.checkpoints = checkpoint_root(checkpoints)
        self.host, self.pid = socket.gethostname(), os.getpid()

    def path(self, spec: RunSpec) -> str:
        return spec.record_path(self.root)

    def checkpoint_path(self, spec: RunSpec) -> str:
        """Where ``spec``'s in-run checkpoint lives while it runs: in the checkpoint folder,
        named like its record (:func:`reproduce.grid.checkpoint_cache.checkpoint_file`)."""
        return checkpoint_file(self.checkpoints, spec)

    @staticmethod
    def problem(spec: RunSpec, record: dict[str, Any]) -> str | None:
        """Why ``record`` (parsed JSON) is not ``spec``'s finished run; None if it is."""
        if not isinstance(record, dict) or record.get("format") != RESULT_FORMAT:
            return f"not a {RESULT_FORMAT} record"
        if "checksum" not in record:
            return "no content checksum"
        if record["checksum"] != content_checksum(record):
            return "content does not match its checksum (edited or corrupted)"
        try:
            result = RunResult.from_dict(record)
        except (KeyError, TypeError, ValueError, IndexError) as err:
            return f"malformed record ({type(err).__name__}: {err})"
        if (result.algorithm, result.task_id, result.seed) != (spec.algorithm, spec.task_id,
                                                                spec.seed):
            return (f"record is {result.algorithm} {result.task_id} seed {result.seed}, the spec "
                    f"{spec.algorithm} {spec.task_id} seed {spec.seed}")
        if result.budget != spec.run_budget:
            return (f"record budget {result.budget}, the spec's {spec.run_budget} "
                    f"({spec.protocol} protocol)")
        if result.status not in ("ok", "diverged"):
            return f"record status {result.status!r} is not final"
        stored = result.extra.get("run_spec")
        if stored != spec.to_dict() or result.extra.get("run_spec_hash") != spec.spec_hash:
            return f"stored run spec {stored!r} differs from the spec"
        return None

    def load(self, spec: RunSpec, warn: bool = True) -> RunResult | None:
        """``spec``'s finished run, or None if there is no valid record (warning if invalid)."""
        path = self.path(spec)
        try:
            with open(path) as fh:
                record = json.load(fh)
        except FileNotFoundError:
            return None
        except (OSError, ValueError) as err:
            reason = f"unreadable ({type(err).__name__}: {err})"
        else:
            reason = self.problem(spec, record)
            if reason is None:
                return RunResult.from_dict(record)
        if warn:
            warnings.warn(f"invalid run record {path}: {reason}; it will be rerun",
                          RuntimeWarning, stacklevel=2)
        return None

    def _temps(self, spec: RunSpec) -> list[str]:
        out = []
        for path in (self.path(spec), self.policies_path(spec)):
            folder, name = os.path.split(path)
            out += glob.glob(os.path.join(glob.escape(folder), f".{glob.escape(name)}.tmp-*"))
        return out

    def policies_path(self, spec: RunSpec) -> str:
        """Where ``spec``'s EP policies are kept (:func:`policies_path` of its record)."""
        return policies_path(self.path(spec))

    def load_policies(self, spec: RunSpec, members: list[int] | None = None
                      ) -> StoredPolicies | None:
        """``spec``'s EP policies (:func:`load_policies`), or None if it has no policies file."""
        try:
            return load_policies(self.policies_path(spec), members)
        except FileNotFoundError:
            return None

    def save(self, spec: RunSpec, result: RunResult) -> None:
        """Write ``result`` as ``spec``'s record atomically (the caller holds the lock), after
        its EP policies where it kept them (module docstring)."""
        path = self.path(spec)
        folder, name = os.path.split(path)
        os.makedirs(folder, exist_ok=True)
        record = result.to_dict()
        record["checksum"] = content_checksum(record)
        self._save_policies(spec, result, record["checksum"])
        atomic_write(path, lambda fh: fh.write(json.dumps(record)),
                     tmp=os.path.join(folder, f".{name}.tmp-{self.host}-{self.pid}"))
        ckpt = self.checkpoint_path(spec)
        for done_with in (ckpt, ckpt + ".progress", note_path(ckpt)):
            with _ignore_missing():  # the run is finished: its checkpoint has served
                os.unlink(done_with)

    def _save_policies(self, spec: RunSpec, result: RunResult, checksum: str) -> None:
        path = self.policies_path(spec)
        folder, name = os.path.split(path)
        tmp = os.path.join(folder, f".{name}.tmp-{self.host}-{self.pid}")
        if not write_policies(path, result, checksum, tmp):
            with _ignore_missing():  # another run's: never paired with this record
                os.unlink(path)

    def _create(self, path: str) -> bool:
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            return False
        with os.fdopen(fd, "w") as fh:
            json.dump({"host": self.host, "pid": self.pid, "time": time.time()}, fh)
        return True

    def holder(self, path: str) -> dict[str, Any] | None:
        """The content of a lock file (host, pid, time); None if absent or unreadable."""
        try:
            with open(path) as fh:
                d = json.load(fh)
            return d if isinstance(d, dict) and {"host", "pid"} <= set(d) else None
        except (OSError, ValueError):
            return None

    def _stale(self, path: str, holder: dict[str, Any] | None) -> bool:
        if holder is None:
            try:
                return time.time() - os.path.getmtime(path) > _STALE_UNREADABLE_S
            except FileNotFoundError:
                return False
        return holder["host"] == self.host and not _pid_alive(int(holder["pid"]))

    def _break(self, path: str, holder: dict[str, Any] | None) -> None:
        """Remove a stale lock; a guard file keeps two breakers from removing a fresh lock."""
        guard = path + ".break"
        if not self._create(guard):
            if self._stale(guard, self.holder(guard)):
                with _ignore_missing():
                    os.unlink(guard)
            return
        try:
            if self.holder(path) == holder:
                warnings.warn(f"breaking stale lock {path} ({holder})", RuntimeWarning,
                              stacklevel=3)
                with _ignore_missing():
                    os.unlink(path)
        finally:
            os.unlink(guard)

    def lock(self, spec: RunSpec) -> bool:
        """Take ``spec``'s lock (breaking a stale one); False if a live process holds it. The
        holder clears leftover temporary files of the record."""
        path = self.path(spec) + ".lock"
        os.makedirs(os.path.dirname(path), exist_ok=True)
        for _ in range(3):
            if self._create(path):
                for tmp in self._temps(spec):
                    with _ignore_missing():
                        os.unlink(tmp)
                return True
            holder = self.holder(path)
            if not self._stale(path, holder):
                return False
            self._break(path, holder)
        return False

    def held(self, spec: RunSpec) -> bool:
        """Whether a live process (or another host) holds ``spec``'s lock."""
        return self.lock_live(self.path(spec) + ".lock")

    def lock_live(self, path: str) -> bool:
        """Whether the lock file ``path`` is held by a live process (or another host)."""
        return os.path.exists(path) and not self._stale(path, self.holder(path))

    def unlock(self, spec: RunSpec) -> None:
        with _ignore_missing():
            os.unlink(self.path(spec) + ".lock")

    def tidy(self, spec: RunSpec) -> None:
        """Clear a stale lock or leftover temporary files beside a finished record."""
        if (os.path.exists(self.path(spec) + ".lock") or self._temps(spec)) and self.lock(spec):
            self.unlock(spec)


class _ignore_missing:
    def __enter__(self) -> None:
        return None

    def __exit__(self, kind: type | None, *_: Any) -> bool:
        return kind is not None and issubclass(kind, FileNotFoundError)
