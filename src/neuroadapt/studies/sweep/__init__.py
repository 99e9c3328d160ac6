"""Monte Carlo robustness sweeps: many sampled scenarios × several controllers.

``neuroadapt.sweep("deadzone.toml", out="sweep-deadzone")`` (the module itself is callable:
:func:`neuroadapt.faces.api.sweep`) runs or resumes one (:func:`sweep`), writes its report
(:func:`neuroadapt.faces.reports.sweep_report.write_outputs`) and returns a :class:`SweepResult` (the
samples and the summary as DataFrames); ``neuroadapt sweep FILE`` calls the same function.  It
needs the ``sweep`` extra: ``pip install "neuroadapt[sweep]"``.

A sweep file (TOML) names a base scenario, the controllers to compare, the number of
samples, a seed and distributions over dotted scenario fields (:mod:`neuroadapt.studies.sampling`)::

    name = "deadzone"
    samples = 64
    seed = 2021
    chunk_size = 8
    controllers = ["pid", "adaptive", "slnn", "mlnn"]
    variant = "thesis"
    # match_effort = 3.0        # target RMS torque [N m], see below

    [base]
    preset = "thesis-2link"      # or: file = "scenario.toml" (relative to the sweep file)
    [base.overrides]
    "simulation.horizon" = 10.0

    [[params]]
    path = "actuator.deadzone.d_plus"
    kind = "uniform"
    low = 0.25
    high = 0.45

Row ``(i, c)`` of the result is a pure function of the sweep definition, the sample
index i and the controller c: sample i draws from ``SeedSequence([seed, i])``
(:func:`neuroadapt.studies.sampling.overrides`).  Hence results do not depend on the chunk
size, the scheduler or the number of workers, any sample can be replayed alone
(:func:`replay`), and an interrupted sweep resumes to the very same table.

Work is cut into chunks of ``chunk_size`` samples (all controllers of a sample in the
same chunk).  Each finished chunk is written at once to ``DIR/parts/`` as a Parquet
file (temporary name, then an atomic rename), so a killed driver loses at most the
chunks in flight; ``DIR/sweep.json`` holds the definition, its hash and the resolved
base scenarios, and a rerun on the same ``DIR`` skips the finished chunks.  A bounded
subset of the sample scenarios is validated before anything is written (:func:`plan`), the
others in their chunk before it is simulated (:func:`run_chunk`): a chunk holding an invalid
sample is never written, and the sweep stops naming the sample and the field.

Fair comparison.  With ``match_effort = T`` each controller's feedback gains are first
scaled by one factor s (:func:`neuroadapt.studies.effort.match_effort`, bisection on log s)
so that its RMS torque on the nominal scenario is T within ``effort_rtol``; all
samples then use the scaled gains.  The bisection searches s in ``effort_bracket``
(default [0.01, 100], per controller too), where RMS τ(s) must be monotone.
"""

from __future__ import annotations

from ..._config import Config  # noqa: F401
from ..._extras import callable_module  # noqa: F401
from ..._kernels import _source_hash  # noqa: F401
from ..._version import __version__  # noqa: F401
from ...definitions.controllers import KINDS  # noqa: F401
from ...errors import ScenarioError, SimulationDiverged, did_you_mean  # noqa: F401
from ...simulation.scenario.files import read_toml  # noqa: F401
from ...simulation.scenario.schema import Scenario  # noqa: F401
from ...simulation.simulate import assemble, simulate, simulate_batch  # noqa: F401
from .. import _outdir, sampling  # noqa: F401
from .._base import BaseSpec  # noqa: F401
from .chunk import _ADAPTER, _FIXED, _flat, _metric_columns, run_chunk  # noqa: F401
from .executors import CONNECT_TIMEOUT_S, Done, _dask, _local, _progress, _submit, drain, parse_scheduler  # noqa: F401
from .plan import (  # noqa: F401
    FORMAT,
    UPFRONT_SAMPLES,
    Plan,
    _base_scenario,
    _digest,
    _invalid,
    _match,
    _prefix,
    plan,
    sample_scenario,
)
from .spec import ControllerSpec, SweepDef, _check_bracket, default_out, from_dict, load  # noqa: F401
from .store import (  # noqa: F401
    _CORE_METRICS,
    MANIFEST,
    PARTS,
    SAMPLES,
    _atomic_write,
    _input_dtype,
    _manifest,
    _open_dir,
    assemble_table,
    finished_chunks,
    load_plan,
    part_path,
    write_part,
    write_table,
)
from .study import SweepResult, replay, run, sweep  # noqa: F401


def _call(*args, **kwargs):
    """``neuroadapt.sweep(...)``: the public API function, which writes the report too.

    It is a face (:func:`neuroadapt.faces.api.sweep`); this module is a study and imports no face,
    so calling the module is the one documented delegate upwards (checked by ``tests/test_layers.py``).
    """
    from ...faces import api as _api

    return _api.sweep(*args, **kwargs)



callable_module(__name__, _call)
