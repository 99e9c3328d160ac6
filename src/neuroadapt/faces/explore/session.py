"""The explorer's state, without the page: one scenario per selected controller, every
change validated by the scenario schema, and the runs.

An :class:`Explorer` holds the sections a page's runs share (plant, actuator, reference,
simulation, sensors) and one ``[controller]`` section per law; the scenario of law k is
those sections with k's controller, always a valid :class:`~neuroadapt.simulation.scenario.Scenario`.
:meth:`Explorer.set` is the one way to change a field: the change is applied to a copy,
the scenario of every law it concerns is validated, and it is kept only if all are valid;
otherwise the schema's message is returned and nothing changes.

Safe by construction: the page can set only fields of the schema (the dotted paths of
:meth:`Scenario.with_overrides`), never a controller written in Python
(``controller.kind = "python"``), and nothing that reads a file of the server
(``reference.file``, a recorded path, a ``plant.model`` other than a bundled model).
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...definitions import controllers as ctl
from ...definitions.models import available as bundled_models
from ...errors import ScenarioError, SimulationDiverged
from ...simulation.scenario.presets import PRESETS, preset
from ...simulation.scenario.schema import Scenario, set_path, switched_controller
from ...simulation.simulate import simulate

#: The page's integration step [s] (classical RK4, fixed step); its accuracy against the
#: thesis's step 1e-4 s is stated on the page and in docs/explore.md.
PAGE_DT = 2e-3

#: The laws the page never runs: a law written in Python runs code named by the scenario.
REFUSED_KINDS = ("python",)

#: Fields the page may not set: they name code or files of the machine the server runs on.
REFUSED_FIELDS = ("controller.kind", "reference.file", "reference.columns")

def plants() -> dict[str, str]:
    """The plants offered, choice → description: the thesis presets, the joint-space arm
    presets and the bundled chain models without a preset (``model:NAME``)."""
    out = {"thesis-2link": "thesis two-link arm (2.9)", "thesis-1link": "thesis one-link motor (4.8)"}
    for name, spec in PRESETS.items():
        if "build" in spec:
            out[name] = f"{spec['build']['label']} (model {spec['build']['model']!r})"
    used = {spec["build"]["model"] for spec in PRESETS.values() if "build" in spec}
    for m in bundled_models():
        if m not in used:
            out[f"model:{m}"] = f"bundled chain model {m!r}"
    return out


def _plant_scenario(choice: str) -> Scenario:
    if choice in PRESETS:
        return preset(choice)
    if choice.startswith("model:") and choice[6:] in bundled_models():
        return Scenario.from_dict({"name": choice[6:], "plant": {"kind": "chain", "model": choice[6:]},
                                   "controller": {"kind": "pd_gravity"}})
    raise ScenarioError(f"plant {choice!r} does not exist (allowed: {', '.join(plants())})")


def message(err: Exception) -> str:
    """A refusal as the lines of its message, without the heading ``invalid scenario:``."""
    text = str(err)
    head, _, rest = text.partition("\n")
    return rest.strip() if head.startswith("invalid ") and rest else text


@dataclass
class Run:
    """One law's run on the page: its result, or why there is none."""

    kind: str
    scenario: Scenario
    result: Any = None  # neuroadapt.simulation.results.Result
    diverged: SimulationDiverged | None = None
    refused: str | None = None  # e.g. an effort target not reachable
    scale: float | None = None  # the equal-effort gain scale
    seconds: float = 0.0  # wall time of the run (and of the effort matching)
    cpu_seconds: float = 0.0  # CPU time of the thread that ran it

    @property
    def ok(self) -> bool:
        return self.result is not None


@dataclass
class Control:
    """One slider: the field it sets, its range and how its value maps to the field.

    ``mode = "value"`` sets the field (a list field with equal entries gets the value on
    every joint); ``"scale"`` sets ``value × base``, entry by entry, for a per-joint list
    with different entries.
    """

    path: str
    label: str
    start: float
    end: float
    value: float
    step: float
    mode: str = "value"
    base: list[float] | None = None
    law: str | None = None

    def field_value(self, v: float):
        if self.mode == "scale":
            return [v * b for b in self.base]
        return [v] * len(self.base) if self.base is not None else v


class Explorer:
    """The state of one page.

    Parameters
    ----------
    scenario : Scenario
        The starting point; its controller is the first selected law.  Its step is set
        to :data:`PAGE_DT` (the page states the accuracy of that step).
    """

    def __init__(self, scenario: Scenario, dt: float = PAGE_DT):
        self.dt = dt
        self._load(scenario)

    # ---- state ------------------------------------------------------------------------
    def _load(self, scenario: Scenario) -> None:
        if scenario.controller.kind in REFUSED_KINDS:
            raise ScenarioError(f"controller.kind = {scenario.controller.kind!r}: the explorer runs no code "
                                f"from a scenario (allowed: {', '.join(self.kinds_for(scenario.plant.kind))})")
        if scenario.reference.kind == "recorded":
            raise ScenarioError("reference.kind = 'recorded': the explorer reads no file of the server; "
                                "use a sinusoid, constant or quintic path")
        data = scenario.to_dict()
        data.setdefault("simulation", {})["stride"] = 1
        self._valid: dict[str, Scenario] = {}  # law → its scenario, validated (the state's, until it changes)
        first = data.pop("controller")
        self.n = scenario.plant.n
        self.plant_kind = scenario.plant.kind
        self.laws: dict[str, dict] = {first["kind"]: first}
        self.selected: list[str] = [first["kind"]]
        self.equal_effort = False
        self.effort_target: float | None = None
        # the page's step where the scenario allows it (a horizon, delay or sample period
        # that is not a whole number of its steps keeps the scenario's own step)
        self.common = copy.deepcopy(data)
        self.common["simulation"]["dt"] = self.dt
        try:
            self.scenario(first["kind"])
        except ScenarioError:
            self.common = data
            self.scenario(first["kind"])  # valid, or ScenarioError

    @staticmethod
    def kinds_for(plant_kind: str) -> list[str]:
        return [k for k, law in ctl.KINDS.items() if plant_kind in law.plants and k not in REFUSED_KINDS]

    @property
    def kinds(self) -> list[str]:
        """The laws that can be selected on this plant."""
        return self.kinds_for(self.plant_kind)

    def _law_section(self, kind: str) -> dict:
        if kind not in self.laws:
            c = switched_controller({"kind": next(iter(self.laws))}, kind)
            law = ctl.KINDS[kind]
            if self.plant_kind == "one_link":
                c = {**law.one_link_defaults, **c}
            for f in law.joint_fields:  # a default made for two joints, on n joints
                v = c.get(f, law.model_fields[f].default)
                if isinstance(v, list) and len(v) != self.n and v:
                    c[f] = [v[0]] * self.n
            self.laws[kind] = c
        return self.laws[kind]

    def scenario(self, kind: str, common: dict | None = None, section: dict | None = None) -> Scenario:
        """The scenario of law ``kind`` (ScenarioError if it is not valid); of the state
        now unless ``common`` or ``section`` replace its parts.  The state's own scenarios
        are validated once per change (a :class:`Scenario` is frozen)."""
        own = common is None and section is None
        if own and kind in self._valid:
            return self._valid[kind]
        data = copy.deepcopy(common if common is not None else self.common)
        data["controller"] = copy.deepcopy(section if section is not None else self._law_section(kind))
        s = Scenario.from_dict(data)
        if own:
            self._valid[kind] = s
        return s

    def select(self, kinds: list[str]) -> str | None:
        """Choose the laws shown (at least one); None, or why not."""
        bad = [k for k in kinds if k not in self.kinds]
        if bad:
            return (f"controller {bad[0]!r} cannot be shown on plant.kind = {self.plant_kind!r} "
                    f"(allowed: {', '.join(self.kinds)})")
        if not kinds:
            return "select at least one controller"
        for k in kinds:
            try:
                self.scenario(k)
            except ScenarioError as err:
                return f"{k}: {message(err)}"
        self.selected = list(dict.fromkeys(kinds))
        return None

    def set_plant(self, choice: str) -> str | None:
        """Start again from a plant of :func:`plants` (keeping the selected laws that run on it)."""
        try:
            s = _plant_scenario(choice)
        except ScenarioError as err:
            return message(err)
        keep = [k for k in self.selected if k in self.kinds_for(s.plant.kind)]
        self._load(s)  # the plant's own law first, then the laws shown before
        self.select([s.controller.kind] + keep)
        return None

    def set(self, path: str, value: Any, law: str | None = None) -> str | None:
        """Set one field by dotted path (``controller.`` fields of ``law``, or of every
        selected law if None); returns None, or the schema's message (nothing changed)."""
        if not isinstance(path, str) or path in REFUSED_FIELDS or path.split(".")[0] not in (
                "plant", "actuator", "reference", "controller", "simulation", "sensors", "name", "description"):
            why = ("the explorer runs no code and reads no file of the server" if path in REFUSED_FIELDS
                   else "it is not a field of the scenario (sections: plant, actuator, reference, controller, "
                        "simulation, sensors)")
            return f"field {path!r} cannot be set here: {why}"
        if path == "plant.model" and value not in bundled_models():
            return (f"field 'plant.model' = {value!r}: the explorer loads only the bundled models "
                    f"(allowed: {', '.join(bundled_models())})")
        if path == "reference.kind" and value == "recorded":
            return "field 'reference.kind' = 'recorded': the explorer reads no file of the server"
        try:
            if path.startswith("controller."):
                targets = [law] if law is not None else list(self.selected)
                new, valid = {}, {}
                for k in targets:
                    sec = copy.deepcopy(self._law_section(k))
                    tmp = {"controller": sec}
                    set_path(tmp, path, value)
                    valid[k] = self.scenario(k, section=tmp["controller"])
                    new[k] = tmp["controller"]
                self.laws.update(new)
                self._valid.update(valid)
                return None
            common = copy.deepcopy(self.common)
            set_path(common, path, value)
            valid = {k: self.scenario(k, common=common) for k in self.selected}
        except ScenarioError as err:
            return message(err)
        self.common = common
        self._valid = valid  # the other laws' scenarios: validated when next asked for
        if path.startswith("plant."):
            s = self.scenario(self.selected[0])
            self.n, self.plant_kind = s.plant.n, s.plant.kind
        return None

    def value(self, path: str, law: str | None = None):
        """The current value of a field (the resolved one where a default stands for it)."""
        s = self.scenario(law or self.selected[0])
        node: Any = s
        for k in path.split("."):
            node = getattr(node, "source" if k == "model" and node is s.plant else k)
        defaults = {"reference.offset": 2.5, "reference.amplitude": 1.2, "reference.omega": 1.0}
        if node is None and path in defaults:  # the unset path: the thesis path (5.50) on every joint
            return [defaults[path]] * self.n
        return node

    # ---- controls ---------------------------------------------------------------------
    def controls(self) -> dict[str, list[Control]]:
        """The sliders of the page by group: each selected law's main gains (its declared
        ``gains``), the deadzone and its time variation, the inverse, the actuator chain, the path."""
        out: dict[str, list[Control]] = {}
        for k in self.selected:
            law = ctl.KINDS[k]
            out[f"gains: {law.label}"] = [c for g in law.gains
                                         if (c := self._control(f"controller.{g}", g, type(self.scenario(k).controller), k))]
        from ...simulation.scenario.sections import Deadzone, InverseDeadzone, Reference
        from ...definitions import actuators as _act

        dz = [("d_plus", "d⁺ mean [N m]"), ("d_minus", "d⁻ mean [N m]"), ("d_plus_amplitude", "d⁺ amplitude [N m]"),
              ("d_plus_omega", "d⁺ ω [rad/s]"), ("d_minus_amplitude", "d⁻ amplitude [N m]"),
              ("d_minus_omega", "d⁻ ω [rad/s]")]
        out["deadzone"] = [c for f, lab in dz if (c := self._control(f"actuator.deadzone.{f}", lab, Deadzone))]
        out["inverse deadzone"] = [c for f, lab in (("dbar_plus", "d̄⁺ [N m]"), ("dbar_minus", "d̄⁻ [N m]"))
                                   if (c := self._control(f"actuator.inverse.{f}", lab, InverseDeadzone))]
        chain = [self._control("actuator.saturation.u_max", "saturation u_max [N m]", _act.Saturation),
                 self._control("actuator.backlash.width", "backlash width [N m]", _act.Backlash),
                 self._control("actuator.delay.delay", "delay [s]", _act.Delay, step=self.dt)]
        out["actuator chain"] = [c for c in chain if c]
        out["path"] = [c for f, lab in (("offset", "offset [rad]"), ("amplitude", "amplitude [rad]"),
                                        ("omega", "ω [rad/s]"))
                       if (c := self._control(f"reference.{f}", lab, Reference))]
        return out

    def _control(self, path: str, label: str, model, law: str | None = None, step: float | None = None):
        name = path.rsplit(".", 1)[1]
        v = self.value(path, law)
        if path == "actuator.saturation.u_max" and v is None:
            from ...definitions.actuators import element_values

            s = self.scenario(self.selected[0])
            v = element_values(s.actuator, "saturation", self.n, s.plant.effort_limits)[0].tolist()
        if path == "actuator.delay.delay" and v == 0.0:
            return Control(path, label, 0.0, 0.05, 0.0, self.dt)
        if v is None or isinstance(v, bool):
            return None
        base = None
        mode = "value"
        if isinstance(v, (list, tuple)):
            vals = [float(x) for x in v]
            if not vals:
                return None
            if all(x == vals[0] for x in vals):
                base, v = vals, vals[0]
            else:
                return Control(path, f"{label} ×", 0.0, 5.0, 1.0, 0.01, "scale", vals, law)
        v = float(v)
        default = model.model_fields[name].default
        default = float(default[0] if isinstance(default, list) and default else default) \
            if isinstance(default, (int, float, list)) and default not in ([], None) else v
        lo = hi = None
        for m in model.model_fields[name].metadata:
            lo = getattr(m, "ge", None) if getattr(m, "ge", None) is not None else getattr(m, "gt", lo)
            hi = getattr(m, "le", None) if getattr(m, "le", None) is not None else getattr(m, "lt", hi)
        if path == "reference.offset":  # a pose: half a turn either way
            return Control(path, label, round(v - math.pi, 2), round(v + math.pi, 2), v, 0.01, mode, base, law)
        big = 10.0 * max(abs(v), abs(default)) or 1.0
        start = float(lo) if lo is not None else (-big if v < 0 else 0.0)
        end = float(hi) if hi is not None else (0.0 if v < 0 else big)
        step = step or _nice_step((end - start) / 500)
        return Control(path, label, start, end, v, step, mode, base if base is not None else None, law)

    # ---- runs -------------------------------------------------------------------------
    def plan(self) -> "Plan":
        """What :func:`execute` runs, taken from the state now (the state may change while it runs)."""
        return Plan([(k, self.scenario(k)) for k in self.selected], self.equal_effort, self.effort_target)

    def run(self) -> dict[str, Run]:
        """Simulate every selected law (:func:`execute` of :meth:`plan`)."""
        runs, target = execute(self.plan())
        if self.equal_effort:
            self.effort_target = target
        return runs


@dataclass(frozen=True)
class Plan:
    """The runs of one redraw: (law, scenario) pairs, and the equal-effort setting."""

    jobs: list[tuple[str, Scenario]]
    equal_effort: bool = False
    target: float | None = None


def execute(plan: Plan) -> tuple[dict[str, Run], float | None]:
    """Simulate every job of ``plan``; under equal effort each scenario's gains are first
    scaled to one RMS torque (:func:`neuroadapt.studies.effort.match_effort`), the target
    being the plan's or, if it has none, the first law's RMS torque at its own gains.
    Returns the runs by law and the target used; a diverging or refused run is a
    :class:`Run` that says so, never an exception."""
    out = {}
    target = plan.target
    for k, s in plan.jobs:
        run = Run(k, s)
        start, cpu = time.perf_counter(), time.thread_time()
        try:
            if plan.equal_effort:
                from ...studies.effort import match_effort

                if target is None:
                    target = simulate(s).metrics["rms_tau"]
                s, info = match_effort(s, target)
                run.scenario, run.scale = s, info["scale"]
            run.result = simulate(s)
        except SimulationDiverged as err:
            run.diverged = err
        except ScenarioError as err:
            run.refused = message(err)
        run.seconds, run.cpu_seconds = time.perf_counter() - start, time.thread_time() - cpu
        out[k] = run
    return out, target


def _nice_step(x: float) -> float:
    """The 1-2-5 step at or below ``x`` (at least 1e-6)."""
    if not x > 0:
        return 0.01
    e = math.floor(math.log10(x))
    for m in (5, 2, 1):
        if m * 10.0 ** e <= x:
            return max(m * 10.0 ** e, 1e-6)
    return 10.0 ** e


def weight_norm(result) -> np.ndarray | None:
    r"""The Frobenius norm over time :math:`\|X(t_k)\|_F` of a run's first matrix or vector
    state (‖Ŵ‖ of the NN laws, ‖θ̂‖ of the adaptive ones), or None if it has none."""
    for name, a in result.states.items():
        a = np.asarray(a)
        if a.ndim >= 2 and name != "theta_error":
            a = a.reshape(a.shape[0], -1)
            return np.sqrt(np.einsum("ij,ij->i", a, a))
    return None


__all__ = ["Control", "Explorer", "PAGE_DT", "Plan", "Run", "execute", "message", "plants", "weight_norm"]
