"""Sensor and sampled-data kernels: what a digital controller reads and does at its
sample instants t_s = s T_s (T_s = m dt, a whole number of fine steps).

At each sample the sensors turn the true (q, q̇) into a measurement (q_m, q̇_m):

1. additive Gaussian noise, pre-drawn per sample (a table in ``sp``, drawn in
   Python from ``SeedSequence([sensors.seed, 11])``; the same noise is used for the
   whole period, and batch and single runs read the same table);
2. encoder quantisation of q to Δ = 2π / counts:  Q(q) = Δ ⌊q / Δ + 1/2⌋, so
   |Q(q) − q| ≤ Δ / 2;
3. velocity: the (noisy) measured q̇, or the backward difference of the measured
   positions over the sample period, (q_m,s − q_m,s−1) / T_s (0 at s = 0), then, if
   set, a first-order low-pass filter v_s = a v_{s−1} + (1 − a) v_raw,s with
   a = exp(−2π f_c T_s) (the exact discretisation of 1 / (1 + s / (2π f_c)) for a
   held input);
4. measurement delay of d samples: the controller gets sample s − d (sample 0
   before s = d).

Sampled parameter array ``sp``:

=====  ==========================================================
0      m: period in fine steps (0: continuous controller)
1      T_s [s]
2      sensors on (1.0) or off (0.0)
3      encoder counts per revolution (0: no quantisation)
4      velocity: 0 measured q̇, 1 backward difference of q_m
5      low-pass coefficient a (0: no filter)
6      measurement delay d [samples]
7      rows of the noise table (0: no noise)
8      offset of the sampled-data state in ``hs``
9      number of controller states
10 …   noise table, rows (samples) of [n_q (n), n_q̇ (n)]
=====  ==========================================================
"""

from __future__ import annotations

import numpy as np
from numba import njit

M = 0
T_S = 1
ON = 2
COUNTS = 3
VELOCITY = 4
FILTER_A = 5
DELAY = 6
N_NOISE = 7
HS_AT = 8
NXC = 9
NOISE = 10

VEL_MEASURED = 0
VEL_DIFFERENCE = 1

# offsets inside the sampled-data state region of hs (after the counters, n-vectors)
S_COUNT = 0
S_HAS_EST = 1
S_VECTORS = 2
(V_TAU, V_FHAT, V_FRIGID, V_QPREV, V_VFILT, V_QM, V_QDM, V_QDES, V_QDDES, V_QDDDES,
 V_E, V_EDOT, V_R, V_TAU_S, V_FHAT_S, V_FRIGID_S) = range(16)
N_VECTORS = 16


def state_size(n: int, delay: int, nxc: int) -> int:
    """Size of the sampled-data state region: counters, vectors, delay ring, RK4 scratch."""
    return S_VECTORS + N_VECTORS * n + (delay + 1) * 2 * n + 5 * nxc


@njit(cache=True)
def quantise(q, counts):
    """Encoder reading Q(q) = Δ ⌊q/Δ + 1/2⌋, Δ = 2π / counts; |Q(q) − q| ≤ Δ/2."""
    delta = 2.0 * np.pi / counts
    return delta * np.floor(q / delta + 0.5)


@njit(cache=True)
def vec(sp, hs, i, n):
    """The i-th n-vector of the sampled-data state region."""
    o = int(sp[HS_AT]) + S_VECTORS + i * n
    return hs[o:o + n]


@njit(cache=True)
def measure(sp, hs, s, q, qd, qm, qdm):
    """Sensor reading (q_m, q̇_m) at sample s from the true (q, q̇); advances the
    sensor states (previous position, filter, delay ring) in ``hs``."""
    n = q.shape[0]
    if sp[ON] == 0.0:
        for j in range(n):
            qm[j] = q[j]
            qdm[j] = qd[j]
        return
    Ts = sp[T_S]
    counts = sp[COUNTS]
    rows = int(sp[N_NOISE])
    qprev = vec(sp, hs, V_QPREV, n)
    vf = vec(sp, hs, V_VFILT, n)
    a = sp[FILTER_A]
    d = int(sp[DELAY])
    ring = int(sp[HS_AT]) + S_VECTORS + N_VECTORS * n
    slot = ring + (s % (d + 1)) * 2 * n
    for j in range(n):
        y = q[j]
        yd = qd[j]
        if rows > 0:
            r = NOISE + (s if s < rows else rows - 1) * 2 * n
            y += sp[r + j]
            yd += sp[r + n + j]
        if counts > 0.0:
            y = quantise(y, counts)
        if sp[VELOCITY] == VEL_DIFFERENCE:
            yd = (y - qprev[j]) / Ts if s > 0 else 0.0
        qprev[j] = y
        if a > 0.0:
            if s > 0:
                yd = a * vf[j] + (1.0 - a) * yd
            vf[j] = yd
        hs[slot + j] = y
        hs[slot + n + j] = yd
    src = ring + ((s - d if s >= d else 0) % (d + 1)) * 2 * n
    for j in range(n):
        qm[j] = hs[src + j]
        qdm[j] = hs[src + n + j]


@njit(cache=True)
def drive(sp, hs, q_seq, qd_seq, qm_seq, qdm_seq):
    """Read the sensors at every row (sample) of the true signals; for tests."""
    for s in range(q_seq.shape[0]):
        measure(sp, hs, s, q_seq[s], qd_seq[s], qm_seq[s], qdm_seq[s])
