"""The user's own controller, written in Python: ``controller.kind = "python"``.

The slow path for prototyping: a Python function, called as a sampled-data controller
at ``controller.period``; the plant, the actuator chain and the sensors stay compiled
between samples (:mod:`neuroadapt.simulation.python_loop`).  Which code may be imported is a
policy of the process (:func:`set_code_allowed`): the API imports what a scenario
names (its caller is running Python already); the command line refuses unless given
``--allow-code`` (docs/security.md).
"""

from __future__ import annotations

import importlib
import os
import re
import sys
import types
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from pydantic import Field, field_serializer, field_validator

from ...errors import ScenarioError, UserCodeError
from ._law import Context, Law, Packed, PosFloat
from ._registry import register

#: No compiled kernel: the code never reaches the kernels' dispatch, whose sampled path
#: holds the torque the Python loop writes (:mod:`neuroadapt.simulation.python_loop`).
kernel = types.SimpleNamespace(CODE=-1, PARAMS=())

_NAME = re.compile(r"^[A-Za-z_]\w*(\.[A-Za-z_]\w*)*:[A-Za-z_]\w*(\.[A-Za-z_]\w*)*$")
#: A callable object given through the API that no module:function names, by token.
_OBJECTS: dict[str, Callable] = {}
_TOKEN = re.compile(r"^<python object .* #(\d+)>$")

_allowed = True


def set_code_allowed(allowed: bool) -> None:
    """Whether ``controller.callable`` may be imported and run in this process.

    True by default (the API); the command line sets False unless ``--allow-code``.
    """
    global _allowed
    _allowed = bool(allowed)


def code_allowed() -> bool:
    return _allowed


def _token(obj: Callable) -> str:
    """``module:qualname`` if that imports back to ``obj``, else a token of this process."""
    mod, qual = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
    if isinstance(mod, str) and isinstance(qual, str) and _NAME.match(f"{mod}:{qual}"):
        m = sys.modules.get(mod)
        target = m
        for part in qual.split("."):
            target = getattr(target, part, None)
        if target is obj:
            return f"{mod}:{qual}"
    key = next((k for k, v in _OBJECTS.items() if v is obj), None)
    if key is None:
        name = getattr(obj, "__qualname__", type(obj).__qualname__)
        key = f"<python object {name} #{len(_OBJECTS)}>"
        _OBJECTS[key] = obj
    return key


def _import(spec: str) -> Callable:
    """The object ``spec = "module:attr.attr"`` names (the current folder is searched
    first, as ``python -m`` does); a ScenarioError naming the field if it does not import."""
    mod_name, _, attr = spec.partition(":")
    where = f"controller.callable = {spec!r}"
    cwd = os.getcwd()
    added = cwd not in sys.path
    if added:
        sys.path.insert(0, cwd)
    try:
        module = importlib.import_module(mod_name)
    except ModuleNotFoundError as err:
        if err.name is not None and (err.name == mod_name or mod_name.startswith(err.name + ".")):
            raise ScenarioError(f"{where}: no module named {err.name!r} (a module or package on the Python "
                                f"path or in the current folder {cwd})") from None
        # the user's module imports something missing: their error, their traceback
        raise UserCodeError(f"{where}: importing {mod_name!r} raised {type(err).__name__}: {err}",
                            user_traceback(err)) from err
    except Exception as err:  # any error in the user's module is theirs
        raise UserCodeError(f"{where}: importing {mod_name!r} raised {type(err).__name__}: {err}",
                            user_traceback(err)) from err
    finally:
        if added:
            sys.path.remove(cwd)
    obj = module
    for part in attr.split("."):
        if not hasattr(obj, part):
            names = [n for n in dir(obj) if not n.startswith("_") and callable(getattr(obj, n, None))]
            from ...errors import did_you_mean

            raise ScenarioError(f"{where}: module {mod_name!r} has no attribute {attr!r}"
                                f"{did_you_mean(part, names)}")
        obj = getattr(obj, part)
    if not callable(obj):
        raise ScenarioError(f"{where}: {attr!r} is a {type(obj).__name__}, not a function")
    return obj


_PACKAGE = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # neuroadapt/


def user_traceback(err: BaseException) -> str:
    """The traceback of ``err`` without the frames of neuroadapt and of the import
    machinery: the user's own code, as Python would print it."""
    import traceback

    frames = [f for f in traceback.extract_tb(err.__traceback__)
              if not (os.path.abspath(f.filename).startswith(_PACKAGE + os.sep) or f.filename.startswith("<frozen"))]
    lines = ["Traceback (most recent call last):\n", *traceback.format_list(frames),
             *traceback.format_exception_only(type(err), err)]
    return "".join(lines).rstrip("\n")


def resolve(spec: str | Callable) -> tuple[Callable, str]:
    """The callable of ``controller.callable`` and its name for messages.

    Raises ScenarioError if running code is not allowed (:func:`set_code_allowed`), the
    module or attribute does not exist, or the object is not callable.
    """
    if callable(spec):
        mod = getattr(spec, "__module__", None)
        return spec, f"{mod}:{getattr(spec, '__qualname__', type(spec).__qualname__)}"
    if not _allowed:
        raise ScenarioError(
            f"controller.callable = {spec!r} names Python code, which running this scenario would "
            "import and run with your rights; scenario files are not trusted to run code. If you "
            "trust this file and that module, pass --allow-code")
    if spec in _OBJECTS:
        return _OBJECTS[spec], spec
    if _TOKEN.match(spec):
        raise ScenarioError(f"controller.callable = {spec!r} stands for a Python object given through the API "
                            "in another process; give it as 'module:function' to run it here")
    return _import(spec), spec


@dataclass(frozen=True)
class Call:
    """What the Python sample loop needs: the function, its name, the initial state."""

    function: Callable
    name: str
    state0: Any


@register
class Python(Law):
    """The user's own controller in Python, called at every sample t_s = s T_s (the slow path for prototyping).

    ``controller.callable = "module:function"`` (imported by name, the current folder
    searched first; through the API also a Python callable) is called every
    ``controller.period`` as ``f(t, q, qd, q_d, qd_d, qdd_d, state)``: t the sample time
    [s], q and qd the sensor reading (noise, quantisation, velocity estimate, delay of
    `[sensors]`, exactly what the built-in sampled laws read), q_d, qd_d, qdd_d the
    reference at t (numpy arrays of n numbers, copies), ``state`` the controller's own
    state (``controller.state0`` at the first sample, any Python object).  It returns τ
    (n finite numbers [N m]), held until the next sample (ZOH) and sent through the
    actuator chain as every law's, or a pair ``(τ, new_state)`` whose first item is a
    sequence (anything else is τ alone and the state is kept).  A bad return (shape,
    non-finite) or an exception in the function stops the run with an error naming the
    callable and t.  The state is not recorded (``Result.states`` is empty) and r is
    reported as ė + α e of the true error.  ``callable`` and ``period`` are required to
    run (checked when the run starts).  A scenario file naming a callable runs from
    the command line only with ``--allow-code``.  Cost: docs/performance.md.
    """

    kind: Literal["python"] = "python"
    callable: str | Callable[..., Any] | None = Field(
        None, description="The controller function, \"module:function\" (or a Python callable through the "
                          "API); required to run.")
    period: PosFloat | None = Field(
        None, description="Sample period T_s [s] at which the function is called, a whole number of "
                          "simulation.dt; required to run (a Python law is sampled-data only).")
    state0: Any = Field(None, description="The state passed to the first call (any value; default none → None).")

    label = "Python"
    colour = "#882255"
    equations = "the user's function"
    kernel = kernel

    @field_validator("callable")
    @classmethod
    def _name(cls, v):
        if isinstance(v, str) and not (_NAME.match(v) or _TOKEN.match(v)):
            raise ValueError(f"controller.callable = {v!r} must be 'module:function' (e.g. 'my_controller:law')")
        return v

    @field_serializer("callable")
    def _dump_callable(self, v):
        return v if v is None or isinstance(v, str) else _token(v)

    @field_serializer("state0")
    def _dump_state(self, v):
        return _plain(v)

    def pack(self, ctx: Context) -> Packed:
        import copy

        if self.callable is None:
            raise ScenarioError("controller.callable is required for controller.kind = 'python': the function "
                                "to call, 'module:function' (e.g. callable = \"my_controller:law\")")
        if self.period is None:
            raise ScenarioError("controller.period is required for controller.kind = 'python': the function is "
                                "called at the sample instants t_s = s·period and its torque held in between "
                                "(e.g. period = 0.001 for 1 kHz)")
        f, name = resolve(self.callable)
        call = Call(f, name, copy.deepcopy(self.state0))
        return Packed(kernel.CODE, np.array([self.alpha]), np.zeros(0), {}, {}, call)

    def gain_text(self) -> str:
        name = self.callable if self.callable is None or isinstance(self.callable, str) else _token(self.callable)
        return f"the user's function {name}"


def _plain(v):
    """``state0`` as TOML / JSON can hold it (numpy arrays as lists)."""
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    return v
