"""The browser command's options checked before a session is touched: ``--config`` parsed and
type-checked field by field, ``--budget`` checked against PBMORL's plan, the default session
folder.

Every problem is one line (:class:`OptionError`) naming the option or field and what it expects,
so ``python -m pbmorl.interactive`` can print it and exit with status 2 before it writes a file
or prints a URL.
"""

from __future__ import annotations

import dataclasses
import json
import os
import types
import typing
from typing import Any, Literal, Union

__all__ = ["OptionError", "parse_config", "check_fields", "default_session_dir",
           "stored_args", "check_plan"]

EXAMPLE = '\'{"n_queries": 4, "moppo": {"num_steps": 256}}\''


class OptionError(ValueError):
    """An option the command refuses, in one line."""


def _json_type(value: Any) -> str:
    """The JSON name of a decoded value's type (``true`` is a boolean, not a number)."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, (int, float)):
        return "a number"
    if isinstance(value, str):
        return "a string"
    return "a list" if isinstance(value, list) else "an object"


def _describe(tp: Any) -> str:
    """What a field of annotation ``tp`` accepts, in JSON words."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (Union, types.UnionType):
        return " or ".join(_describe(a) for a in args)
    if origin is Literal:
        return "one of " + ", ".join(json.dumps(a) for a in args)
    if origin is tuple or tp is tuple:
        return "a list of integers"
    if origin is dict or tp is dict:
        return "a JSON object"
    return {type(None): "null", bool: "true or false", int: "an integer", float: "a number",
            str: "a string"}.get(tp, getattr(tp, "__name__", str(tp)))


def _matches(value: Any, tp: Any) -> bool:
    """Whether the JSON value ``value`` fits annotation ``tp`` (bool is not a number)."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if tp is Any:
        return True
    if origin in (Union, types.UnionType):
        return any(_matches(value, a) for a in args)
    if origin is Literal:
        return value in args and type(value) in {type(a) for a in args}
    if origin is tuple or tp is tuple:
        return isinstance(value, list) and all(_matches(v, int) for v in value)
    if origin is dict or tp is dict:
        return isinstance(value, dict)
    if tp is type(None):
        return value is None
    if tp is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if tp is int:
        return isinstance(value, int) and not isinstance(value, bool)
    return isinstance(value, tp)


def check_fields(cls: type, values: dict[str, Any], prefix: str = "") -> None:
    """Check each known field of dataclass ``cls`` in ``values`` (JSON data) against its
    annotation, nested dataclasses (e.g. ``moppo``) as JSON objects of their own fields.
    Unknown fields are left to the config's own ``from_dict``, which names them.

    Raises:
        OptionError: ``--config field moppo must be a JSON object of MOPPOConfig fields, got a
            number (1)``, and the like.
    """
    hints = typing.get_type_hints(cls)
    for name, value in values.items():
        if name not in hints:
            continue
        tp, where = hints[name], f"{prefix}{name}"
        if dataclasses.is_dataclass(tp):
            if not isinstance(value, dict):
                raise OptionError(f"--config field {where} must be a JSON object of "
                                  f"{tp.__name__} fields, got {_json_type(value)} "
                                  f"({json.dumps(value)})")
            check_fields(tp, value, f"{where}.")
        elif not _matches(value, tp):
            raise OptionError(f"--config field {where} must be {_describe(tp)}, got "
                              f"{_json_type(value)} ({json.dumps(value)})")


def parse_config(text: str, config_class: type) -> dict[str, Any]:
    """``--config``'s JSON as a dict of ``config_class``'s fields, type-checked.

    Raises:
        OptionError: not JSON, not an object, or a field of the wrong type.
    """
    try:
        config = json.loads(text)
    except json.JSONDecodeError as err:
        raise OptionError(f"--config is not JSON ({err.msg} at character {err.pos}); write "
                          f"an object with double-quoted field names, e.g. {EXAMPLE}") from None
    if not isinstance(config, dict):
        raise OptionError(f"--config must be a JSON object of {config_class.__name__} fields, "
                          f"got {_json_type(config)}; e.g. {EXAMPLE}")
    check_fields(config_class, config)
    return config


def default_session_dir() -> str:
    """Where a session goes without ``--session``: ``$XDG_DATA_HOME/pbmorl-suite/sessions/
    default`` (``~/.local/share/...`` without XDG_DATA_HOME), outside any work tree."""
    data = os.environ.get("XDG_DATA_HOME") or os.path.join(os.path.expanduser("~"), ".local",
                                                           "share")
    return os.path.join(data, "pbmorl-suite", "sessions", "default")


def stored_args(session_dir: str) -> dict[str, Any]:
    """The arguments a session folder's ``run.json`` holds ({} if none or unreadable: the
    session itself then reports it)."""
    try:
        with open(os.path.join(session_dir, "run.json"), encoding="utf-8") as f:
            stored = json.load(f)
    except (OSError, ValueError):
        return {}
    return stored if isinstance(stored, dict) else {}


def check_plan(task_id: str, budget: int, config: dict[str, Any] | None) -> None:
    """Refuse a budget PBMORL cannot spend on ``task_id`` (no round after seeding, more queries
    in a round than policies) before anything is trained or written.

    Raises:
        OptionError: the plan's reason, with what to change.
    """
    from pbmorl.algorithm import check_budget
    from pbmorl.core.interface import Budget

    try:
        check_budget(task_id, Budget(int(budget)), config)
    except ValueError as err:
        raise OptionError(f"--budget {budget}: {err}") from None
