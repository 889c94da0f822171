"""A record's content checksum: the sha256 of its canonical JSON without its ``checksum`` field.

:class:`reproduce.grid.store.RecordStore` writes and checks it (and re-exports
:func:`content_checksum`); a policies file beside a record carries it
(:func:`reproduce.grid.policy_files.save_run`). It lives apart so both read it without importing
each other."""

from __future__ import annotations

import hashlib
import json
from typing import Any

__all__ = ["content_checksum"]


def content_checksum(record: dict[str, Any]) -> str:
    """The sha256 (hex) of a record's canonical JSON without its ``checksum`` field (non-finite
    floats allowed, as records may hold them)."""
    body = {k: v for k, v in record.items() if k != "checksum"}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()
