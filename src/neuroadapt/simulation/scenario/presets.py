"""The named presets (the thesis cases and the chain arms) and :func:`load` (a preset or a file)."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np

from ...errors import ScenarioError
from .schema import Scenario, switched_controller


def load(spec: str | Path, overrides: dict[str, Any] | None = None) -> Scenario:
    """A preset name (``"thesis-2link"``) or a scenario TOML file, with dotted-path overrides."""
    if str(spec) in PRESETS:
        return preset(str(spec), overrides=overrides)
    path = Path(spec)
    if not path.exists():
        from ...errors import did_you_mean

        raise ScenarioError(f"{str(spec)!r} is neither a preset{did_you_mean(str(spec), PRESETS)} "
                            f"(allowed: {', '.join(PRESETS)}) nor an existing file")
    return Scenario.from_toml(path).with_overrides(overrides)



# ---- presets ------------------------------------------------------------------------
PRESETS: dict[str, dict] = {
    "thesis-2link": {
        "description": "Planar two-link arm with time-varying deadzone and inverse deadzone, "
                       "path (5.50), 10 s at dt = 1e-4 (thesis chapter 5).",
        "plant": {"kind": "two_link"},
        "controller": {"kind": "mlnn"},
    },
    "thesis-1link": {
        "description": "One-link motor (4.8) with time-varying deadzone and inverse deadzone, "
                       "q_d = 2.5 + 1.2 sin t, 10 s at dt = 1e-4 (thesis chapter 4).",
        "plant": {"kind": "one_link"},
        "controller": {"kind": "adaptive"},
    },
}



#: The joint-space arm presets: a smooth sinusoid about a pose inside the joint limits,
#: PID, a thesis-style deadzone on every joint scaled to that joint's torque range, and the
#: drives' torque limits (saturation at the model's effort limits).
_ARM_PRESETS = {
    "panda-track": {
        "model": "panda", "label": "Franka-Panda-class 7-joint arm",
        # Franka's "ready" pose; ±0.3 rad stays inside every joint's limits
        "pose": [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785],
        "kp": [200.0, 600.0, 400.0, 350.0, 20.0, 20.0, 10.0],
        "kd": [20.0, 60.0, 40.0, 35.0, 2.0, 2.0, 1.0],
        "ki": [100.0, 300.0, 200.0, 175.0, 10.0, 10.0, 5.0],
    },
    "ur5e-track": {
        "model": "ur5e", "label": "UR5e-class 6-joint arm",
        # the usual home pose (upper arm horizontal, forearm up, wrist down)
        "pose": [0.0, -1.571, 1.571, -1.571, -1.571, 0.0],
        "kp": [400.0, 1000.0, 350.0, 20.0, 10.0, 5.0],
        "kd": [40.0, 100.0, 35.0, 2.0, 1.0, 0.5],
        "ki": [200.0, 500.0, 175.0, 10.0, 5.0, 2.5],
    },
}



#: Amplitude [rad] and angular frequency [rad/s] of every joint's path in the arm presets.
ARM_AMPLITUDE = 0.3



ARM_OMEGA = 1.0



#: The torque range [N m] the thesis deadzone widths are taken relative to: joint j's widths
#: and inverse bounds are the thesis values times τ_max,j / THESIS_TORQUE_RANGE.
THESIS_TORQUE_RANGE = 10.0



def scaled_deadzone(effort_limits) -> dict:
    """The thesis deadzone (d⁺ = 0.35 + 0.05 sin 0.5t, d⁻ = −0.14 − 0.04 sin 0.7t, inverse
    bounds d̄⁺ = 0.4, d̄⁻ = −0.18 [N m]) scaled per joint by c_j = τ_max,j / 10 N m, as the
    ``actuator.deadzone`` and ``actuator.inverse`` sections (frequencies and phases unchanged).

    The thesis arm's drives deliver torques of a few N m; 10 N m is taken as its torque
    range, so the mean width d⁺ is 3.5 % and d̄⁺ 4 % of each joint's effort limit.
    """
    c = np.asarray(effort_limits, dtype=float) / THESIS_TORQUE_RANGE

    def s(x):
        return [round(float(x * cj), 9) for cj in c]
    dz = {"kind": "sinusoidal", "d_plus": s(0.35), "d_plus_amplitude": s(0.05), "d_plus_omega": 0.5,
          "d_minus": s(-0.14), "d_minus_amplitude": s(-0.04), "d_minus_omega": 0.7}
    return {"deadzone": dz, "inverse": {"dbar_plus": s(0.4), "dbar_minus": s(-0.18)}}



def _arm_preset(spec: dict) -> dict:
    from ...definitions.models import load

    limits = load(spec["model"]).effort_limits
    n = len(spec["pose"])
    return {
        "plant": {"kind": "chain", "model": spec["model"]},
        "actuator": {**scaled_deadzone(limits), "chain": ["saturation"]},
        "reference": {"offset": spec["pose"], "amplitude": [ARM_AMPLITUDE] * n, "omega": [ARM_OMEGA] * n},
        "controller": {"kind": "pid", "kp": spec["kp"], "ki": spec["ki"], "kd": spec["kd"]},
    }



for _name, _spec in _ARM_PRESETS.items():
    PRESETS[_name] = {
        "description": f"{_spec['label']} (bundled model {_spec['model']!r}, gravity on), PID per joint, "
                       f"q_d = pose + {ARM_AMPLITUDE} sin t on every joint, thesis-style deadzone on every "
                       "joint scaled to its effort limit (× τ_max / 10 N m), saturation at the effort limits, "
                       "10 s at dt = 1e-4.",
        "controller": {"kind": "pid"},
        "build": _spec,
    }



def presets() -> dict[str, str]:
    """Preset names and their one-line descriptions."""
    return {k: v["description"] for k, v in PRESETS.items()}



def preset(name: str, controller: str | None = None, variant: str | None = None,
           overrides: dict[str, Any] | None = None) -> Scenario:
    """A validated, frozen preset scenario.

    Parameters
    ----------
    name : str
        ``"thesis-2link"``, ``"thesis-1link"``, ``"panda-track"`` or ``"ur5e-track"``
        (see :func:`presets`).  The arm presets scale the thesis deadzone to each joint:
        widths and inverse bounds times c_j = τ_max,j / 10 N m (:func:`scaled_deadzone`).
    controller : str, optional
        Controller kind (see :func:`neuroadapt.definitions.controllers.available`); default: the
        preset's (with the preset's gains; another kind starts from its defaults, the
        rule of :meth:`Scenario.with_controller`).
    variant : str, optional
        One of the law's variants (slnn / mlnn: ``"thesis"``, the default, or
        ``"corrected"``).
    overrides : dict, optional
        Dotted field paths to values, e.g. ``{"simulation.dt": 1e-3}``.
    """
    from ...errors import did_you_mean

    if name not in PRESETS:
        raise ScenarioError(f"preset {name!r} does not exist{did_you_mean(name, PRESETS)} "
                            f"(allowed: {', '.join(PRESETS)})")
    data = copy.deepcopy(PRESETS[name])
    if "build" in data:
        data = {"description": data["description"], **_arm_preset(data.pop("build"))}
    if controller is not None or variant is not None:  # the preset's own kind keeps its gains
        data["controller"] = switched_controller(data["controller"], controller or data["controller"]["kind"], variant)
    kind = data["controller"]["kind"]
    data["name"] = f"{name}/{kind}" + (f"/{data['controller']['variant']}" if "variant" in data["controller"] else "")
    scenario = Scenario.from_dict(data)
    return scenario.with_overrides(overrides)
