"""Scenarios: one validated, frozen description of a run (plant, actuator, reference,
controller, simulation), loadable from and writable to TOML, with presets.

Field paths such as ``"simulation.dt"`` or ``"actuator.deadzone.kind"`` address any
field; :func:`preset` and the command line's ``--set`` take them.
"""

from __future__ import annotations

from ..._config import Config  # noqa: F401
from ..._files import read_regular  # noqa: F401
from ..._kernels import actuators as _ka  # noqa: F401
from ..._kernels import plants as _kp  # noqa: F401
from ...definitions import actuators as _act  # noqa: F401
from ...definitions import controllers as ctl  # noqa: F401
from ...definitions import sensors as _sens  # noqa: F401
from ...errors import ScenarioError  # noqa: F401
from .files import (  # noqa: F401
    _SECTIONS,
    MAX_DEPTH,
    MAX_FILE_BYTES,
    MAX_SEGMENTS,
    MAX_STEPS,
    _drop_none,
    _plain,
    nesting_problem,
    parse_toml,
    read_toml,
)
from .presets import (  # noqa: F401
    _ARM_PRESETS,
    ARM_AMPLITUDE,
    ARM_OMEGA,
    PRESETS,
    THESIS_TORQUE_RANGE,
    _arm_preset,
    load,
    preset,
    presets,
    scaled_deadzone,
)
from .schema import Scenario, _and, _files_from, refresh_controllers, set_path, switched_controller  # noqa: F401
from .sections import (  # noqa: F401
    Actuator,
    Deadzone,
    Friction,
    InverseDeadzone,
    Payload,
    PerJoint,
    Plant,
    PosFloat,
    Reference,
    Simulation,
    SineTerm,
    _load_model,
    _model_stamp,
    _show,
    _spaced,
)


