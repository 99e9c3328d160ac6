"""A sweep's folder: the manifest, one Parquet part per chunk, and the assembled sample table."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Callable

from ..._kernels import _source_hash
from ..._version import __version__
from ...errors import ScenarioError
from ...simulation.scenario.schema import Scenario
from .. import _outdir, sampling
from .chunk import _FIXED
from .plan import FORMAT, Plan, _match
from .spec import from_dict

MANIFEST = "sweep.json"



PARTS = "parts"



SAMPLES = "samples.parquet"



#: Metrics of every run (present as columns even if every run diverged).
_CORE_METRICS = ("ise", "iae", "itae", "raw_ise", "raw_iae", "raw_itae", "int_tau2", "tv_u", "rms_e", "rms_r",
                 "rms_tau", "max_tau", "max_e")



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
    empty nor a sweep folder is refused (:func:`neuroadapt.studies._outdir.check_resume`)."""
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
