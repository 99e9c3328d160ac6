"""Monte Carlo robustness sweeps: many sampled scenarios × several controllers.

``neuroadapt.sweep("deadzone.toml", out="sweep-deadzone")`` (the module itself is callable:
:func:`neuroadapt._api.sweep`) runs or resumes one (:func:`sweep`), writes its report
(:func:`neuroadapt.sweep_report.write_outputs`) and returns a :class:`SweepResult` (the
samples and the summary as DataFrames); ``neuroadapt sweep FILE`` calls the same function.  It
needs the ``sweep`` extra: ``pip install "neuroadapt[sweep]"``.

A sweep file (TOML) names a base scenario, the controllers to compare, the number of
samples, a seed and distributions over dotted scenario fields (:mod:`neuroadapt.sampling`)::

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
(:func:`neuroadapt.sampling.overrides`).  Hence results do not depend on the chunk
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
scaled by one factor s (:func:`neuroadapt.effort.match_effort`, bisection on log s)
so that its RMS torque on the nominal scenario is T within ``effort_rtol``; all
samples then use the scaled gains.  The bisection searches s in ``effort_bracket``
(default [0.01, 100], per controller too), where RMS τ(s) must be monotone.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator, Literal

import numpy as np
from pydantic import Field, TypeAdapter, ValidationError, field_validator, model_validator

from . import _outdir, sampling
from ._version import __version__
from ._base import BaseSpec
from ._config import Config
from ._kernels import _source_hash
from .controllers import KINDS
from .errors import ScenarioError, SimulationDiverged, did_you_mean
from .scenario import Scenario, read_toml
from .simulate import assemble, simulate, simulate_batch

FORMAT = 1
MANIFEST = "sweep.json"
PARTS = "parts"
SAMPLES = "samples.parquet"

#: Metrics of every run (present as columns even if every run diverged).
_CORE_METRICS = ("ise", "iae", "itae", "raw_ise", "raw_iae", "raw_itae", "int_tau2", "tv_u", "rms_e", "rms_r",
                 "rms_tau", "max_tau", "max_e")
_FIXED = ("sample", "controller", "kind", "variant", "status", "t_diverged", "message")
_ADAPTER = TypeAdapter(list[sampling.Param])


# ---- definition ---------------------------------------------------------------------
def _check_bracket(v):
    if v is not None and not (len(v) == 2 and 0 < v[0] < v[1]):
        raise ValueError(f"effort_bracket = {v} must be [lo, hi] with 0 < lo < hi")
    return v


class ControllerSpec(Config):
    """One compared controller: its kind, variant, label and own overrides."""

    kind: str = Field(description="Controller kind (neuroadapt.controllers.available()).")
    variant: Literal["thesis", "corrected"] | None = Field(None, description="slnn / mlnn variant.")
    label: str | None = Field(None, description="Name in the tables (default: the kind).")
    overrides: dict[str, Any] = Field({}, description="Overrides of this controller only, e.g. controller.K.")
    effort_bracket: list[float] | None = Field(
        None, description="Gain-scale bracket [lo, hi] of effort matching for this controller.")

    @field_validator("effort_bracket")
    @classmethod
    def _bracket(cls, v):
        return _check_bracket(v)

    @field_validator("kind")
    @classmethod
    def _kind(cls, v):
        if v not in KINDS:
            raise ValueError(f"controller kind {v!r} does not exist{did_you_mean(v, KINDS)} "
                             f"(allowed: {', '.join(KINDS)})")
        return v

    @property
    def name(self) -> str:
        return self.label or self.kind


class SweepDef(Config):
    """A sweep file, validated."""

    name: str = Field("sweep", description="Name of the sweep (default output folder sweep-NAME).")
    description: str = Field("", description="Free text shown in the report.")
    base: BaseSpec
    controllers: list[ControllerSpec] = Field(min_length=1, description="Controllers to compare.")
    variant: Literal["thesis", "corrected"] | None = Field(
        None, description="Default variant of slnn / mlnn controllers given without one.")
    samples: int = Field(ge=1, le=10_000_000, description="Number of samples.")
    seed: int = Field(0, ge=0, description="Sweep seed; sample i draws from SeedSequence([seed, i]).")
    chunk_size: int = Field(16, ge=1, description="Samples per chunk (one Parquet part file each).")
    match_effort: float | None = Field(None, gt=0, description="Target RMS torque [N m] for effort matching.")
    effort_rtol: float = Field(0.01, gt=0, lt=1, description="Relative tolerance of effort matching.")
    effort_bracket: list[float] = Field(
        [0.01, 100.0], description="Gain-scale bracket [lo, hi] of the effort-matching bisection.")
    params: list[sampling.Param] = Field([], description="Distributions over dotted scenario fields.")

    @field_validator("controllers", mode="before")
    @classmethod
    def _plain_names(cls, v):
        if isinstance(v, list):
            return [{"kind": c} if isinstance(c, str) else c for c in v]
        return v

    @field_validator("effort_bracket")
    @classmethod
    def _bracket(cls, v):
        return _check_bracket(v)

    @model_validator(mode="after")
    def _labels(self):
        names = [c.name for c in self.controllers]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"controller labels must be unique, {', '.join(dup)} repeats; give each a label")
        return self


def default_out(d: SweepDef) -> Path:
    """The default output folder ``sweep-NAME``, in the current folder: every run of
    characters of the name other than ASCII letters, digits, ``.``, ``_`` and ``-``
    becomes one ``_`` (a name like ``x/../../escaped`` cannot leave the current folder),
    cut to 100 characters."""
    safe = re.sub(r"[^A-Za-z0-9._-]+", "_", d.name)[:100]
    return Path(f"sweep-{safe}")


def load(path: str | Path) -> tuple[SweepDef, Path]:
    """Read and validate a sweep file; returns the definition and the file's folder."""
    path = Path(path)
    data = read_toml(path, "sweep file")
    return from_dict(data, source=str(path)), path.resolve().parent


def from_dict(data: dict, source: str = "sweep") -> SweepDef:
    """Validate a sweep definition given as a dict."""
    try:
        return SweepDef.model_validate(data)
    except ValidationError as err:
        raise ScenarioError.from_validation(err, model=SweepDef, what=f"sweep file {source}") from None


# ---- plan: resolved bases, hash -----------------------------------------------------
@dataclass(frozen=True)
class Plan:
    """A validated sweep ready to run: one base scenario per controller label."""

    definition: SweepDef
    bases: dict[str, Scenario]
    effort: dict[str, dict]
    digest: str

    @property
    def labels(self) -> list[str]:
        return list(self.bases)

    @property
    def n_chunks(self) -> int:
        return -(-self.definition.samples // self.definition.chunk_size)

    def chunk_range(self, k: int) -> range:
        cs = self.definition.chunk_size
        return range(k * cs, min((k + 1) * cs, self.definition.samples))

    def payload(self) -> dict:
        """Everything a worker needs, as plain data (for any process or machine)."""
        d = self.definition
        from .laws.python import code_allowed

        return {"seed": d.seed, "chunk_size": d.chunk_size, "samples": d.samples, "kernels": _source_hash(),
                "allow_code": code_allowed(),  # the driver's: a worker runs the code it may run
                "params": [p.model_dump(mode="json") for p in d.params],
                "controllers": [{"label": c.name, "kind": c.kind,
                                 "variant": getattr(self.bases[c.name].controller, "variant", None)}
                                for c in d.controllers],
                "bases": {k: s.to_dict() for k, s in self.bases.items()}}


def _base_scenario(d: SweepDef, folder: Path | None, c: ControllerSpec) -> Scenario:
    variants = KINDS[c.kind].variants
    variant = c.variant or (d.variant if variants else None)
    if variant is not None and not variants:
        with_variants = " and ".join(k for k, law in KINDS.items() if law.variants)
        raise ScenarioError(f"controller {c.name!r}: variant applies to {with_variants} only, not to {c.kind!r}")
    s = d.base.scenario(folder, c.kind, variant)
    return s.with_overrides(c.overrides)


def _digest(d: SweepDef, bases: dict[str, Scenario]) -> str:
    blob = json.dumps({"format": FORMAT, "version": __version__, "kernels": _source_hash(),
                       "definition": d.model_dump(mode="json"),
                       "bases": {k: s.to_dict() for k, s in bases.items()}}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:20]


def _prefix(err: ScenarioError, where: str) -> ScenarioError:
    return ScenarioError(f"{where}: {err}", err.problems)


#: Samples whose scenarios :func:`plan` builds and validates up front, per controller;
#: every other sample is validated in its chunk, before the chunk is simulated.
UPFRONT_SAMPLES = 64


def _invalid(err: ScenarioError, i: int, name: str) -> ScenarioError:
    return _prefix(err, f"sample {i} (controller {name!r}) is not a valid scenario; narrow the distributions")


def plan(d: SweepDef, folder: Path | None = None, match: bool = True) -> Plan:
    """Resolve and check a sweep: base scenarios, parameter paths, sample scenarios.

    Checked here, before anything is written, for every controller: the first
    :data:`UPFRONT_SAMPLES` samples, and each parameter at each end of its distribution
    (:func:`neuroadapt.sampling.extremes`: low and high, the values of a choice or grid;
    none for a normal) with the other parameters as drawn for sample 0.  The remaining
    samples are validated by :func:`run_chunk`, in their chunk, before it is simulated
    (each base scenario is also packed, :func:`neuroadapt.simulate.assemble`, so that a
    law in Python is imported, or refused, before anything is written):
    a chunk holding an invalid sample is never written.  With ``match_effort`` (and
    ``match``) the gains are scaled (this simulates the nominal scenarios).
    """
    bases: dict[str, Scenario] = {}
    for c in d.controllers:
        try:
            bases[c.name] = _base_scenario(d, folder, c)
            sampling.check(bases[c.name], d.params)
            assemble(bases[c.name])  # packs as a run does: a law in Python is imported (or refused) here
        except ScenarioError as err:
            raise _prefix(err, f"controller {c.name!r}") from None
    for name, b in bases.items():
        for i in range(min(d.samples, UPFRONT_SAMPLES)):
            try:
                sampling.sample(b, d.params, d.seed, i)
            except ScenarioError as err:
                raise _invalid(err, i, name) from None
        for q in d.params:
            for v in sampling.extremes(q):
                try:
                    b.with_overrides(sampling.overrides(b, d.params, d.seed, 0, fixed={q.path: v}))
                except ScenarioError as err:
                    raise _prefix(err, f"parameter {q.path!r} at {v!r}, an end of its distribution "
                                       f"(controller {name!r}), gives an invalid scenario; narrow "
                                       "the distribution") from None
    digest = _digest(d, bases)
    effort: dict[str, dict] = {}
    if d.match_effort is not None and match:
        bases, effort = _match(d, bases)
    return Plan(d, bases, effort, digest)


def _match(d: SweepDef, bases: dict[str, Scenario]) -> tuple[dict[str, Scenario], dict[str, dict]]:
    from .effort import match_effort

    out, info = {}, {}
    brackets = {c.name: c.effort_bracket or d.effort_bracket for c in d.controllers}
    for name, b in bases.items():
        try:
            out[name], info[name] = match_effort(b, d.match_effort, rtol=d.effort_rtol,
                                                 bracket=tuple(brackets[name]))
        except ScenarioError as err:
            raise _prefix(err, f"match_effort, controller {name!r}") from None
        info[name]["target_rms_tau"] = d.match_effort
    return out, info


# ---- one chunk (runs on any worker) -------------------------------------------------
def _flat(prefix: str, value: Any) -> dict[str, Any]:
    if isinstance(value, (list, tuple)):
        return {f"{prefix}.{j}": v for j, v in enumerate(value)}
    return {prefix: value}


def _metric_columns(m: dict) -> dict[str, float]:
    out = {}
    for k, v in m.items():
        if isinstance(v, bool):
            continue
        if isinstance(v, (int, float)):
            out[k] = float(v)
        elif k.endswith("_joint") and isinstance(v, list) and all(isinstance(x, (int, float)) for x in v):
            out.update({f"{k}.{j}": float(x) for j, x in enumerate(v)})
    return out


def run_chunk(payload: dict, k: int) -> list[dict]:
    """Rows of chunk ``k`` (samples ``k·chunk_size …``), one per sample × controller.

    A pure function of ``payload`` and ``k``: the same rows on any worker, in any order.
    A worker whose kernel sources differ from the driver's refuses (its rows could differ).
    Every scenario of the chunk is built and validated before any is simulated; an
    invalid one raises :class:`ScenarioError` naming the sample, the controller and the
    field.
    """
    if payload["kernels"] != _source_hash():
        raise RuntimeError(f"this worker's neuroadapt kernels ({_source_hash()}) differ from the driver's "
                           f"({payload['kernels']}); install the same neuroadapt on every worker")
    params = _ADAPTER.validate_python(payload["params"])
    bases = {name: Scenario.from_dict(b) for name, b in payload["bases"].items()}
    cs = payload["chunk_size"]
    indices = range(k * cs, min((k + 1) * cs, payload["samples"]))
    scenarios, rows = [], []
    for i in indices:
        for c in payload["controllers"]:
            base = bases[c["label"]]
            over = sampling.overrides(base, params, payload["seed"], i)
            try:
                scenarios.append(base.with_overrides(over))
            except ScenarioError as err:
                raise _invalid(err, i, c["label"]) from None
            inputs: dict[str, Any] = {}
            for path, v in over.items():
                inputs.update(_flat(f"in:{path}", v))
            rows.append({"sample": i, "controller": c["label"], "kind": c["kind"], "variant": c["variant"] or "",
                         **inputs})
    from .laws.python import code_allowed, set_code_allowed

    allowed = code_allowed()
    set_code_allowed(allowed and payload.get("allow_code", True))  # the driver's decision, for its chunks
    try:
        items = simulate_batch(scenarios)
    finally:
        set_code_allowed(allowed)
    for row, item in zip(rows, items):
        row["status"] = item.status
        row["t_diverged"] = math.nan if item.t_diverged is None else float(item.t_diverged)
        row["message"] = item.message or ""
        row.update(_metric_columns(item.metrics))
    return rows


# ---- files ----------------------------------------------------------------------------
def _atomic_write(path: Path, write: Callable[[Path], None]) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def part_path(out: Path, k: int) -> Path:
    return Path(out) / PARTS / f"chunk-{k:06d}.parquet"


def write_part(out: Path, k: int, rows: list[dict]) -> None:
    """Write chunk ``k`` atomically (temporary file, then rename)."""
    import pandas as pd

    df = pd.DataFrame.from_records(rows)
    _atomic_write(part_path(out, k), lambda p: df.to_parquet(p, index=False))


def _manifest(p: Plan) -> dict:
    return {"format": FORMAT, "digest": p.digest, "version": __version__, "kernels": _source_hash(),
            "n_chunks": p.n_chunks, "definition": p.definition.model_dump(mode="json"),
            "bases": {k: s.to_dict() for k, s in p.bases.items()}, "effort": p.effort}


def _open_dir(p: Plan, out: Path) -> Plan:
    """Create ``out`` for ``p``, or check that it holds the same sweep (then reuse its
    resolved bases, so effort matching is not repeated).  A folder that is neither new,
    empty nor a sweep folder is refused (:func:`neuroadapt._outdir.check_resume`)."""
    mf = out / MANIFEST
    _outdir.check_resume(out, "sweep", own=lambda f: (f / MANIFEST).is_file())
    if mf.exists():
        old = json.loads(mf.read_text())
        if old.get("digest") != p.digest:
            raise ScenarioError(
                f"{out} holds a different sweep (definition hash {old.get('digest')}, this sweep {p.digest}"
                + ("" if old.get("kernels") == _source_hash() else ", computed by other kernel sources")
                + "); give another --out or remove that folder")
        bases = {k: Scenario.from_dict(old["bases"][k]) for k in p.labels}
        return Plan(p.definition, bases, old.get("effort", {}), p.digest)
    if out.exists() and any(f.name != _outdir.MARKER for f in out.iterdir()):
        raise ScenarioError(f"{out} exists, is not empty and holds no sweep ({MANIFEST} missing); "
                            "give another --out")
    if p.definition.match_effort is not None and not p.effort:
        bases, effort = _match(p.definition, p.bases)
        p = Plan(p.definition, bases, effort, p.digest)
    # the manifest first: a driver killed here leaves an empty folder or a resumable one
    _outdir.create(out, "sweep")
    _atomic_write(mf, lambda f: f.write_text(json.dumps(_manifest(p), indent=1, sort_keys=True)))
    (out / PARTS).mkdir(exist_ok=True)
    return p


def finished_chunks(out: Path, n_chunks: int) -> set[int]:
    """Chunks whose part file exists (temporary files of killed runs are ignored)."""
    return {k for k in range(n_chunks) if part_path(out, k).exists()}


def load_plan(out: str | Path) -> Plan:
    """The plan stored in a sweep folder."""
    mf = Path(out) / MANIFEST
    if not mf.exists():
        raise ScenarioError(f"{out} is not a sweep folder ({MANIFEST} missing)")
    m = json.loads(mf.read_text())
    d = from_dict(m["definition"], source=str(mf))
    bases = {c.name: Scenario.from_dict(m["bases"][c.name]) for c in d.controllers}
    return Plan(d, bases, m.get("effort", {}), m["digest"])


# ---- the table ------------------------------------------------------------------------
def _input_dtype(p) -> str:
    if isinstance(p, (sampling.Uniform, sampling.Normal, sampling.LogUniform)) or p.mode == "scale":
        return "float64"
    if isinstance(p, sampling.Integers):
        return "int64"
    vals = [x for v in p.values for x in (v if isinstance(v, list) else [v])]
    if all(isinstance(x, bool) for x in vals):
        return "bool"
    if all(isinstance(x, int) and not isinstance(x, bool) for x in vals):
        return "int64"
    if all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in vals):
        return "float64"
    return "str"


def assemble_table(p: Plan, out: Path):
    """All part files as one table, with fixed dtypes and a deterministic row order
    (sample, then controller in the order of the sweep file)."""
    import pandas as pd

    parts = [pd.read_parquet(part_path(out, k)) for k in range(p.n_chunks)]
    df = pd.concat(parts, ignore_index=True, sort=False)
    order = {name: j for j, name in enumerate(p.labels)}
    df = df.sort_values(["sample", "controller"], key=lambda s: s.map(order) if s.name == "controller" else s,
                        kind="stable").reset_index(drop=True)
    by_param = {f"in:{q.path}": q for q in p.definition.params}
    inputs = [c for q in p.definition.params for c in df.columns
              if c == f"in:{q.path}" or c.startswith(f"in:{q.path}.")]
    for m in _CORE_METRICS:
        if m not in df.columns:
            df[m] = math.nan
    metrics = sorted(c for c in df.columns if c not in _FIXED and not c.startswith("in:"))
    df = df[list(_FIXED) + inputs + metrics]
    df["sample"] = df["sample"].astype("int64")
    for c in ("controller", "kind", "variant", "status", "message"):
        df[c] = df[c].astype(str)
    for c in inputs:
        dt = _input_dtype(by_param[c.rsplit(".", 1)[0] if c not in by_param else c])
        df[c] = df[c].astype(str) if dt == "str" else df[c].astype(dt)
    for c in metrics + ["t_diverged"]:
        df[c] = df[c].astype("float64")
    return df


def write_table(df, path: Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(df, preserve_index=False)
    _atomic_write(Path(path), lambda f: pq.write_table(table, f))


# ---- execution ----------------------------------------------------------------------
Done = Callable[[int, list[dict]], None]

#: Seconds ``--scheduler tcp://…`` waits for the Dask scheduler before giving up.
CONNECT_TIMEOUT_S = 5.0


def _local(payload: dict, todo: list[int], workers: int, done: Done) -> None:
    if workers <= 1:
        for k in todo:
            done(k, run_chunk(payload, k))
        return
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    pool = ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn"))
    try:
        futs = {pool.submit(run_chunk, payload, k): k for k in todo}
        for f in as_completed(futs):
            done(futs.pop(f), f.result())
    finally:  # on an error, chunks not started are dropped
        pool.shutdown(wait=True, cancel_futures=True)


def parse_scheduler(scheduler: str) -> tuple[str, int | None]:
    """``"local"`` / ``"local:N"`` → ``("local", N)``; ``"tcp://HOST:PORT"`` → ``("tcp", None)``."""
    if scheduler == "local" or scheduler.startswith("local:"):
        n = scheduler.partition(":")[2]
        if n and not (n.isdigit() and int(n) >= 1):
            raise ScenarioError(f"--scheduler {scheduler!r}: expected local:N with N >= 1 workers")
        return "local", int(n) if n else None
    if scheduler.startswith("tcp://") and len(scheduler) > len("tcp://"):
        return "tcp", None
    raise ScenarioError(f"--scheduler {scheduler!r}: expected tcp://HOST:PORT or local:N")


def drain(futures: list, chunks: list[int], done: Done) -> None:
    """Call ``done(k, rows)`` for each Dask future (of chunk ``chunks[j]`` for
    ``futures[j]``) as it completes, then drop the future and its rows, so that the
    cluster forgets a chunk once its part file is written: a worker lost later does not
    recompute it.  ``futures`` is emptied: this function holds the only references."""
    from dask.distributed import as_completed

    chunk = {f.key: k for f, k in zip(futures, chunks, strict=True)}
    pending = as_completed(futures)
    futures.clear()
    for f in pending:
        rows = f.result()
        done(chunk.pop(f.key), rows)
        f.release()
        del f, rows


@contextlib.contextmanager
def _dask(scheduler: str, workers: int | None) -> Iterator[Any]:
    """A Dask client: of a new LocalCluster on loopback (``local:N``) or of the scheduler at
    ``tcp://…`` (waiting at most :data:`CONNECT_TIMEOUT_S`); closed on exit."""
    from dask.distributed import Client, LocalCluster

    cluster = None
    kind, n = parse_scheduler(scheduler)
    if kind == "local":
        # one compute lane per worker process: numba's threads too (results do not depend on it)
        cluster = LocalCluster(n_workers=n or workers or os.cpu_count() or 1, threads_per_worker=1,
                               processes=True, host="127.0.0.1", dashboard_address=None,
                               env={"NUMBA_NUM_THREADS": "1"})
        client = Client(cluster)
    else:
        try:
            client = Client(scheduler, timeout=f"{CONNECT_TIMEOUT_S}s")
        except (OSError, TimeoutError) as err:
            raise ScenarioError(f"--scheduler {scheduler!r}: cannot reach the Dask scheduler ({err}); "
                                "nothing was written") from None
    try:
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _submit(client, payload: dict, todo: list[int], digest: str) -> list:
    return [client.submit(run_chunk, payload, k, key=f"neuroadapt-sweep-{digest}-{k}", retries=3) for k in todo]


def _progress(completed: int, enabled: bool):
    """A rich progress bar: samples done, rate and ETA over this run (chunks of a resumed
    run that were already done count as done, not in the rate)."""
    import datetime

    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, ProgressColumn, TextColumn, TimeElapsedColumn
    from rich.text import Text

    class RateEta(ProgressColumn):
        # chunks finish in bursts: rich's windowed speed would swing, so rate = done / elapsed
        def render(self, task):
            done, elapsed = task.completed - completed, task.elapsed or 0.0
            if done <= 0 or elapsed <= 0:
                return Text("– samples/s, ETA –")
            rate = done / elapsed
            eta = datetime.timedelta(seconds=round((task.total - task.completed) / rate))
            return Text(f"{rate:.3g} samples/s, ETA {eta}")

    return Progress(TextColumn("[bold]sweep"), BarColumn(), MofNCompleteColumn(), TextColumn("samples"),
                    TimeElapsedColumn(), RateEta(), console=Console(stderr=True), disable=not enabled)


def run(d: SweepDef, out: str | Path, folder: Path | None = None, scheduler: str | None = None,
        workers: int | None = None, progress: bool = True,
        report: Callable[[Plan, Any, Path], Any] | None = None) -> Path:
    """Run (or resume) a sweep into ``out``: its chunks and ``samples.parquet``.

    Parameters
    ----------
    d : SweepDef
        The sweep (:func:`load`).
    out : path
        Output folder; a rerun on the same folder skips finished chunks.
    folder : Path, optional
        Folder that a relative ``base.file`` is relative to.
    scheduler : str, optional
        None: this machine, through :func:`neuroadapt.simulate_batch` (``workers`` > 1:
        that many processes); ``"tcp://HOST:PORT"``: an existing Dask cluster;
        ``"local:N"``: a Dask ``LocalCluster`` of N worker processes on loopback.
    workers : int, optional
        Local processes (no scheduler), or LocalCluster workers for ``"local"``.
    progress : bool
        Show a progress bar (samples done, rate, ETA) on stderr.
    report : callable, optional
        The report writer, called as ``report(plan, samples, out)`` once ``samples.parquet``
        is written: the faces pass :func:`neuroadapt.sweep_report.write_outputs` (summary,
        figures and the HTML report); this study only computes.
    """
    if workers is not None and workers < 1:
        raise ScenarioError(f"--workers {workers}: must be >= 1")
    if scheduler is not None:
        parse_scheduler(scheduler)
    out = Path(out)
    p = plan(d, folder, match=False)
    # the scheduler is reached before the folder is made: an unreachable one leaves nothing
    resume = (out / MANIFEST).exists()
    all_done = resume and len(finished_chunks(out, p.n_chunks)) == p.n_chunks
    dask = _dask(scheduler, workers) if scheduler is not None and not all_done else contextlib.nullcontext()
    with dask as client:
        p = _open_dir(p, out)
        (out / PARTS).mkdir(exist_ok=True)
        _outdir.remove_stale(out / PARTS)  # part files a killed run was writing
        finished = finished_chunks(out, p.n_chunks)
        todo = [k for k in range(p.n_chunks) if k not in finished]
        done_samples = sum(len(p.chunk_range(k)) for k in finished)
        payload = p.payload()
        with _progress(done_samples, progress) as bar:
            task = bar.add_task("sweep", total=d.samples, completed=done_samples)

            def done(k: int, rows: list[dict]) -> None:
                write_part(out, k, rows)
                bar.advance(task, len(p.chunk_range(k)))

            if todo and client is None:
                _local(payload, todo, workers or 1, done)
            elif todo:
                drain(_submit(client, payload, todo, p.digest), todo, done)
    df = assemble_table(p, out)
    write_table(df, out / SAMPLES)
    if report is not None:
        report(p, df, out)
    return out


# ---- replay -----------------------------------------------------------------------------
def sample_scenario(p: Plan, index: int, label: str) -> Scenario:
    """The scenario of sample ``index`` for controller ``label``."""
    if not 0 <= index < p.definition.samples:
        raise ScenarioError(f"sample {index} does not exist (allowed: 0 … {p.definition.samples - 1})")
    if label not in p.bases:
        raise ScenarioError(f"controller {label!r} is not in this sweep (allowed: {', '.join(p.bases)})")
    return sampling.sample(p.bases[label], p.definition.params, p.definition.seed, index)


def replay(out: str | Path, index: int, label: str | None = None) -> list[dict]:
    """Re-simulate sample ``index`` alone (every controller, or ``label``) and compare
    with its stored rows.

    Returns one dict per controller: ``controller``, ``scenario``, ``result`` (the
    :class:`~neuroadapt.Result` or None if it diverged), ``status``, ``t_diverged``,
    ``replayed`` (metric columns), ``stored`` (the row, or None if its chunk is not
    finished) and ``identical`` (every stored metric equal to the bit).
    """
    import pandas as pd

    p = load_plan(out)
    labels = [label] if label is not None else p.labels
    scen = {lb: sample_scenario(p, index, lb) for lb in labels}
    k = index // p.definition.chunk_size
    part = part_path(Path(out), k)
    stored = pd.read_parquet(part) if part.exists() else None
    res = []
    for lb in labels:
        try:
            r = simulate(scen[lb])
            status, t_div, cols = "ok", math.nan, _metric_columns(r.metrics)
        except SimulationDiverged as err:
            r, status, t_div, cols = None, "diverged", err.t, {}
        row = None
        if stored is not None:
            sel = stored[(stored["sample"] == index) & (stored["controller"] == lb)]
            row = sel.iloc[0].to_dict() if len(sel) else None
        identical = None
        if row is not None:
            same_t = (math.isnan(t_div) and math.isnan(row["t_diverged"])) or t_div == row["t_diverged"]
            keys = [c for c in row if c not in _FIXED and not c.startswith("in:")
                    and not (isinstance(row[c], float) and math.isnan(row[c]))]
            identical = (row["status"] == status and same_t and set(keys) == set(cols)
                         and all(np.float64(row[c]) == np.float64(cols[c]) for c in keys))
        res.append({"controller": lb, "scenario": scen[lb], "result": r, "status": status, "t_diverged": t_div,
                    "replayed": cols, "stored": row, "identical": identical})
    return res


# ---- the Python API: neuroadapt.sweep(...) ----------------------------------------------
@dataclass(frozen=True)
class SweepResult:
    """The outcome of :func:`sweep`.

    Attributes
    ----------
    out : Path
        The sweep folder (``samples.parquet``, ``sweep.json``, ``parts/`` and, with
        a ``report`` writer, ``summary.csv``, ``report.html``, ``figures/``).
    plan : Plan
        The resolved sweep (base scenario per controller label, effort scales).
    samples : pandas.DataFrame
        One row per sample × controller: inputs ``in:<path>``, ``status``, every metric.
    """

    out: Path
    plan: Plan
    samples: Any

    @property
    def summary(self):
        """Per controller × metric: n, divergence rate, mean, std, median, 5 / 95 % quantiles,
        worst (:func:`neuroadapt.sweep_stats.summary`)."""
        from .sweep_stats import summary

        return summary(self.samples, self.plan.labels)

    @property
    def degradation(self) -> list[dict]:
        """Where each controller's median ISE first exceeds 2 × its nominal value along each
        swept field (:func:`neuroadapt.sweep_stats.degradation`)."""
        from .sweep_stats import degradation

        return degradation(self.plan, self.samples)


def sweep(source: str | Path | dict | SweepDef, out: str | Path | None = None, scheduler: str | None = None,
          workers: int | None = None, progress: bool = False,
          report: Callable[[Plan, Any, Path], Any] | None = None) -> SweepResult:
    """Run (or resume) a Monte Carlo sweep (the study: it computes; :func:`neuroadapt._api.sweep` adds the report).

    Parameters
    ----------
    source : path, dict or SweepDef
        A sweep file (TOML; its format: this module's docstring and the README), the same
        as a dict, or a validated definition.
    out : path, optional
        Output folder (default ``sweep-NAME``); a rerun on the same folder resumes.
    scheduler, workers, progress, report
        As in :func:`run`.

    Returns
    -------
    SweepResult
        ``.samples`` (DataFrame, one row per sample × controller), ``.summary``
        (DataFrame), ``.degradation``, ``.plan``, ``.out``.

    Raises
    ------
    ScenarioError
        A bad sweep file, or the ``sweep`` extra is not installed
        (``pip install "neuroadapt[sweep]"``).
    """
    from ._extras import require

    require("sweep", "neuroadapt sweep")
    folder = None
    if isinstance(source, SweepDef):
        d = source
    elif isinstance(source, dict):
        d = from_dict(source)
    else:
        d, folder = load(source)
    out = Path(out) if out is not None else default_out(d)
    run(d, out, folder=folder, scheduler=scheduler, workers=workers, progress=progress, report=report)
    import pandas as pd

    return SweepResult(out, load_plan(out), pd.read_parquet(out / SAMPLES))


def _call(*args, **kwargs):
    """``neuroadapt.sweep(...)``: the public API function, which writes the report too.

    It is a face (:func:`neuroadapt._api.sweep`); this module is a study and imports no face,
    so calling the module is the one documented delegate upwards (checked by ``tests/test_layers.py``).
    """
    from . import _api

    return _api.sweep(*args, **kwargs)


from ._extras import callable_module  # noqa: E402  (the module itself is neuroadapt.sweep(...))

callable_module(__name__, _call)
