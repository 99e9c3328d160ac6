"""One chunk of a sweep: its samples simulated into rows (it runs in a worker process)."""

from __future__ import annotations

import math
from typing import Any

from pydantic import TypeAdapter

from ..._kernels import _source_hash
from ...errors import ScenarioError
from ...simulation.scenario.schema import Scenario
from ...simulation.simulate import simulate_batch
from .. import sampling
from .plan import _invalid

_FIXED = ("sample", "controller", "kind", "variant", "status", "t_diverged", "message")



_ADAPTER = TypeAdapter(list[sampling.Param])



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
    from ...definitions.laws.python import code_allowed, set_code_allowed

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
