"""Policy snapshots as text, for run records: the acting part of a ``MOPPO.snapshot`` (actor,
log-std, observation statistics, metadata) as base64 of a compressed ``.npz``.

A record that keeps the policy a decision maker chose (the Go2's tables and Fig. 2) stores it this
way, so that the policy can be rendered or re-evaluated later without rerunning. The critic, the
return statistics and the optimiser state are left out (about 45 kB of text per 64-unit policy).
"""

from __future__ import annotations

import base64
import io
from typing import Any

import numpy as np

__all__ = ["encode_policy", "decode_policy", "ACTING_KEYS"]

# the arrays a deterministic rollout needs (pbmorl.interactive.render.policy_action)
ACTING_KEYS = ("policy/a_w1", "policy/a_b1", "policy/a_w2", "policy/a_b2", "policy/a_w3",
               "policy/a_b3", "policy/log_std", "obs_rms/mean", "obs_rms/var", "obs_rms/count",
               "meta")


def encode_policy(snapshot: dict[str, Any]) -> str:
    """The acting arrays of ``snapshot`` as one ASCII string (lossless)."""
    missing = [k for k in ACTING_KEYS if k not in snapshot]
    if missing:
        raise ValueError(f"not a policy snapshot: missing {', '.join(missing)}")
    buf = io.BytesIO()
    np.savez_compressed(buf, **{k: np.asarray(snapshot[k]) for k in ACTING_KEYS})
    return base64.b64encode(buf.getvalue()).decode("ascii")


def decode_policy(text: str) -> dict[str, np.ndarray]:
    """Inverse of :func:`encode_policy` (no pickle)."""
    try:
        raw = base64.b64decode(text.encode("ascii"), validate=True)
        with np.load(io.BytesIO(raw), allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except (ValueError, OSError) as err:
        raise ValueError(f"not an encoded policy snapshot: {err}") from None
