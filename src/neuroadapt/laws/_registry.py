"""The registry of control laws: kind name → configuration class."""

from __future__ import annotations

from ..errors import ScenarioError, did_you_mean
from ._law import Law

_LAWS: dict[str, type[Law]] = {}


def register(cls: type[Law]) -> type[Law]:
    """Add a law (a :class:`Law` subclass with a ``kind`` literal); usable as a decorator.

    A law registered after :mod:`neuroadapt.scenario` was imported is added to the
    scenario schema as well (:func:`neuroadapt.scenario.refresh_controllers`).
    """
    kind = cls.kind_name()
    if kind in _LAWS and _LAWS[kind] is not cls:
        raise ValueError(f"controller kind {kind!r} is already registered by {_LAWS[kind].__module__}")
    _LAWS[kind] = cls
    import sys

    scenario = sys.modules.get("neuroadapt.scenario")
    if scenario is not None and hasattr(scenario, "refresh_controllers"):
        scenario.refresh_controllers()
    return cls


def laws() -> dict[str, type[Law]]:
    """Every registered law, in registration order."""
    return dict(_LAWS)


def get(kind: str) -> type[Law]:
    """The configuration class of ``kind``, or ScenarioError naming the allowed kinds."""
    try:
        return _LAWS[kind]
    except KeyError:
        raise ScenarioError(f"controller kind {kind!r} does not exist{did_you_mean(kind, _LAWS)} "
                            f"(allowed: {', '.join(_LAWS)})") from None
