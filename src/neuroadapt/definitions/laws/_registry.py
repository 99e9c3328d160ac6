"""The registry of control laws: kind name → configuration class."""

from __future__ import annotations

from ...errors import ScenarioError, did_you_mean
from ._law import FIRST_EXTENSION_CODE, Law

_LAWS: dict[str, type[Law]] = {}
def _is_extension(cls: type[Law]) -> bool:
    return cls.kernel.CODE >= FIRST_EXTENSION_CODE


def register(cls: type[Law]) -> type[Law]:
    """Add a law (a :class:`Law` subclass with a ``kind`` literal); usable as a decorator.

    A law whose kernel ``CODE`` is 100 or more is an extension law (the shipped
    kernels in :mod:`neuroadapt._kernels.laws` have smaller codes; the python law, with
    no compiled kernel, has −1): its kernel gives ``CODE``, ``PARAMS`` and ``law``, an
    ``@njit`` function with the calling convention of :mod:`neuroadapt.definitions.laws._extension`;
    its runs go through a loop built for it once per process (docs/laws.md).

    A law registered after :mod:`neuroadapt.simulation.scenario` was imported is added to the
    scenario schema as well (:func:`neuroadapt.simulation.scenario.refresh_controllers`).
    """
    kind = cls.kind_name()
    if kind in _LAWS and _LAWS[kind] is not cls:
        raise ValueError(f"controller kind {kind!r} is already registered by {_LAWS[kind].__module__}")
    code = cls.kernel.CODE
    for other in _LAWS.values():
        if other.kernel.CODE == code and other.kind_name() != kind:
            raise ValueError(f"controller kind {kind!r}: kernel CODE {code} is already that of {other.kind_name()!r}")
    if _is_extension(cls):
        # an extension law: its kernel joins the dispatch of the extension loop (_extension)
        from . import _extension

        _extension.add(code, getattr(cls.kernel, "law", None))
    _LAWS[kind] = cls
    _refresh()
    return cls


def unregister(kind: str) -> None:
    """Remove a law registered from outside the package (tests register and remove one);
    the shipped laws stay."""
    cls = get(kind)
    if not _is_extension(cls):
        raise ValueError(f"controller kind {kind!r} is a shipped law; it cannot be removed")
    from . import _extension

    del _LAWS[kind]
    _extension.remove(cls.kernel.CODE)
    _refresh()


def _refresh() -> None:
    import sys

    scenario = sys.modules.get("neuroadapt.simulation.scenario")
    if scenario is not None and hasattr(scenario, "refresh_controllers"):
        scenario.refresh_controllers()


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
