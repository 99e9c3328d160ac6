"""Performance metrics (docs/conventions.md §7), from recorded signals or from the kernel's running sums.

Over the grid t_k = k dt, k = 0 … N, per joint and summed over joints:

* ISE = ∫ e² dt, IAE = ∫ |e| dt, ITAE = ∫ t |e| dt — true integrals, trapezoidal rule;
* ``raw_ise``, ``raw_iae``, ``raw_itae`` — the thesis's convention: plain sums over the
  samples, no dt (Table 5.1 looks like these at dt = 1e-4);
* RMS over the samples (4.29): ``rms_e`` = √(Σ‖e_k‖² / (N+1)), likewise ``rms_r``;
* effort: ``rms_tau``, ``max_tau`` (the controller's torque τ, the command), ``int_tau2``
  = ∫‖τ‖² dt, ``tv_u`` = Σ|u_k − u_{k−1}| (chattering of the command);
* ``rms_tau_in``: RMS of the torque τ_in that reaches the joints (after the actuator
  chain and the deadzone), √(Σ‖τ_in,k‖² / (N+1));
* ``sat_fraction`` (only with a saturation element in the chain): per joint, the
  fraction of the N+1 samples in which the command exceeds the limit, |u_k| > u_max;
  the total is the largest fraction over the joints;
* ``rms_est_error`` = √(Σ‖f̂_k − f_k‖² / (N+1)) for controllers that estimate the
  unknown dynamics f (adaptive, composite, SLNN, MLNN).
"""

from __future__ import annotations

import numpy as np

from .._kernels import loop as _l

#: Unit of each metric key; ``raw_*`` are sample sums without dt, ``sat_fraction`` a
#: fraction of the samples, ``theta_error_final`` mixes the units of θ's entries.
UNITS = {
    "ise": "rad² s", "iae": "rad s", "itae": "rad s²", "raw_ise": "rad²", "raw_iae": "rad", "raw_itae": "rad s",
    "rms_e": "rad", "rms_r": "rad/s", "max_e": "rad", "rms_tau": "N m", "max_tau": "N m", "rms_tau_in": "N m",
    "sat_fraction": "fraction of time", "int_tau2": "N² m² s", "tv_u": "N m", "rms_est_error": "N m",
    "theta_error_final": "mixed units", "dt": "s", "error_estimate": "rad", "error_order": "–",
}

#: Each metric in words (tables for people; the keys stay the machine names).
NAMES = {
    "ise": "ISE", "iae": "IAE", "itae": "ITAE", "raw_ise": "raw ISE (Σe², no dt)", "raw_iae": "raw IAE (Σ|e|, no dt)",
    "raw_itae": "raw ITAE (Σt|e|, no dt)", "rms_e": "RMS of e", "rms_r": "RMS of r", "max_e": "max |e|",
    "rms_tau": "RMS of τ (command)", "max_tau": "max |τ| (command)", "rms_tau_in": "RMS of τ_in (at the joints)",
    "sat_fraction": "saturated", "int_tau2": "∫‖τ‖² dt", "tv_u": "TV(u), chattering",
    "rms_est_error": "RMS of ‖f̂ − f‖", "theta_error_final": "final ‖θ̂ − θ‖",
    "dt": "step chosen for the tolerance", "error_estimate": "estimated trajectory error",
    "error_order": "observed order of RK4",
}


def heading(key: str) -> str:
    """A metric as a table header for people, e.g. ``"ISE (rad² s)"``."""
    return f"{NAMES.get(key, key)} ({UNITS[key]})" if key in UNITS else NAMES.get(key, key)


def _trapezoid_weights(t: np.ndarray) -> np.ndarray:
    w = np.zeros_like(t)
    if t.size > 1:
        d = np.diff(t)
        w[:-1] += 0.5 * d
        w[1:] += 0.5 * d
    return w


#: The metrics that are sums over the joints of per-joint sums, as they are named.
_SUMS = ("ise", "iae", "itae", "raw_ise", "raw_iae", "raw_itae", "int_tau2", "tv_u")
#: The RMS metrics and the per-joint sums of squares they come from.
_RMS = (("rms_e", "sum_e2"), ("rms_r", "sum_r2"), ("rms_tau", "sum_tau2"), ("rms_tau_in", "sum_tau_in2"))
#: The metrics that are maxima over the joints.
_MAXES = ("max_tau", "max_e")
#: Where each per-joint sum is in the compiled loop's accumulators.
_ACC_ROWS = {"ise": _l.ISE, "iae": _l.IAE, "itae": _l.ITAE, "raw_ise": _l.RAW_SE, "raw_iae": _l.RAW_AE,
             "raw_itae": _l.RAW_TAE, "sum_e2": _l.RAW_SE, "sum_r2": _l.SUM_R2, "sum_tau2": _l.SUM_TAU2,
             "int_tau2": _l.INT_TAU2, "tv_u": _l.TV_U, "max_tau": _l.MAX_TAU, "max_e": _l.MAX_E,
             "sum_est2": _l.SUM_EST2, "sum_tau_in2": _l.SUM_TAU_IN2, "sat_steps": _l.SAT_STEPS}


def _finish(per_joint: dict[str, np.ndarray], n_samples: int, has_est: bool, has_sat: bool = False) -> dict:
    """Per-joint sums → metric dict (totals, per-joint lists, RMS)."""
    m: dict = {}
    for key in _SUMS:
        v = per_joint[key]
        m[key] = float(v.sum())
        m[f"{key}_joint"] = v.tolist()
    for key, src in _RMS:
        if src not in per_joint:
            continue
        v = per_joint[src]
        m[key] = float(np.sqrt(v.sum() / n_samples))
        m[f"{key}_joint"] = np.sqrt(v / n_samples).tolist()
    for key in _MAXES:
        v = per_joint[key]
        m[key] = float(v.max())
        m[f"{key}_joint"] = v.tolist()
    if has_est:
        v = per_joint["sum_est2"]
        m["rms_est_error"] = float(np.sqrt(v.sum() / n_samples))
        m["rms_est_error_joint"] = np.sqrt(v / n_samples).tolist()
    if has_sat:
        v = per_joint["sat_steps"] / n_samples
        m["sat_fraction"] = float(v.max())
        m["sat_fraction_joint"] = v.tolist()
    m["n_samples"] = int(n_samples)
    return m


def from_signals(t, e, r, tau, u, f_hat=None, f_true=None, tau_in=None, u_max=None) -> dict:
    """Metrics of recorded signals (arrays of shape (N+1, n) on the grid ``t``);
    ``rms_tau_in`` if ``tau_in`` is given, ``sat_fraction`` if the saturation limit
    ``u_max`` (per joint) is."""
    t = np.asarray(t, dtype=float)
    e, r, tau, u = (np.asarray(a, dtype=float).reshape(t.size, -1) for a in (e, r, tau, u))
    w = _trapezoid_weights(t)[:, None]
    ae = np.abs(e)
    pj = {
        "ise": (w * e * e).sum(0), "iae": (w * ae).sum(0), "itae": (w * t[:, None] * ae).sum(0),
        "raw_ise": (e * e).sum(0), "raw_iae": ae.sum(0), "raw_itae": (t[:, None] * ae).sum(0),
        "sum_e2": (e * e).sum(0), "sum_r2": (r * r).sum(0), "sum_tau2": (tau * tau).sum(0),
        "int_tau2": (w * tau * tau).sum(0), "tv_u": np.abs(np.diff(u, axis=0)).sum(0),
        "max_tau": np.abs(tau).max(0), "max_e": ae.max(0),
    }
    if tau_in is not None:
        tau_in = np.asarray(tau_in, dtype=float).reshape(t.size, -1)
        pj["sum_tau_in2"] = (tau_in * tau_in).sum(0)
    has_sat = u_max is not None
    if has_sat:
        pj["sat_steps"] = (np.abs(u) > np.asarray(u_max, dtype=float)).sum(0).astype(float)
    has_est = f_hat is not None
    if has_est:
        d = np.asarray(f_hat, dtype=float).reshape(t.size, -1) - np.asarray(f_true, dtype=float).reshape(t.size, -1)
        pj["sum_est2"] = (d * d).sum(0)
    return _finish(pj, t.size, has_est, has_sat)


#: The accumulator rows of the RMS metrics (in :data:`_RMS` order), then rms_est_error's.
_RMS_ROWS = np.array([_ACC_ROWS[src] for _, src in _RMS] + [_l.SUM_EST2])
#: The accumulator rows of the maxima (in :data:`_MAXES` order).
_MAX_ROWS = np.array([_ACC_ROWS[key] for key in _MAXES])


def from_accumulators(acc: np.ndarray, n_samples: int, has_est: bool, has_sat: bool = False) -> dict:
    """Metrics from the compiled loop's running sums (every integration step).

    :func:`_finish` of the rows ``acc[row]`` in a few whole-array operations: a row's sum
    over the joints is numpy's sum of that row (``acc.sum(axis=1)``, row by row), the
    RMS and fractions elementwise, the maxima numpy's of each row; the same operations
    on the same numbers, hence the same bits, keys and key order.
    """
    total = acc.sum(axis=1)
    joint = acc.tolist()
    totals = total.tolist()
    rms_total = np.sqrt(total.take(_RMS_ROWS) / n_samples).tolist()
    rms_joint = np.sqrt(acc.take(_RMS_ROWS, axis=0) / n_samples).tolist()
    m: dict = {}
    for key in _SUMS:
        row = _ACC_ROWS[key]
        m[key] = totals[row]
        m[f"{key}_joint"] = list(joint[row])
    for i, (key, _) in enumerate(_RMS):
        m[key] = rms_total[i]
        m[f"{key}_joint"] = rms_joint[i]
    for key, value in zip(_MAXES, acc.take(_MAX_ROWS, axis=0).max(axis=1).tolist()):
        m[key] = value
        m[f"{key}_joint"] = list(joint[_ACC_ROWS[key]])
    if has_est:
        m["rms_est_error"] = rms_total[-1]
        m["rms_est_error_joint"] = rms_joint[-1]
    if has_sat:
        v = acc[_l.SAT_STEPS] / n_samples
        m["sat_fraction"] = float(v.max())
        m["sat_fraction_joint"] = v.tolist()
    m["n_samples"] = int(n_samples)
    return m


def from_accumulators_batch(ACC: np.ndarray, n_samples, has_est, has_sat) -> list[dict]:
    """:func:`from_accumulators` of every row ``ACC[b]`` (shape (B, N_ACC, n)), with
    ``n_samples[b]``, ``has_est[b]``, ``has_sat[b]``, computed for all rows at once.

    The same operations on the same numbers in the same order as row by row (a sum over
    the joints of a row is numpy's sum of that row, elementwise steps are elementwise),
    hence the same bits, the same keys and the same key order; the Python work left per
    row is building its dict.
    """
    ns = np.asarray(n_samples, dtype=np.int64)
    per_row = ns[:, None]
    keys: list[str] = []
    cols: list[np.ndarray] = []  # one per key, row b for scenario b

    def add(key, total, joint):
        keys.extend((key, f"{key}_joint"))
        cols.extend((total, joint))

    for key in _SUMS:
        v = ACC[:, _ACC_ROWS[key], :]
        add(key, v.sum(axis=1), v)
    for key, src in _RMS:
        v = ACC[:, _ACC_ROWS[src], :]
        add(key, np.sqrt(v.sum(axis=1) / ns), np.sqrt(v / per_row))
    for key in _MAXES:
        v = ACC[:, _ACC_ROWS[key], :]
        add(key, v.max(axis=1), v)
    base = len(keys)
    v = ACC[:, _ACC_ROWS["sum_est2"], :]
    add("rms_est_error", np.sqrt(v.sum(axis=1) / ns), np.sqrt(v / per_row))
    v = ACC[:, _ACC_ROWS["sat_steps"], :] / per_row
    add("sat_fraction", v.max(axis=1), v)
    keys.append("n_samples")
    cols.append(ns)
    out: list[dict] = [{}] * ns.size
    flags = list(zip(has_est, has_sat))
    for est, sat in set(flags):  # the rows with the same keys: one dict per row from the columns
        rows = [b for b, f in enumerate(flags) if f == (est, sat)]
        use = [*range(base), *((base, base + 1) if est else ()), *((base + 2, base + 3) if sat else ()), len(keys) - 1]
        names = [keys[i] for i in use]
        values = [(cols[i] if len(rows) == ns.size else cols[i][rows]).tolist() for i in use]
        for b, row in zip(rows, zip(*values)):
            out[b] = dict(zip(names, row))
    return out


def sign_change_rms(t, e, tau, window: float = 0.1) -> float:
    r"""RMS of the tracking error around the sign changes of the actuator's input τ.

    The thesis's observation (a deadzone wider than the inverse's bounds leaves an error at
    every sign change of the input): a sign change of joint j is a sample k with
    τ_j,k τ_j,k' < 0, k' the last earlier sample with τ_j ≠ 0 (a zero between opposite
    signs counts once); with S_j the samples within ``window`` of joint j's sign changes
    (|i − k| ≤ round(window / Δt), Δt = t_1 − t_0),

    .. math:: e^{\pm}_\mathrm{rms} = \Bigl(\sum_j \sum_{i \in S_j} e_{j,i}^2
              \Big/ \sum_j |S_j|\Bigr)^{1/2},

    all joints pooled: a level of error [rad], independent of the run's length and of how
    often τ changes sign.

    Parameters
    ----------
    t : array, shape (K,)
    e, tau : arrays, shape (K, n)
    window : float
        Half-width of the window around each sign change [s].

    Returns
    -------
    float [rad]; NaN if τ never changes sign.
    """
    t = np.asarray(t, dtype=float)
    e = np.asarray(e, dtype=float).reshape(t.size, -1)
    tau = np.asarray(tau, dtype=float).reshape(t.size, -1)
    w = int(round(window / (t[1] - t[0]))) if t.size > 1 else 0
    picked = []
    for j in range(tau.shape[1]):
        s = np.sign(tau[:, j])
        nz = np.flatnonzero(s != 0)
        flips = nz[1:][s[nz[1:]] != s[nz[:-1]]]
        mask = np.zeros(t.size, bool)
        for k in flips:
            mask[max(k - w, 0):k + w + 1] = True
        picked.append(e[mask, j])
    x = np.concatenate(picked)
    return float(np.sqrt(np.mean(x * x))) if x.size else float("nan")
