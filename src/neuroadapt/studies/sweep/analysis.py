"""Statistics of a sweep's samples (the study's analysis; :mod:`neuroadapt.faces.reports.sweep_report` draws and writes them).

Per controller and metric, over the samples that did not diverge: mean, standard
deviation, median, the 5 % and 95 % quantiles (linear interpolation, numpy's default),
the worst case (the largest value: every summarised metric is "lower is better"), and
the divergence rate (diverged samples / all samples).  :func:`degradation` finds where a
controller breaks along each swept field.
"""

from __future__ import annotations

import math

import numpy as np

#: Metrics summarised (those present in the table).
SUMMARY_METRICS = ("ise", "iae", "itae", "raw_ise", "raw_itae", "rms_e", "max_e", "rms_tau", "max_tau",
                   "rms_tau_in", "sat_fraction", "int_tau2", "tv_u", "rms_est_error")
_STATS = ("n", "n_ok", "divergence_rate", "mean", "std", "median", "q05", "q95", "worst")


def summary(df, labels: list[str]):
    """Long table: one row per controller × metric with the statistics above."""
    import pandas as pd

    rows = []
    present = [m for m in SUMMARY_METRICS if m in df.columns] or ["ise"]  # ["ise"]: every run diverged
    for lb in labels:
        sub = df[df["controller"] == lb]
        ok = sub[sub["status"] == "ok"]
        for m in present:
            if m in ok and len(ok) and ok[m].isna().all():  # e.g. rms_est_error of a PID
                continue
            v = ok[m].to_numpy(dtype=float) if m in ok else np.zeros(0)
            v = v[~np.isnan(v)]
            rate = 1.0 - len(ok) / len(sub) if len(sub) else math.nan
            stats = {"n": len(sub), "n_ok": len(ok), "divergence_rate": rate}
            if v.size:
                q05, med, q95 = np.quantile(v, [0.05, 0.5, 0.95])
                stats.update(mean=v.mean(), std=v.std(ddof=1) if v.size > 1 else 0.0, median=med,
                             q05=q05, q95=q95, worst=v.max())
            else:
                stats.update({k: math.nan for k in _STATS[3:]})
            rows.append({"controller": lb, "metric": m, **stats})
    return pd.DataFrame(rows, columns=["controller", "metric", *_STATS])


#: Degradation: a controller "breaks" where its median metric first exceeds this many
#: times its nominal value (:func:`degradation`).
DEGRADATION_FACTOR = 2.0


def _numeric_values(values) -> bool:
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)


def degradation(plan, df, metric: str = "ise", factor: float = DEGRADATION_FACTOR, bins: int = 6) -> list[dict]:
    """Where each controller degrades along each swept field, from the samples.

    Along a swept field x (a numeric grid of >= 3 values; without one, every numeric
    random field, cut into ``bins`` quantile bins), with the samples grouped by the
    categorical swept fields g (grid or choice parameters of at most 4 values, e.g.
    ``actuator.inverse.enabled``), let m(x, g) be the controller's median ``metric``
    over the samples at level x (diverged samples count as +∞).  The nominal value m₀ is
    m at the level nearest the base scenario's x, in the group of the base scenario's
    values of g.  The breaking level is the first level beyond the base value (walking
    away from it, on each side that has levels) with m(x, g) > ``factor`` · m₀.

    Returns
    -------
    list of dict
        One per field × controller × group × side: ``field`` (and its ``unit``), ``controller``, ``group``
        (dict path → value), ``side`` (``"above"`` / ``"below"`` the base value),
        ``base`` (the base value of x), ``nominal`` (m₀), ``level`` (the breaking level,
        or None if m stays within ``factor`` · m₀), ``ratio`` (m / m₀ there, or the largest
        ratio on that side), ``at`` (the level of that ratio).
    """
    from ..sampling import Choice, Grid, _get

    params = plan.definition.params
    cat = [p for p in params if isinstance(p, (Grid, Choice)) and len(p.values) <= 4
           and not (isinstance(p, Grid) and len(p.values) >= 3 and _numeric_values(p.values))]
    grid = [p for p in params if isinstance(p, Grid) and len(p.values) >= 3 and _numeric_values(p.values)
            and p.mode == "absolute" and not p.per_entry]
    fields = grid or [p for p in params if not isinstance(p, (Grid, Choice)) and p.mode == "absolute"
                      and not p.per_entry]
    out = []
    for p in fields:
        col = f"in:{p.path}"
        if col not in df.columns or df[col].nunique() < 2:
            continue
        x = df[col].to_numpy(dtype=float)
        if isinstance(p, Grid):
            level = x
        else:  # quantile bins, each represented by the median x in it
            edges = np.unique(np.quantile(x, np.linspace(0, 1, bins + 1)))
            idx = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, len(edges) - 2)
            centres = np.array([np.median(x[idx == k]) if (idx == k).any() else np.nan
                                for k in range(len(edges) - 1)])
            level = centres[idx]
        y = np.where(df["status"].to_numpy() == "ok", df[metric].to_numpy(dtype=float), np.inf)
        for lb in plan.labels:
            base_data = plan.bases[lb].to_dict()
            bx = _get(base_data, p.path)
            sel = (df["controller"] == lb).to_numpy()
            gcols = [f"in:{q.path}" for q in cat if f"in:{q.path}" in df.columns]
            groups = df.loc[sel, gcols].drop_duplicates().to_dict("records") if gcols else [{}]
            base_group = {c: _get(base_data, c[3:]) for c in gcols}

            def medians(g):
                m = sel.copy()
                for c, v in g.items():
                    m &= (df[c] == v).to_numpy()
                lv = np.unique(level[m])
                return lv, np.array([np.median(y[m & (level == v)]) for v in lv])

            nominal_group = base_group if base_group in groups else groups[0]
            lv0, med0 = medians(nominal_group)
            ref = float(lv0[0]) if bx is None else float(bx)
            nominal = float(med0[np.argmin(np.abs(lv0 - ref))])
            for g in groups:
                lv, med = medians(g)
                for side, keep in (("above", lv > ref), ("below", lv < ref)):
                    if not keep.any():
                        continue
                    order = np.argsort(lv[keep]) if side == "above" else np.argsort(-lv[keep])
                    lvs, meds = lv[keep][order], med[keep][order]
                    ratio = meds / nominal if nominal > 0 else np.full(meds.shape, np.inf)
                    hit = np.nonzero(ratio > factor)[0]
                    j = int(hit[0]) if hit.size else int(np.argmax(ratio))
                    out.append({"field": p.path, "unit": _unit(plan.bases[lb], p.path), "controller": lb,
                                "group": {c[3:]: v for c, v in g.items()},
                                "side": side, "base": ref, "nominal": nominal,
                                "level": float(lvs[j]) if hit.size else None,
                                "ratio": float(ratio[j]), "at": float(lvs[j])})
    return out


def _unit(scenario, path: str) -> str:
    """The unit of a scenario field, the last ``[unit]`` of its description ("" if none)."""
    import re

    parts = path.split(".")
    if parts and parts[-1].isdigit():  # one entry of a vector field: the vector's unit
        parts = parts[:-1]
    model, field = scenario, None
    for k in parts:
        field = type(model).model_fields.get(k) if hasattr(type(model), "model_fields") else None
        if field is None:
            return ""
        model = getattr(model, k)
    found = re.findall(r"\[([^\]]+)\]", field.description or "")  # the last [unit] of "… [N m], per joint."
    return found[-1] if found else ""
