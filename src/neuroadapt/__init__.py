"""neuroadapt: adaptive and neuroadaptive control of manipulators with input deadzone.

Public API::

    import neuroadapt as na
    s = na.preset("thesis-2link", controller="mlnn", variant="thesis")
    res = na.simulate(s)
    res.metrics["ise"]
"""

from __future__ import annotations

from . import actuators, controllers, metrics, models
from .errors import ScenarioError, SimulationDiverged
from .models import OneLinkMotor, TwoLinkArm
from .scenario import Scenario, preset, presets
from .simulate import BatchItem, Result, simulate, simulate_batch

__version__ = "0.1.0"

__all__ = [
    "BatchItem", "OneLinkMotor", "Result", "Scenario", "ScenarioError", "SimulationDiverged", "TwoLinkArm",
    "actuators", "controllers", "metrics", "models", "preset", "presets", "simulate", "simulate_batch", "__version__",
]
