"""A controller of your own, in Python: PD + gravity compensation, through ``controller.kind = "python"``.

The law, for the Panda-class arm of the ``panda-track`` preset,

    τ = −K_p e − K_d ė + g(q),     e = q − q_d,  ė = q̇ − q̇_d,

with g(q) the gravity torque of the nominal model, plus a slowly adapted per-joint bias
b (the state: b ← b − γ T_s e at each sample, an integral action in the same shape as a
simple adaptive law).  neuroadapt calls ``pd_gravity`` every ``controller.period`` with
the sensor reading and the reference and holds its torque until the next sample.

Run it through the API (the function is passed as an object)::

    python examples/my_controller.py

or from a scenario file, which names it as ``"my_controller:pd_gravity"`` (importable
from the folder you run in, or put ``examples`` on PYTHONPATH); a file that names code
runs only with ``--allow-code``::

    cd examples && neuroadapt run scenarios/my-controller.toml --allow-code
"""

from __future__ import annotations

import numpy as np

import neuroadapt as na

KP = np.array([200.0, 600.0, 400.0, 350.0, 20.0, 20.0, 10.0])  # [N m / rad]
KD = np.array([20.0, 60.0, 40.0, 35.0, 2.0, 2.0, 1.0])  # [N m s / rad]
GAMMA = np.array([100.0, 300.0, 200.0, 175.0, 10.0, 10.0, 5.0])  # bias adaptation gain [N m / (rad s)]
PERIOD = 1e-3  # [s], the controller.period of the scenario file

_model = None


def pd_gravity(t, q, qd, q_d, qd_d, qdd_d, bias):
    """τ = −K_p e − K_d ė + g(q) + b; returns (τ, the next b)."""
    global _model
    if _model is None:  # the nominal Panda-class model (numpy), loaded once
        _model = na.preset("panda-track").plant.model()
    if bias is None:
        bias = np.zeros(q.size)
    e = q - q_d
    tau = -KP * e - KD * (qd - qd_d) + _model.gravity(q) + bias
    return tau, bias - GAMMA * PERIOD * e


def main() -> None:
    base = na.preset("panda-track", overrides={"simulation.horizon": 5.0, "controller.period": PERIOD})
    mine = base.with_overrides({"controller.kind": "python", "controller.callable": pd_gravity})
    for name, s in (("built-in PID", base), ("my PD + gravity", mine)):
        r = na.simulate(s)
        print(f"{name:16s} rms e = {r.metrics['rms_e']:.3e} rad   max |e| = {r.metrics['max_e']:.3e} rad   "
              f"rms τ = {r.metrics['rms_tau']:.3g} N m   ({r.info['wall_time_s']:.2f} s wall)")


if __name__ == "__main__":
    main()
