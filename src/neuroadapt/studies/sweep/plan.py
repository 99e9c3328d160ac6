"""A sweep's plan: the base scenarios, the samples (seeds) and the digest that names them."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

from ..._kernels import _source_hash
from ..._version import __version__
from ...definitions.controllers import KINDS
from ...errors import ScenarioError
from ...simulation.scenario.schema import Scenario
from ...simulation.simulate import assemble
from .. import sampling
from .spec import ControllerSpec, SweepDef

FORMAT = 1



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
        from ...definitions.laws.python import code_allowed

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
    (:func:`neuroadapt.studies.sampling.extremes`: low and high, the values of a choice or grid;
    none for a normal) with the other parameters as drawn for sample 0.  The remaining
    samples are validated by :func:`run_chunk`, in their chunk, before it is simulated
    (each base scenario is also packed, :func:`neuroadapt.simulation.simulate.assemble`, so that a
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
    from ..effort import match_effort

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



# ---- replay -----------------------------------------------------------------------------
def sample_scenario(p: Plan, index: int, label: str) -> Scenario:
    """The scenario of sample ``index`` for controller ``label``."""
    if not 0 <= index < p.definition.samples:
        raise ScenarioError(f"sample {index} does not exist (allowed: 0 … {p.definition.samples - 1})")
    if label not in p.bases:
        raise ScenarioError(f"controller {label!r} is not in this sweep (allowed: {', '.join(p.bases)})")
    return sampling.sample(p.bases[label], p.definition.params, p.definition.seed, index)
