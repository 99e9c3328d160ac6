"""The control laws: one module per law, each declaring itself once (:class:`Law`).

``laws()`` lists the registered laws by kind name; :func:`get` returns one; a new law is
a module with a :class:`Law` subclass decorated with :func:`register` and its kernel
(``neuroadapt._kernels.laws``).  The shipped laws register in the order listed here.
"""

from __future__ import annotations

from ._law import Context, Law, Packed
from ._registry import get, laws, register, unregister
from . import pid, state_feedback, adaptive, composite, slnn, mlnn, open_loop, computed_torque, pd_gravity, python  # noqa: E402,F401,I001  (registration order: do not sort)

__all__ = ["Context", "Law", "Packed", "available", "get", "laws", "register", "unregister"]


def available() -> list[dict]:
    """Every controller kind: name, one-line description, equations, plants, and its
    fields with defaults and descriptions."""
    out = []
    for name, cls in laws().items():
        fields = {f: {"default": info.default, "description": info.description or ""}
                  for f, info in cls.model_fields.items() if f != "kind"}
        out.append({"name": name, "label": cls.label, "description": cls.summary(),
                    "equation": cls.equations, "plants": list(cls.plants), "fields": fields})
    return out
