"""Automatic gain tuning with Optuna: the objective, constraints and a resumable study.

``neuroadapt.tune("pid-1link.toml", out="tune-pid")`` (the module itself is callable:
:func:`neuroadapt.faces.api.tune`) runs or continues a study (:func:`tune`) and writes its report
(:func:`neuroadapt.faces.reports.tune_report.write_report`), returning a :class:`TuneResult`;
``neuroadapt tune FILE`` calls the same function.  It needs the ``tune`` extra:
``pip install "neuroadapt[tune]"``.  The tune file (its format:
:mod:`neuroadapt.studies.tune.spec`) is loaded with :func:`load`.

The objective of one scenario ``s`` with metrics ``m(s)`` is

.. math:: J(s) = m_\\mathrm{err}(s) + w \\, m_\\mathrm{eff}(s),

with :math:`m_\\mathrm{err}` one of ISE = ∫‖e‖² dt, IAE = ∫Σ|e_j| dt, ITAE = ∫t Σ|e_j| dt and
:math:`m_\\mathrm{eff}` either ∫‖τ‖² dt or RMS τ.  ``robust = "none"`` tunes on
:math:`J(s_0)` of the nominal scenario; ``"mean_std"`` on
:math:`\\bar J + λ σ_J` and ``"quantile"`` on the q-quantile of :math:`J(s_i)` over the
Monte Carlo tuning set (population standard deviation, numpy's linear quantile).
A trial whose run diverges, or breaks a constraint in the nominal run or in any Monte
Carlo sample, is recorded as FAIL with the reason in its user attribute ``failure``.
With ``constraints.mode = "constrained"`` (TPE only) a trial that breaks a constraint
completes instead, with Optuna constraint values (measured − limit of the worst run),
so that the constrained TPE learns from it; the best trial is the best feasible one.
"""

from __future__ import annotations

import math
import os
import socket
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Literal

import numpy as np

from ...simulation.scenario.schema import Scenario
from ...simulation.simulate import BatchItem, simulate_batch
from .. import sampling
from .spec import EFFORTS, ERRORS, SearchParam, TuneFileError, TuneSpec, Tuning, apply, from_dict, load, start_values

#: Trial user attribute holding why a trial failed.
FAILURE = "failure"

__all__ = ["EFFORTS", "ERRORS", "FAILURE", "Infeasible", "SearchParam", "TuneFileError", "TuneSpec", "Tuning",
           "aggregate", "apply", "best", "cost", "default_storage", "evaluate", "from_dict", "load",
           "optimize", "recover_interrupted", "redact", "sample_set", "slack", "start_values", "storage_url",
           "summary", "violation"]


# ---- the objective -----------------------------------------------------------------
class Infeasible(Exception):
    """A trial diverged or broke a constraint; the message is the reason."""


def cost(spec: TuneSpec, m: dict) -> float:
    """J = m_err + w · m_eff of one run's metrics."""
    o = spec.objective
    j = float(m[o.error])
    if o.effort != "none":
        j += o.effort_weight * float(m[o.effort])
    return j


def aggregate(spec: TuneSpec, values) -> float:
    """mean + λ·std (population std) or the q-quantile of per-sample costs; the value
    itself for a nominal objective."""
    v = np.asarray(values, dtype=float)
    o = spec.objective
    if o.robust == "quantile":
        return float(np.quantile(v, o.quantile))
    if o.robust == "mean_std":
        return float(v.mean() + o.lam * v.std())
    return float(v[0])


_LIMITS = (("max_tau", "max_tau", "max |tau|"), ("max_rms_tau", "rms_tau", "RMS tau"))


def slack(spec: TuneSpec, m: dict) -> dict[str, float]:
    """Constraint values of one run: measured − limit per set constraint (≤ 0: holds)."""
    c = spec.constraints
    return {name: float(m[key]) - getattr(c, name) for name, key, _ in _LIMITS if getattr(c, name) is not None}


def violation(spec: TuneSpec, item: BatchItem, label: str) -> str | None:
    """Why a run is infeasible (divergence or a broken constraint), or None."""
    if item.status != "ok":
        return f"{label}: diverged at t = {item.t_diverged:.6g} s"
    c = spec.constraints
    for name, key, shown in _LIMITS:
        limit = getattr(c, name)
        if limit is not None and item.metrics[key] > limit:
            return f"{label}: {shown} = {item.metrics[key]:.6g} N m exceeds {name} = {limit:g}"
    return None


def sample_set(t: Tuning, scenario: Scenario, which: Literal["tune", "holdout"]) -> list[Scenario]:
    """The Monte Carlo tuning or held-out set around ``scenario`` (empty without one)."""
    mc = t.spec.monte_carlo
    if mc is None:
        return []
    seed, n = (mc.seed, mc.samples) if which == "tune" else (mc.holdout_seed, mc.holdout_samples)
    params = list(mc.param)
    return [sampling.sample(scenario, params, seed, i) for i in range(n)]


def evaluate(t: Tuning, scenario: Scenario, report: Callable[[float, int], bool] | None = None,
             constraints: dict[str, float] | None = None) -> float:
    """The objective of ``scenario`` under the tune spec.

    The nominal run, and for a robust objective every Monte Carlo sample, must not
    diverge.  With ``constraints.mode = "fail"`` they must also meet the constraints;
    with ``"constrained"`` the worst constraint value over the runs (measured − limit)
    is written into ``constraints`` (a dict) instead.  ``report(value, step)``, if given,
    receives the running aggregate after each sample and returns True to stop (pruning);
    samples are then run one at a time.

    Raises
    ------
    Infeasible
        With the reason.
    """
    spec = t.spec
    soft = spec.constraints.mode == "constrained"
    worst: dict[str, float] = {}

    def check(item: BatchItem, label: str) -> float:
        if item.status != "ok" or not soft:
            why = violation(spec, item, label)
            if why:
                raise Infeasible(why)
        for k, v in slack(spec, item.metrics).items():
            worst[k] = max(worst.get(k, -math.inf), v)
        return cost(spec, item.metrics)

    def done(value: float) -> float:
        if constraints is not None:
            constraints.update(worst)
        return value

    (nominal,) = simulate_batch([scenario])
    j0 = check(nominal, "nominal")
    if spec.objective.robust == "none":
        return done(j0)
    samples = sample_set(t, scenario, "tune")
    costs: list[float] = []
    chunks = [[s] for s in samples] if report is not None else [samples]
    for chunk in chunks:
        for item in simulate_batch(chunk):
            costs.append(check(item, f"Monte Carlo sample {len(costs)}"))
        if report is not None and report(aggregate(spec, costs), len(costs) - 1):
            raise _Pruned(len(costs))
    return done(aggregate(spec, costs))


class _Pruned(Exception):
    pass


# ---- the study -----------------------------------------------------------------------
#: Trials that count towards ``--trials``: finished ones, including constraint failures;
#: a trial interrupted by a killed worker does not count (it is failed and redone).
def counted(trial) -> bool:
    import optuna

    s = trial.state
    if s in (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED):
        return True
    return s == optuna.trial.TrialState.FAIL and FAILURE in trial.user_attrs


def default_storage(out: Path) -> str:
    """The default storage: a SQLite file in the output folder."""
    return f"sqlite:///{Path(out).resolve() / 'study.db'}"


def _parse(url: str):
    """The SQLAlchemy URL of a storage string; credentials end at the last ``@`` before
    the query (``?``), so a password may hold ``@``, ``:`` and ``/`` as typed
    (``postgresql://user:p@ss@host/db``; SQLAlchemy alone would cut it at the first
    ``@``).  Percent-escapes (``%40``) are decoded as SQLAlchemy does."""
    from urllib.parse import unquote

    from sqlalchemy.engine import make_url
    from sqlalchemy.exc import ArgumentError

    scheme, sep, rest = url.partition("://")
    main, q, query = rest.partition("?")
    cred, at, host = main.rpartition("@")
    try:
        if not (sep and at and not rest.startswith("/")):
            return make_url(url)
        user, colon, password = cred.partition(":")
        return make_url(f"{scheme}://{host}{q}{query}").set(username=unquote(user),
                                                             password=unquote(password) if colon else None)
    except ArgumentError:
        raise TuneFileError(f"--storage {scheme + '://…' if sep else '…'}: not a database URL (expected "
                            "e.g. postgresql://user:password@host:5432/db or sqlite:///study.db)") from None


def _secret(key: str) -> bool:
    return "password" in key.lower()


def storage_url(url: str) -> str:
    """The SQLAlchemy URL for ``url``: a bare ``postgresql://`` gets the psycopg2 driver
    (SQLAlchemy ≥ 2.1 would otherwise pick psycopg 3, which is not a dependency), and
    credentials are percent-escaped (a password may hold ``@``, see :func:`redact`)."""
    u = _parse(url)
    if u.drivername in ("postgresql", "postgres"):
        u = u.set(drivername="postgresql+psycopg2")
    elif u.username is None:
        return url  # as given (e.g. a SQLite path)
    return u.render_as_string(hide_password=False)


def redact(url: str) -> str:
    """``url`` as it may be shown: its password, and the value of every query parameter
    whose name holds ``password`` (``?password=…``, ``sslpassword``), as ``***``."""
    try:
        u = _parse(url)
    except TuneFileError:
        scheme, sep, _ = url.partition("://")
        return f"{scheme}://***" if sep else "***"
    hidden = {k: "***" for k in u.query if _secret(k)}
    if u.password is None and not hidden:
        return url  # nothing secret: as given
    return u.update_query_dict(hidden).render_as_string(hide_password=True).replace("=%2A%2A%2A", "=***")


def mask(text: str, url: str) -> str:
    """``text`` (e.g. a driver's error message) with the secrets of ``url`` hidden: the
    URL itself, in any of its forms, shown by :func:`redact`, and the password and
    secret query values, wherever they appear, as ``***``."""
    shown = redact(url)
    text = text.replace(url, shown)
    try:
        u = _parse(url)
        text = text.replace(storage_url(url), shown)
    except TuneFileError:
        return text
    secrets = [u.password or ""] + [v for k, vs in u.query.items() if _secret(k)
                                    for v in ([vs] if isinstance(vs, str) else vs)]
    for raw in sorted({x for x in secrets if x}, key=len, reverse=True):
        text = text.replace(raw, "***")
    return text


def _is_sqlite(url: str) -> bool:
    return url.startswith("sqlite:")


def open_study(t: Tuning, storage: str, study_name: str | None = None):
    """Create or load the study (same name ⇒ the same study continues).

    RDB storages get a heartbeat (10 s, grace 60 s): a RUNNING trial of a worker that
    stopped sending it is failed by the next worker that starts a trial.  Trials of a
    worker on this host whose process no longer exists are failed at once
    (:func:`recover_interrupted`).
    """
    import optuna

    optuna.logging.set_verbosity(optuna.logging.ERROR)  # failures are reported as trial attributes
    name = study_name or t.study_name
    for attempt in range(OPEN_ATTEMPTS):
        try:
            with warnings.catch_warnings():  # the heartbeat arguments are marked experimental
                warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
                store = optuna.storages.RDBStorage(storage_url(storage), heartbeat_interval=10, grace_period=60,
                                                   engine_kwargs=_engine_kwargs(storage))
            return optuna.create_study(storage=store, study_name=name, direction="minimize", load_if_exists=True)
        except TuneFileError:
            raise
        except Exception as err:  # bad URL, unreachable server, missing driver, a race
            if attempt + 1 < OPEN_ATTEMPTS and _racing(err):
                time.sleep(0.05 * 2 ** attempt)
                continue
            raise storage_error(err, storage, "cannot open the study storage") from None


#: Attempts to open a storage while another process creates the same one (its tables,
#: version row or study): the loser of such a race gets an integrity error and retries.
OPEN_ATTEMPTS = 8


def _racing(err: BaseException) -> bool:
    """Whether ``err`` (or its cause) is what a concurrent creation of the same storage
    or study raises: an integrity error (a row another process inserted first),
    ``DuplicatedStudyError``, or a table or row that "already exists" / a locked SQLite file."""
    import optuna
    import sqlalchemy.exc

    while err is not None:
        if isinstance(err, (sqlalchemy.exc.IntegrityError, optuna.exceptions.DuplicatedStudyError)):
            return True
        if isinstance(err, sqlalchemy.exc.DBAPIError) and any(
                s in str(err) for s in ("already exists", "database is locked")):
            return True
        err = err.__cause__ or err.__context__
    return False


def storage_error(err: BaseException, storage: str, what: str) -> TuneFileError:
    """A :class:`TuneFileError` for a storage failure, with no secret of the URL in it."""
    first = str(err).splitlines()[0] if str(err) else ""
    return TuneFileError(mask(f"--storage {redact(storage)!r}: {what}: {type(err).__name__}: {first}", storage))


def _engine_kwargs(url: str) -> dict:
    if _is_sqlite(url):
        return {"connect_args": {"timeout": 60}}
    return {"pool_pre_ping": True}


def worker_id() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _tagging(inner, wid: str):
    """``inner`` wrapped so that a new trial records its worker (user attribute ``worker``)
    in ``before_trial``, which optuna calls right after it creates the trial in the
    storage, before any sampling."""
    import optuna

    class Tagging(optuna.samplers.BaseSampler):
        def __init__(self):
            self.inner = inner

        def before_trial(self, study, trial):
            study._storage.set_trial_user_attr(trial._trial_id, "worker", wid)
            self.inner.before_trial(study, trial)

        def infer_relative_search_space(self, study, trial):
            return self.inner.infer_relative_search_space(study, trial)

        def sample_relative(self, study, trial, search_space):
            return self.inner.sample_relative(study, trial, search_space)

        def sample_independent(self, study, trial, param_name, param_distribution):
            return self.inner.sample_independent(study, trial, param_name, param_distribution)

        def after_trial(self, study, trial, state, values):
            self.inner.after_trial(study, trial, state, values)

        def reseed_rng(self):
            self.inner.reseed_rng()

    return Tagging()


#: How long a RUNNING trial without a ``worker`` attribute may stay so before it is
#: taken for one whose worker was killed between creating it and tagging it.
UNTAGGED_GRACE_S = 3.0


def recover_interrupted(study) -> list[int]:
    """Fail the RUNNING trials left by a killed worker of this host; returns their numbers.

    Every trial records its worker (``host:pid``) as the user attribute ``worker`` when it
    is created (see :func:`_tagging`).  A RUNNING trial whose worker is on this host and
    whose process no longer exists, or that is still untagged after
    :data:`UNTAGGED_GRACE_S`, can never finish: it is set to FAIL with ``interrupted`` = the reason, does
    not count towards ``--trials``, and its point is sampled anew.  Trials of workers on
    other hosts are left to the storage heartbeat.
    """
    import optuna

    host = socket.gethostname()
    done = []
    running = (optuna.trial.TrialState.RUNNING,)
    deadline = time.monotonic() + UNTAGGED_GRACE_S
    untagged = [tr for tr in study.get_trials(deepcopy=False, states=running) if "worker" not in tr.user_attrs]
    while untagged and time.monotonic() < deadline:  # a live worker tags its trial within ms
        time.sleep(0.1)
        ids = {tr._trial_id for tr in untagged}
        untagged = [tr for tr in study.get_trials(deepcopy=False, states=running)
                    if tr._trial_id in ids and "worker" not in tr.user_attrs]
    orphans = {tr._trial_id for tr in untagged}
    for tr in study.get_trials(deepcopy=False, states=running):
        w = tr.user_attrs.get("worker", "")
        h, _, pid = w.rpartition(":")
        if tr._trial_id in orphans:
            w = "(unknown: killed before it recorded itself)"
        elif h != host or not pid.isdigit() or int(pid) == os.getpid() or _alive(int(pid)):
            continue
        study._storage.set_trial_user_attr(tr._trial_id, "interrupted",
                                           f"worker {w} ended while the trial was running; failed on resume")
        try:
            study._storage.set_trial_state_values(tr._trial_id, optuna.trial.TrialState.FAIL)
        except optuna.exceptions.UpdateFinishedTrialError:
            continue
        done.append(tr.number)
    return done


def make_sampler(t: Tuning, study, storage: str):
    """The seeded sampler.  Its seed mixes the spec seed with the number of trials already
    in the study (a resumed run does not replay the first run's random draws) and, on a
    shared (non-SQLite) storage, the process id (concurrent workers draw differently)."""
    import optuna

    entropy = [t.spec.study.seed, len(study.get_trials(deepcopy=False))]
    if not _is_sqlite(storage):
        entropy.append(os.getpid())
    seed = int(np.random.SeedSequence(entropy).generate_state(1)[0])
    if t.spec.study.sampler == "tpe":
        return optuna.samplers.TPESampler(seed=seed, multivariate=True)
    return optuna.samplers.CmaEsSampler(seed=seed, warn_independent_sampling=False)


def n_counted(study) -> int:
    return sum(1 for tr in study.get_trials(deepcopy=False) if counted(tr))


def optimize(t: Tuning, storage: str, n_trials: int | None = None, study_name: str | None = None,
             on_trial: Callable[[Any, Any], None] | None = None):
    """Run trials until the study holds ``n_trials`` counted trials (default: the spec's).

    Rerunning with the same storage and study name continues the study; several
    processes may run this on one shared storage.  Returns the study.
    """
    import optuna
    import sqlalchemy.exc

    study = open_study(t, storage, study_name)
    try:
        return _optimize(t, study, storage, n_trials, on_trial)
    except (sqlalchemy.exc.SQLAlchemyError, optuna.exceptions.StorageInternalError) as err:
        raise storage_error(err, storage, "the study storage failed") from None


def _optimize(t: Tuning, study, storage: str, n_trials: int | None, on_trial):
    import optuna

    recover_interrupted(study)
    wid = worker_id()
    study.sampler = _tagging(make_sampler(t, study, storage), wid)
    if t.spec.study.pruner == "median":
        study.pruner = optuna.pruners.MedianPruner(n_startup_trials=5, n_warmup_steps=1)
    else:
        study.pruner = optuna.pruners.NopPruner()
    target = t.spec.study.trials if n_trials is None else n_trials
    for p in t.params:
        study.set_user_attr("param:" + p.name, {"path": p.path, "index": p.index, "low": p.low,
                                                "high": p.high, "log": p.log})

    def objective(trial):
        values = {p.name: trial.suggest_float(p.name, p.low, p.high, log=p.log) for p in t.params}
        scenario = apply(t.base, t.params, values)

        def report(value, step):
            trial.report(value, step)
            return trial.should_prune()

        limits: dict[str, float] = {}
        try:
            value = evaluate(t, scenario, report if t.spec.study.pruner == "median" else None, limits)
            if t.spec.constraints.mode == "constrained":
                for k, v in limits.items():
                    trial.set_constraint(k, v)
            return value
        except Infeasible as why:
            trial.set_user_attr(FAILURE, str(why))
            raise
        except _Pruned:
            raise optuna.TrialPruned() from None

    def stop(study, trial):
        if on_trial is not None:
            on_trial(study, trial)
        if n_counted(study) >= target:
            study.stop()

    remaining = target - n_counted(study)
    if remaining > 0:
        study.optimize(objective, n_trials=remaining, catch=(Infeasible,), callbacks=[stop],
                       gc_after_trial=False)
    return study


def best(t: Tuning, study) -> tuple[Scenario, Any]:
    """The best scenario and its trial.  Raises :class:`TuneFileError` if no trial completed."""
    import optuna

    done = [tr for tr in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))]
    if not done:
        raise TuneFileError(f"study {study.study_name!r} has no completed trial (every trial failed "
                            "or was pruned); widen the gain ranges or relax the constraints")
    try:
        tr = study.best_trial
    except ValueError:
        raise TuneFileError(f"study {study.study_name!r} has no feasible completed trial (every "
                            "completed trial breaks a constraint); widen the gain ranges or relax "
                            "the constraints") from None
    s = apply(t.base, t.params, tr.params)
    label = f"tuned ({t.spec.objective.error}, trial {tr.number})"
    return s.model_copy(update={"name": f"{t.base.name} {label}",
                                "description": f"{t.base.description} Gains tuned by neuroadapt tune, "
                                               f"study {study.study_name!r}, trial {tr.number}, "
                                               f"objective {tr.value!r}.".strip()}), tr


# ---- before / after -------------------------------------------------------------------
COLUMNS = ("objective", "ise", "iae", "itae", "rms_tau", "max_tau", "int_tau2")


def summary(t: Tuning, scenario: Scenario) -> dict:
    """What the before/after table shows of one scenario.

    ``objective``: the tuning objective (``nan`` if infeasible, ``reason`` says why);
    ``nominal``: the nominal run's metrics (empty if it diverged); ``holdout``: over the
    held-out Monte Carlo set, the number of samples, how many diverged and how many broke
    a constraint, and over the samples that did not diverge the aggregate of the cost
    (the objective's robust form, or the mean for a nominal objective) and each metric's
    mean, std and 90 % quantile.
    """
    (nom,) = simulate_batch([scenario])
    out: dict[str, Any] = {"nominal": {}, "holdout": {}, "objective": math.nan, "reason": None}
    if nom.status == "ok":
        out["nominal"] = {k: nom.metrics[k] for k in COLUMNS[1:]}
        out["nominal"]["cost"] = cost(t.spec, nom.metrics)
    limits: dict[str, float] = {}
    try:
        out["objective"] = evaluate(t, scenario, constraints=limits)
    except Infeasible as why:
        out["reason"] = str(why)
    broken = {k: v for k, v in limits.items() if v > 0}
    if broken:  # constrained mode: a value, but infeasible
        out["reason"] = "; ".join(f"{k} exceeded by {v:.4g} (worst run)" for k, v in broken.items())
    hold = sample_set(t, scenario, "holdout")
    if hold:
        items = simulate_batch(hold)
        ok = [i for i in items if i.status == "ok"]
        h: dict[str, Any] = {"n": len(items), "diverged": len(items) - len(ok),
                             "violated": sum(violation(t.spec, i, "") is not None for i in ok)}
        if ok:
            costs = np.array([cost(t.spec, i.metrics) for i in ok])
            h["aggregate"] = aggregate(t.spec, costs) if t.spec.objective.robust != "none" \
                else float(costs.mean())
            for k in ("cost",) + COLUMNS[1:]:
                v = costs if k == "cost" else np.array([i.metrics[k] for i in ok])
                h[k] = {"mean": float(v.mean()), "std": float(v.std()), "q90": float(np.quantile(v, 0.9))}
        out["holdout"] = h
    return out


# ---- the Python API: neuroadapt.tune(...) -----------------------------------------------
#: The files a finished tuning writes into its folder.
OUTPUTS = ("best.toml", "trials.csv", "summary.json", "history.png", "importance.png", "report.md", "report.html")


@dataclass(frozen=True)
class TuneResult:
    """The outcome of :func:`tune`.

    Attributes
    ----------
    tuning : Tuning
        The tune file, resolved (base scenario, search space).
    study : optuna.Study
        The study (``out/study.db`` unless another storage was given).
    out : Path
        The output folder.
    report : dict or None
        With ``report``: the summary written to ``summary.json`` (best trial, before /
        after on the nominal scenario and the held-out set).
    """

    tuning: Tuning
    study: Any
    out: Path
    report: dict | None

    @property
    def best(self) -> Scenario:
        """The base scenario with the best trial's gains."""
        return best(self.tuning, self.study)[0]

    @property
    def trials(self):
        """One row per trial (number, state, value, gains, failure reason) as a DataFrame."""
        import pandas as pd

        return pd.DataFrame(trial_rows(self.study))


def trial_rows(study) -> list[dict]:
    """One dict per trial: number, state, value, feasible, worker, failure reason and the gains tried."""
    out = []
    for tr in study.get_trials(deepcopy=False):
        row = {"number": tr.number, "state": tr.state.name, "value": tr.value,
               "feasible": all(v <= 0 for v in tr.constraints.values()) if tr.state.name == "COMPLETE" else "",
               "worker": tr.user_attrs.get("worker", ""),
               "reason": tr.user_attrs.get(FAILURE) or tr.user_attrs.get("interrupted", "")}
        row.update({f"param {k}": v for k, v in tr.params.items()})
        out.append(row)
    return out


def tune(source: str | Path | dict | Tuning, out: str | Path | None = None, trials: int | None = None,
         storage: str | None = None, study: str | None = None,
         report: Callable[[Tuning, Any, Path], dict] | None = None,
         on_trial: Callable[[Any, Any], None] | None = None) -> TuneResult:
    """Tune controller gains from a tune file; ``neuroadapt tune FILE`` calls this.

    Parameters
    ----------
    source : path, dict or Tuning
        A tune file (TOML, format in :mod:`neuroadapt.studies.tune.spec` and docs/tuning.md), the
        same as a dict, or a resolved :class:`Tuning`.
    out : path, optional
        Output folder (default ``tune-<file stem>``); holds the SQLite study unless
        ``storage`` is given.  Rerunning continues the study.
    trials : int, optional
        Counted trials the study should hold (default: the file's ``study.trials``).
    storage : str, optional
        Optuna storage URL, e.g. ``postgresql://user:pass@host:5432/db`` (needs the
        ``postgres`` extra).
    study : str, optional
        Study name (default: the file's ``study.name``, else its stem).
    report : callable, optional
        The report writer, called as ``report(tuning, study, out)`` once the study is done
        and returning the summary: the faces pass :func:`neuroadapt.faces.reports.tune_report.write_report`
        (``best.toml``, ``trials.csv``, the figures and ``report.md`` / ``.html``); this
        study only computes.  ``neuroadapt.tune(...)`` writes the report by default.
    on_trial : callable, optional
        Called as ``on_trial(study, trial)`` after each trial (progress display).

    Raises
    ------
    TuneFileError
        A bad tune file, or the ``tune`` extra is not installed
        (``pip install "neuroadapt[tune]"``).
    """
    import shutil

    from ..._extras import require
    from .. import _outdir

    require("tune", "neuroadapt tune")
    if storage is not None and storage.startswith(("postgresql", "postgres:")):
        require("postgres", "neuroadapt tune --storage postgresql://…")
    if isinstance(source, Tuning):
        t = source
    elif isinstance(source, dict):
        t = from_dict(source)
    else:
        t = load(source)
    if trials is not None and trials < 1:
        raise TuneFileError(f"--trials = {trials}: must be >= 1")
    from ...simulation.simulate import assemble

    assemble(t.base)  # packs as a run does: a law in Python is imported (or refused) before anything is written
    out_dir = Path(out) if out is not None else Path(f"tune-{t.name}")
    _outdir.check_resume(out_dir, "tune", own=_is_tune_dir)  # new, empty or a tune folder
    created = not out_dir.exists()
    if storage is None:
        _outdir.create(out_dir, "tune")
        url = default_storage(out_dir)
    else:
        url = storage
    try:
        st = optimize(t, url, trials, study or t.study_name, on_trial=on_trial)
    except TuneFileError:
        if created:  # nothing of a refused tune is left behind
            shutil.rmtree(out_dir, ignore_errors=True)
        raise
    summ = None
    if report:
        _outdir.create(out_dir, "tune")
        summ = report(t, st, out_dir)
    return TuneResult(t, st, out_dir, summ)


def _is_tune_dir(folder: Path) -> bool:
    """A tune folder written before output folders carried a marker."""
    return any((folder / name).is_file() for name in ("study.db", "summary.json", "best.toml"))


def _call(*args, **kwargs):
    """``neuroadapt.tune(...)``: the public API function, which writes the report too.

    It is a face (:func:`neuroadapt.faces.api.tune`); this module is a study and imports no face,
    so calling the module is the one documented delegate upwards (checked by ``tests/test_layers.py``).
    """
    from ...faces import api as _api

    return _api.tune(*args, **kwargs)


from ..._extras import callable_module  # noqa: E402  (the module itself is neuroadapt.tune(...))

callable_module(__name__, _call)
