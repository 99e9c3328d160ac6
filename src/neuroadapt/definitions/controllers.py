"""The controller configurations, as the scenario schema sees them.

Each law lives in its own module of :mod:`neuroadapt.definitions.laws` and declares itself there
(:class:`neuroadapt.definitions.laws.Law`); this module gives the names the rest of the package and
the users have always imported: the configuration classes, ``KINDS`` (kind → class),
``PLANTS`` (kind → plant kinds), ``ONE_LINK_DEFAULTS`` and :func:`available`, all read
from the registry.

Every controller state (integrators, θ̂, Ŵ, V̂, filters) is part of the closed-loop
state vector and is integrated with the plant.  Gains default to the thesis values
(docs/conventions.md §4); where one-link and two-link defaults differ, the field's default is the
two-link value and the one-link value is filled in by the scenario (see
:data:`ONE_LINK_DEFAULTS`).
"""

from __future__ import annotations

from types import MappingProxyType
from typing import Annotated, Union

from pydantic import Field

from .laws import Context, Law, Packed, available, get, laws  # noqa: F401 (re-exported)
from .laws._law import Leakage, Variant  # noqa: F401 (re-exported)
from .laws._registry import _LAWS
from .laws.adaptive import Adaptive  # noqa: F401
from .laws.composite import Composite  # noqa: F401
from .laws.mlnn import MLNN  # noqa: F401
from .laws.open_loop import OpenLoop, TorqueTerm  # noqa: F401
from .laws.pid import PID  # noqa: F401
from .laws.slnn import SLNN  # noqa: F401
from .laws.state_feedback import StateFeedback  # noqa: F401


def config_union():
    """The discriminated union of every registered law's configuration (by ``kind``)."""
    return Annotated[Union[tuple(laws().values())], Field(discriminator="kind")]


ControllerConfig = config_union()

#: kind → configuration class, in registration order: a live, read-only view of the
#: registry (a law registered later appears here too).
KINDS = MappingProxyType(_LAWS)


def __getattr__(name: str):
    # ``PLANTS`` (kind → the plant kinds it runs on) and ``ONE_LINK_DEFAULTS`` (kind → the
    # one-link gains of the thesis's chapter 4), read from the registry when asked for
    if name == "PLANTS":
        return {k: c.plants for k, c in _LAWS.items()}
    if name == "LABELS":  # kind → display name in legends and titles
        return {k: c.label for k, c in _LAWS.items()}
    if name == "ONE_LINK_DEFAULTS":
        return {k: c.one_link_defaults for k, c in _LAWS.items() if c.one_link_defaults}
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
