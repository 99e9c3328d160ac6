"""Sensors on q and q̇ and the packing of a sampled-data (digital) controller.

The sensors are read at the controller's sample instants t_s = s T_s (they require
``controller.period``): additive Gaussian noise drawn once per sample (held for the
period), encoder quantisation Q(q) = Δ ⌊q/Δ + 1/2⌋ with Δ = 2π / counts, velocity as
the measured q̇ or the backward difference of the measured positions (optionally
low-pass filtered), and a measurement delay of whole samples.  The compiled version
is :func:`neuroadapt._kernels.sensors.measure`; :func:`measure` here is the plain one.

The noise is drawn in Python from ``SeedSequence([sensors.seed, 11])`` as one table
(samples × [q noise, q̇ noise]), passed to the kernel: every run of the same scenario,
alone or in a batch, reads the same numbers.
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import Field

from .._config import Config
from .._kernels import sensors as _k
from .actuators import PerJoint, per_joint

NOISE_STREAM = 11


class Sensors(Config):
    """Sensor imperfections on q and q̇ (all off by default: the controller reads the
    true state).  Any of them on requires a sampled controller (``controller.period``)."""

    noise_q: PerJoint = Field(0.0, description="Std of additive Gaussian noise on q [rad], per sample.")
    noise_qd: PerJoint = Field(0.0, description="Std of additive Gaussian noise on q̇ [rad/s], per sample "
                                                "(velocity = 'measured' only).")
    counts_per_rev: Annotated[int, Field(ge=2, le=2**32)] | None = Field(
        None, description="Encoder resolution [counts/rev], at most 2³²; quantises q (default: none).")
    velocity: Literal["measured", "difference"] = Field(
        "measured", description="q̇ as measured (plus noise) or the backward difference of measured q.")
    velocity_cutoff: Annotated[float, Field(gt=0)] | None = Field(
        None, description="First-order low-pass on the velocity, cut-off [Hz] (default: none).")
    delay: Annotated[float, Field(ge=0)] = Field(
        0.0, description="Measurement delay [s], a whole number of controller periods, at most "
                         "simulation.horizon.")
    seed: Annotated[int, Field(ge=0)] = Field(0, description="Seed of the noise table.")

    @property
    def active(self) -> bool:
        return (bool(np.any(np.asarray(self.noise_q) != 0)) or bool(np.any(np.asarray(self.noise_qd) != 0))
                or self.counts_per_rev is not None or self.velocity != "measured"
                or self.velocity_cutoff is not None or self.delay > 0)


# ---- plain functions ---------------------------------------------------------------------
def quantise(q, counts_per_rev: int):
    r"""Encoder reading :math:`Q(q) = \Delta \lfloor q/\Delta + 1/2 \rfloor`,
    :math:`\Delta = 2\pi / \text{counts}`; :math:`|Q(q) - q| \le \Delta / 2`."""
    delta = 2.0 * np.pi / counts_per_rev
    return delta * np.floor(np.asarray(q, dtype=float) / delta + 0.5)


def noise_table(sensors: Sensors, n: int, n_samples: int) -> np.ndarray:
    """Pre-drawn noise, shape (n_samples, 2 n): [σ_q ξ_q, σ_q̇ ξ_q̇] per sample."""
    sq = per_joint(sensors.noise_q, n, "sensors.noise_q")
    sqd = per_joint(sensors.noise_qd, n, "sensors.noise_qd")
    rng = np.random.default_rng(np.random.SeedSequence([sensors.seed, NOISE_STREAM]))
    xi = rng.standard_normal((n_samples, 2 * n))
    return xi * np.concatenate([sq, sqd])[None, :]


def filter_coefficient(cutoff_hz: float | None, period: float) -> float:
    """a = exp(−2π f_c T_s) of v_s = a v_{s−1} + (1 − a) v_raw,s (0: no filter)."""
    return 0.0 if cutoff_hz is None else float(np.exp(-2.0 * np.pi * cutoff_hz * period))


def measure(sensors: Sensors, q, qd, period: float):
    """Plain reference of the sensor chain on sampled true signals.

    Parameters
    ----------
    q, qd : array, shape (S, n)
        True joint angles and velocities at the samples t_s = s T_s.
    period : float
        T_s [s].

    Returns
    -------
    q_m, qd_m : arrays, shape (S, n)
        What the controller reads at each sample (noise, quantisation, velocity,
        filter, delay, in that order).
    """
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    S, n = q.shape
    noise = noise_table(sensors, n, S)
    y = q + noise[:, :n]
    yd = qd + noise[:, n:]
    if sensors.counts_per_rev is not None:
        y = quantise(y, sensors.counts_per_rev)
    if sensors.velocity == "difference":
        yd = np.zeros_like(y)
        yd[1:] = (y[1:] - y[:-1]) / period
    a = filter_coefficient(sensors.velocity_cutoff, period)
    if a > 0:
        for s in range(1, S):
            yd[s] = a * yd[s - 1] + (1 - a) * yd[s]
    d = int(round(sensors.delay / period))
    idx = np.maximum(np.arange(S) - d, 0)
    return y[idx], yd[idx]


# ---- packing ---------------------------------------------------------------------------
def check(sensors: Sensors, period: float | None, n: int, horizon: float) -> None:
    """Validate the sensors against the controller period and the horizon (called by the
    scenario; the delay ring holds delay / period samples, so the delay is at most the horizon)."""
    for f in ("noise_q", "noise_qd"):
        a = per_joint(getattr(sensors, f), n, f"sensors.{f}")
        if np.any(a < 0):
            raise ValueError(f"sensors.{f} = {getattr(sensors, f)} must be >= 0")
    if not sensors.active:
        return
    if period is None:
        raise ValueError("sensors are read at the controller's samples: set controller.period "
                         "(e.g. 0.001 for 1 kHz), or turn the sensor models off")
    if sensors.delay > horizon:
        raise ValueError(f"sensors.delay = {sensors.delay:g} s must not exceed simulation.horizon = {horizon:g} s")
    d = sensors.delay / period
    if abs(d - round(d)) > 1e-9 * max(d, 1.0):
        raise ValueError(f"sensors.delay = {sensors.delay:g} s must be a whole number of controller "
                         f"periods controller.period = {period:g} s")
    if sensors.velocity == "difference" and np.any(np.asarray(sensors.noise_qd) != 0):
        raise ValueError("sensors.noise_qd applies to velocity = 'measured' only; with 'difference' "
                         "the velocity comes from the measured positions (set noise_qd = 0)")


def pack(sensors: Sensors, period: float | None, dt: float, n_steps: int, n: int, nxc: int,
         hs_at: int) -> tuple[np.ndarray, int]:
    """The sampled-data parameter array ``sp`` and the size of its state region in ``hs``.

    ``hs_at`` is where that region starts in ``hs`` (after the actuator chain's state).
    """
    if period is None:
        head = np.zeros(_k.NOISE)
        head[_k.HS_AT] = hs_at
        head[_k.NXC] = nxc
        return head, 0
    m = int(round(period / dt))
    n_samples = n_steps // m + 1
    d = int(round(sensors.delay / period)) if sensors.active else 0
    noisy = sensors.active and (np.any(np.asarray(sensors.noise_q) != 0) or np.any(np.asarray(sensors.noise_qd) != 0))
    table = noise_table(sensors, n, n_samples) if noisy else np.zeros((0, 2 * n))
    head = np.zeros(_k.NOISE)
    head[_k.M] = m
    head[_k.T_S] = m * dt
    head[_k.ON] = float(sensors.active)
    head[_k.COUNTS] = float(sensors.counts_per_rev or 0)
    head[_k.VELOCITY] = _k.VEL_DIFFERENCE if sensors.velocity == "difference" else _k.VEL_MEASURED
    head[_k.FILTER_A] = filter_coefficient(sensors.velocity_cutoff, m * dt) if sensors.active else 0.0
    head[_k.DELAY] = d
    head[_k.N_NOISE] = table.shape[0]
    head[_k.HS_AT] = hs_at
    head[_k.NXC] = nxc
    return np.concatenate([head, table.reshape(-1)]), _k.state_size(n, d, nxc)


def pack_hardware(scenario, nxc: int) -> tuple[np.ndarray, np.ndarray]:
    """The sampled-data parameters ``sp`` and the initial hardware state ``hs`` of a
    scenario: the actuator chain's discrete state, then the sampled controller's
    (held torque, sensor memory, measurement delay ring, RK4 scratch)."""
    n = scenario.plant.n
    dt = scenario.simulation.dt
    chain0 = scenario.actuator.initial_state(n, dt)
    sp, size = pack(scenario.sensors, scenario.controller.period, dt, scenario.simulation.n_steps,
                    n, nxc, chain0.size)
    return sp, np.concatenate([chain0, np.zeros(size)])
