"""Scenario files: the limits on what is read, TOML reading, and setting a field by its dotted path."""

from __future__ import annotations

import re
import sys
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from ..._files import read_regular
from ...definitions import actuators as _act
from ...errors import ScenarioError

#: Largest scenario, sweep or tune file read [bytes] (real files are a few kB).
MAX_FILE_BYTES = 4 * 2**20



#: Deepest nesting of tables and arrays in such a document (the schemas need 5).
MAX_DEPTH = 32



#: Most steps horizon / dt of one run.
MAX_STEPS = 50_000_000



#: Most constant segments of a random deadzone profile over the horizon.
MAX_SEGMENTS = 1_000_000



def _drop_none(d):
    if isinstance(d, dict):
        return {k: _drop_none(v) for k, v in d.items() if v is not None}
    if isinstance(d, list):
        return [_drop_none(v) for v in d]
    return d



def read_toml(path: str | Path, what: str, error: type[ScenarioError] = ScenarioError) -> dict:
    """The TOML file ``path`` as a dict; an unreadable or invalid file raises ``error``
    with a message that starts with ``what`` (e.g. "sweep file") and the path.

    Only a regular file of at most :data:`MAX_FILE_BYTES` is read (a folder, a device
    such as ``/dev/zero`` or a FIFO is refused without blocking), and its tables and
    arrays may nest at most :data:`MAX_DEPTH` deep.
    """
    raw = read_regular(path, what, MAX_FILE_BYTES, "a TOML file", "; not a scenario, sweep or tune file", error)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise error(f"{what} {path}: not a UTF-8 text (TOML) file") from None
    try:
        data = parse_toml(text)
    except ValueError as err:
        raise error(f"{what} {path}: {err}") from None
    problem = nesting_problem(data)
    if problem:
        raise error(f"{what} {path}: {problem}")
    return data



def parse_toml(text: str) -> dict:
    """``tomllib.loads`` with its failures as ValueError messages a user can act on: not
    TOML, nested too deeply for the parser, an integer of more digits than Python converts."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ValueError(f"not valid TOML: {err}") from None
    except RecursionError:
        raise ValueError(f"arrays or inline tables nested too deeply for the TOML reader (at most "
                         f"{MAX_DEPTH} levels are allowed)") from None
    except ValueError as err:  # int() refuses more than sys.get_int_max_str_digits() digits
        m = re.search(r"[0-9][0-9_]{%d,}" % (sys.get_int_max_str_digits() - 1), text)
        if m is None:
            raise ValueError(f"not valid TOML: {err}") from None
        line = text.count("\n", 0, m.start()) + 1
        start = text.rfind("\n", 0, m.start()) + 1
        head = text[start:m.start()].strip()
        raise ValueError(f"line {line}: {head[:60]!r} is followed by an integer of {len(m.group())} digits; "
                         f"at most {sys.get_int_max_str_digits()} digits are allowed") from None



def nesting_problem(value: Any, limit: int = MAX_DEPTH) -> str | None:
    """Why ``value`` (dicts and lists) nests too deeply, naming where; None if it does not.

    Walks iteratively: a document nested thousands deep must not exhaust Python's stack.
    """
    stack = [(value, 0, "")]
    while stack:
        node, depth, where = stack.pop()
        if isinstance(node, (dict, list)):
            if depth >= limit:
                shown = where if len(where) <= 60 else where[:57] + "..."
                return (f"tables and arrays nested more than {limit} levels deep (at {shown!r}); "
                        "the scenario, sweep and tune formats need a few")
            items = node.items() if isinstance(node, dict) else enumerate(node)
            for k, v in items:
                stack.append((v, depth + 1, f"{where}.{k}" if where else str(k)))
    return None



def _plain(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value



_SECTIONS = {"": ("plant", "actuator", "reference", "controller", "simulation", "sensors"),
             "actuator": ("deadzone", "inverse", *_act.ELEMENTS), "plant": ("payload", "friction")}
