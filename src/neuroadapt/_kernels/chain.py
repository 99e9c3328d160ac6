"""Serial-chain dynamics for any number of joints: RNEA, CRBA, forward dynamics, the
two-velocity (Slotine–Li) regressor and forward kinematics (Featherstone, *Rigid Body
Dynamics Algorithms*, ch. 3–6, in spatial vectors split into 3-vectors).

The model is one flat float64 array ``pp`` (built by :meth:`neuroadapt.definitions.models.Chain.pack`),
so that it passes through the closed loop's parameter argument unchanged; every kernel
takes ``pp``, the state, a caller-owned work array ``ws`` (length :func:`work_size`) and
its output, and allocates nothing (``_nrt=False``).

Layout of ``pp`` (offsets are fixed; ``n`` is a run-time value)::

    pp[0]            n, the number of joints (links)
    pp[1]            HEADER (= 9), the offset of joint 0's block
    pp[2]            STRIDE (= 43), the length of one joint block
    pp[3:6]          gravity vector g in base coordinates (e.g. [0, 0, -9.81])
    pp[6:9]          tip point in the last link's frame (the stick figure's end point)
    pp[HEADER + i*STRIDE + k], joint i = 0 … n-1, k:
      0              parent index (serial chain: i - 1; -1 for the base)
      1              joint type: 0 revolute, 1 prismatic
      2:5            joint axis u (unit), in the joint frame
      5:14           R0, rotation of the joint frame in the parent's frame at q = 0,
                     row-major (columns: the joint frame's axes in parent coordinates)
      14:17          p0, origin of the joint frame in the parent's frame
      17             mass m
      18:21          centre of mass c, in the joint frame
      21:30          inertia about the centre of mass, joint-frame axes, 3×3 row-major
      30             viscous friction f_v
      31             Coulomb friction f_c
      32             Coulomb tanh width w: f_c tanh(q̇/w); w = 0 is the unsmoothed f_c sign(q̇)
      33             armature (rotor inertia reflected to the joint) a
      34:37          h = m c                      } derived from 17:30 by Chain.pack(), kept
      37:43          Ī about the joint-frame origin } in pp so no kernel recomputes them:
                     (xx, xy, xz, yy, yz, zz)       Ī = I_c + m(|c|² 1 − c cᵀ)

The link frame of joint i is its joint frame moved by the joint: for a revolute joint
rotated by q about u (R = R0 Rot(u, q), origin p0), for a prismatic joint translated by
q u (R = R0, origin p0 + R0 u q).  The joint axis passes through the frame origin.

Spatial vectors are Featherstone's, in link coordinates: a motion vector (ω, v) with v
the velocity of the point at the frame origin, a force (n, f) with n the moment about the
origin; a link's spatial inertia from m, h = m c and Ī (inertia about the origin,
Ī = I_c + m(|c|² 1 − c cᵀ)) is I(ω, v) = (Ī ω + h × v, m v − h × ω).

Two-velocity Newton–Euler.  With velocities v (from q̇) and w (from q̇ᵣ), accelerations
a_i = X a_λ + S q̈ᵣ + ½(v_i × S q̇ᵣ + w_i × S q̇), a_0 = (0, −g), and link forces
f_i = I_i a_i + ½(v_i ×* I_i w_i + w_i ×* I_i v_i), the joint forces τ_i = Sᵀ Σ_{j≥i} f_j
are M q̈ᵣ + C(q, q̇) q̇ᵣ + g with C the Christoffel matrix: the one-velocity recursion
C₁(q̇) q̇ᵣ (a_i with v_i × S q̇ᵣ, f with v ×* I w) is bilinear with C₁(q̇) q̇ the true
centripetal–Coriolis torque, and the Christoffel form Γ(q̇, q̇ᵣ) is the unique symmetric
bilinear map with that diagonal: Γ(x, y) = ½(C₁(x) y + C₁(y) x), which is what the
halves compute.  With q̇ᵣ = q̇ it is the plain RNEA.  The recursion is linear in each
link's θ_i = [m, h_x, h_y, h_z, Ī_xx, Ī_xy, Ī_xz, Ī_yy, Ī_yz, Ī_zz], which gives the
regressor column by column.

θ (length 13 n): the 10 n link parameters, then f_v (n), f_c (n), armature (n).

Kernels: :func:`rnea`, :func:`bias`, :func:`gravity`, :func:`mass_matrix` (CRBA), :func:`forward_dynamics`
(CRBA + Cholesky, in two halves :func:`dynamics_form` and :func:`dynamics_solve` so that a law
can use the plant's M and b in between; :func:`forward_dynamics_aba` is the articulated-body algorithm, measured
against it and ≈ 3× slower at n = 7, kept as an independent check), :func:`regressor`
(two-velocity), :func:`regressor_times` and :func:`regressor_transpose_times` (Y θ and
Yᵀ y in O(n) after :func:`two_velocity_pass`, what the adaptive laws use instead of
forming Y), :func:`filter_regressors` (G θ = M q̇ and R θ = −Cᵀ q̇ + g + F for filtered
laws), :func:`forward_kinematics`, :func:`link_frames`;
sizes :func:`n_joints`, :func:`n_theta`, :func:`work_size`; :func:`theta` (Python) and
:func:`theta_into` (compiled) read θ.  On a chain whose joints are all revolute about the
z axis of their joint frames (:func:`all_revolute_z`: every bundled model), the RNEA, the
bias, gravity, M and the forward dynamics run z-axis kernels (:func:`_form_z`:
one outward pass shared by the bias and the CRBA, one fused inward pass, the link
quantities carried in registers, :func:`sincos` for the joint angles); the generic
kernels serve every other chain.  The chain must be serial
(parent of joint i is i − 1, as :func:`neuroadapt.definitions.models.load` guarantees): the regressors
carry joint axes outward over i + 1 … n − 1.
"""

from __future__ import annotations

import numpy as np
from numba import njit

HEADER = 9
STRIDE = 43
REVOLUTE = 0
PRISMATIC = 1

# work array, per link (WL entries)
_E = 0  # 9: rotation parent → link coordinates (x_link = E x_parent), row-major
_R = 9  # 3: link origin in parent coordinates
_V = 12  # 6: velocity (ω, v) from q̇
_W = 18  # 6: velocity from q̇ᵣ
_A = 24  # 6: acceleration
_F = 30  # 6: force (n, f), accumulated inward
_IC = 36  # 10: (composite) inertia m, h, Ī (xx, xy, xz, yy, yz, zz)
_RW = 46  # 9: rotation link → base (columns: link axes in base coordinates)
_PW = 55  # 3: link origin in base coordinates
WL = 58


@njit(cache=True, _nrt=False)
def n_joints(pp):
    """Number of joints n."""
    return int(pp[0])


@njit(cache=True, _nrt=False)
def n_theta(pp):
    """Length of θ: 10 inertial parameters per link, then f_v, f_c and armature per joint."""
    return 13 * int(pp[0])


@njit(cache=True, _nrt=False)
def work_size(pp):
    """Length of the work array ``ws`` every kernel of this module needs."""
    n = int(pp[0])
    return (WL + 120) * n + n * n + 2 * n + 72


def theta(pp) -> np.ndarray:
    """θ (13 n) of a packed model, in the order of :func:`regressor`'s columns (plain
    Python; the same as :attr:`neuroadapt.definitions.models.Chain.theta`)."""
    n = int(pp[0])
    th = np.zeros(13 * n)
    for i in range(n):
        b = HEADER + i * STRIDE
        th[10 * i] = pp[b + 17]
        th[10 * i + 1:10 * i + 10] = pp[b + 34:b + 43]
        th[10 * n + i] = pp[b + 30]
        th[11 * n + i] = pp[b + 31]
        th[12 * n + i] = pp[b + 33]
    return th


# ---------------------------------------------------------------- 3-vectors as tuples
@njit(cache=True, _nrt=False, inline="always")
def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(cache=True, _nrt=False, inline="always")
def _add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@njit(cache=True, _nrt=False, inline="always")
def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit(cache=True, _nrt=False, inline="always")
def _scale(s, a):
    return (s * a[0], s * a[1], s * a[2])


@njit(cache=True, _nrt=False, inline="always")
def _store(x, o, nf):
    """Write a force (n, f) of two 3-tuples to x[o:o+6]."""
    x[o] = nf[0][0]
    x[o + 1] = nf[0][1]
    x[o + 2] = nf[0][2]
    x[o + 3] = nf[1][0]
    x[o + 4] = nf[1][1]
    x[o + 5] = nf[1][2]


@njit(cache=True, _nrt=False, inline="always")
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True, _nrt=False, inline="always")
def _get3(x, o):
    return (x[o], x[o + 1], x[o + 2])


@njit(cache=True, _nrt=False, inline="always")
def _put3(x, o, a):
    x[o] = a[0]
    x[o + 1] = a[1]
    x[o + 2] = a[2]


@njit(cache=True, _nrt=False, inline="always")
def _mat(x, o, a):
    """E a with E the row-major 3×3 at x[o:o+9]."""
    return (x[o] * a[0] + x[o + 1] * a[1] + x[o + 2] * a[2],
            x[o + 3] * a[0] + x[o + 4] * a[1] + x[o + 5] * a[2],
            x[o + 6] * a[0] + x[o + 7] * a[1] + x[o + 8] * a[2])


@njit(cache=True, _nrt=False, inline="always")
def _matT(x, o, a):
    """Eᵀ a with E the row-major 3×3 at x[o:o+9]."""
    return (x[o] * a[0] + x[o + 3] * a[1] + x[o + 6] * a[2],
            x[o + 1] * a[0] + x[o + 4] * a[1] + x[o + 7] * a[2],
            x[o + 2] * a[0] + x[o + 5] * a[1] + x[o + 8] * a[2])


@njit(cache=True, _nrt=False, inline="always")
def _sym(I, a):
    """Ī a with Ī = (xx, xy, xz, yy, yz, zz)."""
    return (I[0] * a[0] + I[1] * a[1] + I[2] * a[2],
            I[1] * a[0] + I[3] * a[1] + I[4] * a[2],
            I[2] * a[0] + I[4] * a[1] + I[5] * a[2])


# ---------------------------------------------------------------- model → link frames
@njit(cache=True, _nrt=False)
def _link_inertia(pp, i, ws):
    """Copy link i's m, h = m c, Ī (about the link origin) into ws[i*WL + _IC:…+10]."""
    b = HEADER + i * STRIDE
    o = i * WL + _IC
    ws[o] = pp[b + 17]
    for k in range(9):
        ws[o + 1 + k] = pp[b + 34 + k]


@njit(cache=True, _nrt=False)
def _joint_transform(pp, i, qi, ws):
    """Write E (parent → link coordinates) and r (link origin in parent coordinates)."""
    b = HEADER + i * STRIDE
    o = i * WL
    u = _get3(pp, b + 2)
    r0 = b + 5
    if int(pp[b + 1]) == REVOLUTE and u[0] == 0.0 and u[1] == 0.0 and u[2] == 1.0:
        # the common case, a z axis: E = Rot_z(−q) R0ᵀ, rows of R0ᵀ are the columns of R0
        c = np.cos(qi)
        s = np.sin(qi)
        for col in range(3):
            a0 = pp[r0 + 3 * col]
            a1 = pp[r0 + 3 * col + 1]
            ws[o + _E + col] = c * a0 + s * a1
            ws[o + _E + 3 + col] = c * a1 - s * a0
            ws[o + _E + 6 + col] = pp[r0 + 3 * col + 2]
        _put3(ws, o + _R, _get3(pp, b + 14))
    elif int(pp[b + 1]) == REVOLUTE:
        # R = R0 Rot(u, q);  E = Rᵀ = Rot(u, q)ᵀ R0ᵀ = Rot(u, −q) R0ᵀ
        c = np.cos(qi)
        s = np.sin(qi)
        t = 1.0 - c
        # Rot(u, q)ᵀ, row-major
        k00 = t * u[0] * u[0] + c
        k01 = t * u[0] * u[1] + s * u[2]
        k02 = t * u[0] * u[2] - s * u[1]
        k10 = t * u[0] * u[1] - s * u[2]
        k11 = t * u[1] * u[1] + c
        k12 = t * u[1] * u[2] + s * u[0]
        k20 = t * u[0] * u[2] + s * u[1]
        k21 = t * u[1] * u[2] - s * u[0]
        k22 = t * u[2] * u[2] + c
        for col in range(3):
            # column col of R0ᵀ is row col of R0
            a0 = pp[r0 + 3 * col]
            a1 = pp[r0 + 3 * col + 1]
            a2 = pp[r0 + 3 * col + 2]
            ws[o + _E + col] = k00 * a0 + k01 * a1 + k02 * a2
            ws[o + _E + 3 + col] = k10 * a0 + k11 * a1 + k12 * a2
            ws[o + _E + 6 + col] = k20 * a0 + k21 * a1 + k22 * a2
        _put3(ws, o + _R, _get3(pp, b + 14))
    else:
        for r in range(3):
            for col in range(3):
                ws[o + _E + 3 * r + col] = pp[r0 + 3 * col + r]
        _put3(ws, o + _R, _add(_get3(pp, b + 14), _scale(qi, _mat(pp, r0, u))))


@njit(cache=True, _nrt=False, inline="always")
def _motion_in(ws, o, w, v):
    """Motion vector (w, v) in parent coordinates → link coordinates (E, r at ws[o])."""
    r = _get3(ws, o + _R)
    return _mat(ws, o + _E, w), _mat(ws, o + _E, _add(v, _cross(w, r)))


@njit(cache=True, _nrt=False, inline="always")
def _force_out(ws, o, n, f):
    """Force (n, f) in link coordinates → parent coordinates (E, r at ws[o])."""
    fp = _matT(ws, o + _E, f)
    return _add(_matT(ws, o + _E, n), _cross(_get3(ws, o + _R), fp)), fp


@njit(cache=True, _nrt=False, inline="always")
def _link_force(I, m, h, al, aa, om, vl, omr, wl):
    """f = I a + ½(v ×* I w + w ×* I v) for one link, I from (m, h, Ī); returns (n, f)."""
    # I w and I v
    Nw = _add(_sym(I, omr), _cross(h, wl))
    Fw = _sub(_scale(m, wl), _cross(h, omr))
    Nv = _add(_sym(I, om), _cross(h, vl))
    Fv = _sub(_scale(m, vl), _cross(h, om))
    n = _add(_sym(I, aa), _cross(h, al))
    f = _sub(_scale(m, al), _cross(h, aa))
    # v ×* (N, F) = (ω × N + v × F, ω × F)
    n2 = _add(_add(_cross(om, Nw), _cross(vl, Fw)), _add(_cross(omr, Nv), _cross(wl, Fv)))
    f2 = _add(_cross(om, Fw), _cross(omr, Fv))
    return _add(n, _scale(0.5, n2)), _add(f, _scale(0.5, f2))


@njit(cache=True, _nrt=False)
def _friction_one(pp, i, qdi):
    b = HEADER + i * STRIDE
    fc = pp[b + 31]
    w = pp[b + 32]
    if fc == 0.0:
        dry = 0.0
    elif w > 0.0:
        dry = fc * np.tanh(qdi / w)
    else:
        dry = fc * np.sign(qdi)
    return pp[b + 30] * qdi + dry


@njit(cache=True, _nrt=False, inline="always")
def _link_force1(I, m, h, al, aa, om, vl):
    """f = I a + v ×* I v for one link (the one-velocity case of :func:`_link_force`)."""
    Nv = _add(_sym(I, om), _cross(h, vl))
    Fv = _sub(_scale(m, vl), _cross(h, om))
    n = _add(_add(_sym(I, aa), _cross(h, al)), _add(_cross(om, Nv), _cross(vl, Fv)))
    f = _add(_sub(_scale(m, al), _cross(h, aa)), _cross(om, Fv))
    return n, f


@njit(cache=True, _nrt=False)
def _forward_pass(pp, q, qd, qdr, qdd, gscale, two, ws):
    """Outward pass: link transforms, velocities v (q̇), w (q̇ᵣ, if ``two``), accelerations a."""
    n = int(pp[0])
    g = _get3(pp, 3)
    z = (0.0, 0.0, 0.0)
    for i in range(n):
        b = HEADER + i * STRIDE
        o = i * WL
        _joint_transform(pp, i, q[i], ws)
        par = int(pp[b])
        if par < 0:
            om, vl = z, z
            omr, wl = z, z
            aa, al = _motion_in(ws, o, z, _scale(-gscale, g))
        else:
            op = par * WL
            om, vl = _motion_in(ws, o, _get3(ws, op + _V), _get3(ws, op + _V + 3))
            if two:
                omr, wl = _motion_in(ws, o, _get3(ws, op + _W), _get3(ws, op + _W + 3))
            else:
                omr, wl = z, z
            aa, al = _motion_in(ws, o, _get3(ws, op + _A), _get3(ws, op + _A + 3))
        u = _get3(pp, b + 2)
        rev = int(pp[b + 1]) == REVOLUTE
        if not two:
            # a = X a_λ + S q̈ + v × S q̇, where v × S q̇ is (ω × u q̇, v × u q̇) for a revolute
            # joint and (0, ω × u q̇) for a prismatic one
            su = _scale(qd[i], u)
            if rev:
                aa = _add(aa, _add(_scale(qdd[i], u), _cross(om, su)))
                al = _add(al, _cross(vl, su))
                om = _add(om, su)
            else:
                al = _add(al, _add(_scale(qdd[i], u), _cross(om, su)))
                vl = _add(vl, su)
        else:
            su = _scale(qd[i], u)
            sr = _scale(qdr[i], u)
            if rev:
                aa = _add(aa, _add(_scale(qdd[i], u), _scale(0.5, _add(_cross(om, sr), _cross(omr, su)))))
                al = _add(al, _scale(0.5, _add(_cross(vl, sr), _cross(wl, su))))
                om = _add(om, su)
                omr = _add(omr, sr)
            else:
                al = _add(al, _add(_scale(qdd[i], u), _scale(0.5, _add(_cross(om, sr), _cross(omr, su)))))
                vl = _add(vl, su)
                wl = _add(wl, sr)
            _put3(ws, o + _W, omr)
            _put3(ws, o + _W + 3, wl)
        _put3(ws, o + _V, om)
        _put3(ws, o + _V + 3, vl)
        _put3(ws, o + _A, aa)
        _put3(ws, o + _A + 3, al)


@njit(cache=True, _nrt=False)
def _newton_euler(pp, q, qd, qdd, gscale, fric, ws, out):
    """out = M q̈ + C(q, q̇) q̇ + gscale·g(q) [+ F(q̇) + armature·q̈ if fric] (RNEA): the
    z-axis kernel :func:`_newton_euler_z` when :func:`all_revolute_z`, else the generic one."""
    if all_revolute_z(pp):
        _newton_euler_z(pp, q, qd, qdd, gscale, fric, ws, out)
    else:
        _newton_euler_generic(pp, q, qd, qdd, gscale, fric, ws, out)


@njit(cache=True, _nrt=False)
def _newton_euler_generic(pp, q, qd, qdd, gscale, fric, ws, out):
    """:func:`_newton_euler` for any joint types and axes."""
    n = int(pp[0])
    _forward_pass(pp, q, qd, qd, qdd, gscale, False, ws)
    for i in range(n):
        b = HEADER + i * STRIDE
        o = i * WL
        I = (pp[b + 37], pp[b + 38], pp[b + 39], pp[b + 40], pp[b + 41], pp[b + 42])
        nn, ff = _link_force1(I, pp[b + 17], _get3(pp, b + 34), _get3(ws, o + _A + 3), _get3(ws, o + _A),
                              _get3(ws, o + _V), _get3(ws, o + _V + 3))
        _put3(ws, o + _F, nn)
        _put3(ws, o + _F + 3, ff)
    for i in range(n - 1, -1, -1):
        b = HEADER + i * STRIDE
        o = i * WL
        nn = _get3(ws, o + _F)
        ff = _get3(ws, o + _F + 3)
        u = _get3(pp, b + 2)
        t = _dot(u, nn) if int(pp[b + 1]) == REVOLUTE else _dot(u, ff)
        if fric:
            t += _friction_one(pp, i, qd[i]) + pp[b + 33] * qdd[i]
        out[i] = t
        par = int(pp[b])
        if par >= 0:
            np_, fp = _force_out(ws, o, nn, ff)
            op = par * WL + _F
            _put3(ws, op, _add(_get3(ws, op), np_))
            _put3(ws, op + 3, _add(_get3(ws, op + 3), fp))


# ---------------------------------------------------------------- revolute z-axis chains
# Every bundled model (and any chain whose joint frames put the axis on z, the MJCF and
# DH convention) has S = (e_z, 0) for every joint: S q̇ adds to ω_z alone, Sᵀ f is n_z,
# I S is column z of Ī and (−h_y, h_x, 0).  The kernels below use that, carry the
# velocities, accelerations, forces and composite inertias from link to link in
# registers instead of the work array, and share one outward pass (sin/cos, link
# transforms) between the bias and the CRBA.  Same mathematics as the generic kernels
# (tested against them and against Pinocchio and MuJoCo).

# fdlibm's polynomial kernels of sin and cos on [−π/4, π/4] (k_sin.c, k_cos.c; < 1 ulp)
# and its two-part π/2 (e_rem_pio2.c): π/2 = _PIO2_1 + _PIO2_1T, _PIO2_1 with 33 bits,
# so k·_PIO2_1 is exact for |k| < 2²⁰
_S1 = -1.66666666666666324348e-01
_S2 = 8.33333333332248946124e-03
_S3 = -1.98412698298579493134e-04
_S4 = 2.75573137070700676789e-06
_S5 = -2.50507602534068634195e-08
_S6 = 1.58969099521155010221e-10
_C1 = 4.16666666666666019037e-02
_C2 = -1.38888888888741095749e-03
_C3 = 2.48015872894767294178e-05
_C4 = -2.75573143513906633035e-07
_C5 = 2.08757232129817482790e-09
_C6 = -1.13596475577881948265e-11
_INVPIO2 = 6.36619772367581382433e-01
_PIO2_1 = 1.57079632673412561417e+00
_PIO2_1T = 6.07710050650619224932e-11


@njit(cache=True, _nrt=False, inline="always")
def sincos(x):
    """(sin x, cos x) with one shared range reduction: x = k π/2 + r, |r| ≤ π/4, fdlibm's
    polynomials for sin r and cos r, the quadrant k mod 4 picks and signs them.  For
    |x| ≤ 4·10⁵ within 1 ulp of libm's at random arguments and within 1.2·10⁻¹⁶ absolute
    everywhere (next to a zero of sin or cos far from 0, e.g. sin(10π), the 85-bit π/2
    leaves ≈ 10⁻²⁵ absolute on the tiny result); beyond that, and for inf and nan, libm's
    sin and cos.  Inside the forward dynamics it saves ≈ 0.09 µs of 1.25 (7 pairs, Panda)."""
    if not abs(x) <= 4.0e5:
        return np.sin(x), np.cos(x)
    k = np.round(x * _INVPIO2)
    r = (x - k * _PIO2_1) - k * _PIO2_1T
    z = r * r
    w = z * z
    ps = _S2 + z * (_S3 + z * _S4) + z * w * (_S5 + z * _S6)
    s = r + z * r * (_S1 + z * ps)
    pc = z * (_C1 + z * (_C2 + z * _C3)) + w * w * (_C4 + z * (_C5 + z * _C6))
    hz = 0.5 * z
    w1 = 1.0 - hz
    c = w1 + (((1.0 - w1) - hz) + z * pc)
    quadrant = int(k) & 3
    if quadrant == 0:
        return s, c
    if quadrant == 1:
        return c, -s
    if quadrant == 2:
        return -s, -c
    return -c, s


@njit(cache=True, _nrt=False)
def all_revolute_z(pp):
    """True if the chain is serial and every joint is revolute about the z axis of its
    joint frame (u = (0, 0, 1) exactly): the case of the z-axis kernels."""
    n = int(pp[0])
    for i in range(n):
        b = HEADER + i * STRIDE
        if not (int(pp[b]) == i - 1 and int(pp[b + 1]) == REVOLUTE
                and pp[b + 2] == 0.0 and pp[b + 3] == 0.0 and pp[b + 4] == 1.0):
            return False
    return True


@njit(cache=True, _nrt=False, inline="always")
def _e_z(pp, i, qi, ws):
    """E = Rot_z(−q) R0ᵀ (parent → link coordinates) of joint i, as a 9-tuple (row-major),
    also written to ws[i*WL + _E:…+9] for the inward passes."""
    r0 = HEADER + i * STRIDE + 5
    s, c = sincos(qi)
    # rows of R0ᵀ are the columns of R0
    E = (c * pp[r0] + s * pp[r0 + 1], c * pp[r0 + 3] + s * pp[r0 + 4], c * pp[r0 + 6] + s * pp[r0 + 7],
         c * pp[r0 + 1] - s * pp[r0], c * pp[r0 + 4] - s * pp[r0 + 3], c * pp[r0 + 7] - s * pp[r0 + 6],
         pp[r0 + 2], pp[r0 + 5], pp[r0 + 8])
    o = i * WL + _E
    for k in range(9):
        ws[o + k] = E[k]
    return E


@njit(cache=True, _nrt=False, inline="always")
def _e_get(ws, i):
    o = i * WL + _E
    return (ws[o], ws[o + 1], ws[o + 2], ws[o + 3], ws[o + 4], ws[o + 5], ws[o + 6], ws[o + 7], ws[o + 8])


@njit(cache=True, _nrt=False, inline="always")
def _e_times(E, a):
    """E a for the 9-tuple E (row-major)."""
    return (E[0] * a[0] + E[1] * a[1] + E[2] * a[2],
            E[3] * a[0] + E[4] * a[1] + E[5] * a[2],
            E[6] * a[0] + E[7] * a[1] + E[8] * a[2])


@njit(cache=True, _nrt=False, inline="always")
def _et_times(E, a):
    """Eᵀ a for the 9-tuple E (row-major)."""
    return (E[0] * a[0] + E[3] * a[1] + E[6] * a[2],
            E[1] * a[0] + E[4] * a[1] + E[7] * a[2],
            E[2] * a[0] + E[5] * a[1] + E[8] * a[2])


@njit(cache=True, _nrt=False, inline="always")
def _outward_z(pp, q, qd, qdd, gscale, ws):
    """The outward pass of the RNEA on a z-axis chain: E of every link into ws (:func:`_e_z`)
    and its force f_i = I_i a_i + v_i ×* I_i v_i (n, f) into ws[i*WL + _F:…+6], with
    v_i = X v_{i−1} + e_z q̇_i, a_i = X a_{i−1} + e_z q̈_i + v_i × e_z q̇_i, a_0 from
    (0, −gscale·g).  Velocities and accelerations stay in registers."""
    n = int(pp[0])
    z3 = (0.0, 0.0, 0.0)
    om, vl, aa, al = z3, z3, z3, z3
    for i in range(n):
        b = HEADER + i * STRIDE
        E = _e_z(pp, i, q[i], ws)
        if i == 0:
            om, vl, aa = z3, z3, z3
            al = _e_times(E, _scale(-gscale, _get3(pp, 3)))
        else:
            r = _get3(pp, b + 14)
            vl = _e_times(E, _add(vl, _cross(om, r)))
            om = _e_times(E, om)
            al = _e_times(E, _add(al, _cross(aa, r)))
            aa = _e_times(E, aa)
        w = qd[i]
        # + e_z q̈ + (ω × e_z w, v × e_z w), ω before adding e_z w (which is ∥ e_z w)
        aa = (aa[0] + om[1] * w, aa[1] - om[0] * w, aa[2] + qdd[i])
        al = (al[0] + vl[1] * w, al[1] - vl[0] * w, al[2])
        om = (om[0], om[1], om[2] + w)
        I = (pp[b + 37], pp[b + 38], pp[b + 39], pp[b + 40], pp[b + 41], pp[b + 42])
        nn, ff = _link_force1(I, pp[b + 17], _get3(pp, b + 34), al, aa, om, vl)
        o = i * WL + _F
        _put3(ws, o, nn)
        _put3(ws, o + 3, ff)


@njit(cache=True, _nrt=False, inline="always")
def _force_to_parent(E, r, nn, ff):
    """Force (n, f) in link coordinates → parent coordinates: (Eᵀ n + r × Eᵀ f, Eᵀ f)."""
    fp = _et_times(E, ff)
    return _add(_et_times(E, nn), _cross(r, fp)), fp


@njit(cache=True, _nrt=False)
def _newton_euler_z(pp, q, qd, qdd, gscale, fric, ws, out):
    """:func:`_newton_euler` on a z-axis chain (:func:`all_revolute_z`)."""
    n = int(pp[0])
    _outward_z(pp, q, qd, qdd, gscale, ws)
    z3 = (0.0, 0.0, 0.0)
    cn, cf = z3, z3  # the child's force in this link's coordinates
    for i in range(n - 1, -1, -1):
        b = HEADER + i * STRIDE
        o = i * WL + _F
        nn = _add(_get3(ws, o), cn)
        ff = _add(_get3(ws, o + 3), cf)
        t = nn[2]
        if fric:
            t += _friction_one(pp, i, qd[i]) + pp[b + 33] * qdd[i]
        out[i] = t
        if i > 0:
            cn, cf = _force_to_parent(_e_get(ws, i), _get3(pp, b + 14), nn, ff)


@njit(cache=True, _nrt=False, inline="always")
def _inward_crba_z(pp, qd, ws, L, c, f, bias):
    """The inward pass of the CRBA on a z-axis chain, E of every link in ws: M into the
    lower triangle of the flat L[i*n + j] (j ≤ i) and, if ``bias``, the two parts of
    b(q, q̇) = c + f, c = C(q, q̇) q̇ + g(q) (from the link forces :func:`_outward_z` left
    in ws) and f = F(q̇), into ``c`` and ``f``, in the same pass.  The composite inertia
    (m, h, Ī) and the bias force are carried inward in registers; column i of M below
    the diagonal is e_zᵀ of I_i^c e_z carried inward, M_ij = n_z in frame j."""
    n = int(pp[0])
    z3 = (0.0, 0.0, 0.0)
    cn, cf = z3, z3
    cm = 0.0
    chv = z3
    cI = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for i in range(n - 1, -1, -1):
        b = HEADER + i * STRIDE
        r = _get3(pp, b + 14)
        E = _e_get(ws, i)
        if bias:
            o = i * WL + _F
            nn = _add(_get3(ws, o), cn)
            ff = _add(_get3(ws, o + 3), cf)
            c[i] = nn[2]
            f[i] = _friction_one(pp, i, qd[i])
            if i > 0:
                cn, cf = _force_to_parent(E, r, nn, ff)
        m = pp[b + 17] + cm
        h = _add(_get3(pp, b + 34), chv)
        I = (pp[b + 37] + cI[0], pp[b + 38] + cI[1], pp[b + 39] + cI[2], pp[b + 40] + cI[3],
             pp[b + 41] + cI[4], pp[b + 42] + cI[5])
        # F = I^c e_z = (Ī e_z, −h × e_z)
        fa = (I[2], I[4], I[5])
        fl = (-h[1], h[0], 0.0)
        L[i * n + i] = I[5] + pp[b + 33]
        for j in range(i, 1, -1):
            fa, fl = _force_to_parent(_e_get(ws, j), _get3(pp, HEADER + j * STRIDE + 14), fa, fl)
            L[i * n + j - 1] = fa[2]
        if i > 0:
            # into frame 0 only its n_z is needed (the same expression; the rest is dead)
            L[i * n] = _force_to_parent(_e_get(ws, 1), _get3(pp, HEADER + STRIDE + 14), fa, fl)[0][2]
        if i > 0:
            # composite inertia in parent coordinates: h' = Eᵀh + m r,
            # Ī' = Eᵀ Ī E − [r×][h'' ×] − [h''×][r×] − m [r×]², h'' = Eᵀ h (as in _crba)
            hp = _et_times(E, h)
            c0 = _et_times(E, _sym(I, (E[0], E[3], E[6])))
            c1 = _et_times(E, _sym(I, (E[1], E[4], E[7])))
            c2 = _et_times(E, _sym(I, (E[2], E[5], E[8])))
            rh = _dot(r, hp)
            rr = _dot(r, r)
            cm = m
            chv = (hp[0] + m * r[0], hp[1] + m * r[1], hp[2] + m * r[2])
            cI = (c0[0] + 2.0 * rh - 2.0 * r[0] * hp[0] + m * (rr - r[0] * r[0]),
                  c1[0] - r[0] * hp[1] - hp[0] * r[1] - m * r[0] * r[1],
                  c2[0] - r[0] * hp[2] - hp[0] * r[2] - m * r[0] * r[2],
                  c1[1] + 2.0 * rh - 2.0 * r[1] * hp[1] + m * (rr - r[1] * r[1]),
                  c2[1] - r[1] * hp[2] - hp[1] * r[2] - m * r[1] * r[2],
                  c2[2] + 2.0 * rh - 2.0 * r[2] * hp[2] + m * (rr - r[2] * r[2]))


@njit(cache=True, _nrt=False)
def _crba_z(pp, q, ws, M):
    """Mass matrix of a z-axis chain into the flat M[i*n + j] (both triangles)."""
    n = int(pp[0])
    for i in range(n):
        _e_z(pp, i, q[i], ws)
    _inward_crba_z(pp, q, ws, M, q, q, False)
    for i in range(n):
        for j in range(i):
            M[j * n + i] = M[i * n + j]


@njit(cache=True, _nrt=False, inline="always")
def _form_z(pp, q, qd, ws):
    """:func:`dynamics_form` on a z-axis chain: one outward pass (sin/cos, E, the link
    forces at q̈ = 0), one inward pass for the bias and M together."""
    n = int(pp[0])
    # q̈ = 0 in the bias: the last n entries of ws (zeroed), which the kernel only reads
    _zero_tail(pp, ws)
    _outward_z(pp, q, qd, ws[(WL + 120) * n + n * n + n:], 1.0, ws)
    o = formed_at(n)
    _inward_crba_z(pp, qd, ws, ws[o + 2 * n:o + 2 * n + n * n], ws[o:o + n], ws[o + n:o + 2 * n], True)


@njit(cache=True, _nrt=False)
def rnea(pp, q, qd, qdd, ws, out):
    """Inverse dynamics τ = M(q) q̈ + C(q, q̇) q̇ + g(q) + F(q̇) (+ armature·q̈), by RNEA."""
    _newton_euler(pp, q, qd, qdd, 1.0, True, ws, out)


@njit(cache=True, _nrt=False)
def _zero_tail(pp, ws):
    """Zero the last n entries of ws (the q̈ = 0 of the bias); callers slice them."""
    n = int(pp[0])
    for i in range((WL + 120) * n + n * n + n, (WL + 120) * n + n * n + 2 * n):
        ws[i] = 0.0


@njit(cache=True, _nrt=False)
def _bias_parts(pp, q, qd, gscale, fric, ws, out):
    """out = C(q, q̇) q̇ + gscale·g(q) [+ F(q̇) if fric]: the RNEA at q̈ = 0 (the Python
    layer's rigid-body bias and gravity torque switch the parts)."""
    _zero_tail(pp, ws)
    n = int(pp[0])
    _newton_euler(pp, q, qd, ws[(WL + 120) * n + n * n + n:], gscale, fric, ws, out)


@njit(cache=True, _nrt=False)
def bias(pp, q, qd, ws, out):
    """Bias b(q, q̇) = C(q, q̇) q̇ + g(q) + F(q̇): the RNEA at q̈ = 0."""
    _bias_parts(pp, q, qd, 1.0, True, ws, out)


@njit(cache=True, _nrt=False)
def gravity(pp, q, ws, out):
    """Gravity torque g(q): the RNEA at q̇ = q̈ = 0 without friction (which is zero at
    q̇ = 0 anyway)."""
    _zero_tail(pp, ws)
    n = int(pp[0])
    z = ws[(WL + 120) * n + n * n + n:(WL + 120) * n + n * n + 2 * n]
    _newton_euler(pp, q, z, z, 1.0, False, ws, out)


@njit(cache=True, _nrt=False)
def _crba(pp, q, ws, M, ld, have_transforms):
    """Mass matrix by the composite-rigid-body algorithm into the flat M[i*ld + j]; the link
    transforms are taken from ws if ``have_transforms`` (a forward pass just wrote them)."""
    n = int(pp[0])
    for i in range(n):
        if not have_transforms:
            _joint_transform(pp, i, q[i], ws)
        _link_inertia(pp, i, ws)
    for i in range(n - 1, -1, -1):
        b = HEADER + i * STRIDE
        o = i * WL
        oi = o + _IC
        m = ws[oi]
        h = _get3(ws, oi + 1)
        I = (ws[oi + 4], ws[oi + 5], ws[oi + 6], ws[oi + 7], ws[oi + 8], ws[oi + 9])
        u = _get3(pp, b + 2)
        # F = I_c S
        if int(pp[b + 1]) == REVOLUTE:
            nn = _sym(I, u)
            ff = _scale(-1.0, _cross(h, u))
            M[i * ld + i] = _dot(u, nn) + pp[b + 33]
        else:
            nn = _cross(h, u)
            ff = _scale(m, u)
            M[i * ld + i] = _dot(u, ff) + pp[b + 33]
        j = i
        while int(pp[HEADER + j * STRIDE]) >= 0:
            nn, ff = _force_out(ws, j * WL, nn, ff)
            j = int(pp[HEADER + j * STRIDE])
            bj = HEADER + j * STRIDE
            uj = _get3(pp, bj + 2)
            mij = _dot(uj, nn) if int(pp[bj + 1]) == REVOLUTE else _dot(uj, ff)
            M[i * ld + j] = mij
            M[j * ld + i] = mij
        par = int(pp[b])
        if par >= 0:
            # composite inertia in parent coordinates: h' = Eᵀh + m r,
            # Ī' = Eᵀ Ī E − [r×][h'' ×] − [h''×][r×] − m [r×]², h'' = Eᵀ h
            r = _get3(ws, o + _R)
            hp = _matT(ws, o + _E, h)
            # Eᵀ Ī E column by column
            c0 = _matT(ws, o + _E, _sym(I, (ws[o + _E], ws[o + _E + 3], ws[o + _E + 6])))
            c1 = _matT(ws, o + _E, _sym(I, (ws[o + _E + 1], ws[o + _E + 4], ws[o + _E + 7])))
            c2 = _matT(ws, o + _E, _sym(I, (ws[o + _E + 2], ws[o + _E + 5], ws[o + _E + 8])))
            rh = _dot(r, hp)
            rr = _dot(r, r)
            # −[a×][b×] − [b×][a×] = 2(a·b)1 − a bᵀ − b aᵀ ;  −m[r×]² = m(|r|²1 − r rᵀ)
            op = par * WL + _IC
            ws[op] += m
            ws[op + 1] += hp[0] + m * r[0]
            ws[op + 2] += hp[1] + m * r[1]
            ws[op + 3] += hp[2] + m * r[2]
            ws[op + 4] += c0[0] + 2.0 * rh - 2.0 * r[0] * hp[0] + m * (rr - r[0] * r[0])
            ws[op + 5] += c1[0] - r[0] * hp[1] - hp[0] * r[1] - m * r[0] * r[1]
            ws[op + 6] += c2[0] - r[0] * hp[2] - hp[0] * r[2] - m * r[0] * r[2]
            ws[op + 7] += c1[1] + 2.0 * rh - 2.0 * r[1] * hp[1] + m * (rr - r[1] * r[1])
            ws[op + 8] += c2[1] - r[1] * hp[2] - hp[1] * r[2] - m * r[1] * r[2]
            ws[op + 9] += c2[2] + 2.0 * rh - 2.0 * r[2] * hp[2] + m * (rr - r[2] * r[2])


@njit(cache=True, _nrt=False)
def mass_matrix(pp, q, ws, M):
    """Joint-space inertia matrix M(q) (n, n), armature included, by CRBA."""
    n = int(pp[0])
    off = (WL + 120) * n
    Mf = ws[off:off + n * n]
    if all_revolute_z(pp):
        _crba_z(pp, q, ws, Mf)
    else:
        _crba(pp, q, ws, Mf, n, False)
    for i in range(n):
        for j in range(n):
            M[i, j] = Mf[i * n + j]


@njit(cache=True, _nrt=False)
def forward_dynamics(pp, q, qd, tau, ws, qdd):
    """q̈ = M(q)⁻¹ (τ − b(q, q̇)): :func:`dynamics_form` (CRBA and the bias by RNEA; the
    fused z-axis passes when :func:`all_revolute_z`), then :func:`dynamics_solve` (an
    in-place Cholesky solve)."""
    dynamics_form(pp, q, qd, ws)
    dynamics_solve(pp, tau, ws, qdd)


@njit(cache=True, _nrt=False, inline="always")
def formed_at(n):
    """Offset in ``ws`` of what :func:`dynamics_form` leaves there: c (n), f (n), then M's
    lower triangle as the flat L[i*n + j], j ≤ i (n²; the upper triangle is not written)."""
    return WL * n


@njit(cache=True, _nrt=False)
def dynamics_form(pp, q, qd, ws):
    """The first half of :func:`forward_dynamics`: M(q) (armature included) and the bias
    b(q, q̇) = c + f into ``ws`` at :func:`formed_at` — on a z-axis chain
    (:func:`all_revolute_z`) c = C(q, q̇) q̇ + g(q) and f = F(q̇) (friction), otherwise all
    of b in c and f = 0 — for :func:`dynamics_solve`, and for a law that needs the
    plant's own M and b at this state (computed torque under ideal sensing)."""
    form_as(pp, q, qd, ws, all_revolute_z(pp))


@njit(cache=True, _nrt=False)
def form_as(pp, q, qd, ws, zaxis):
    """:func:`dynamics_form` with ``zaxis`` = :func:`all_revolute_z` (pp) known (the closed
    loop checks it once per run, not at every evaluation: ≈ 20 ns of a 1.2 µs forward
    dynamics on the Panda)."""
    if zaxis:
        _form_z(pp, q, qd, ws)
    else:
        _form_generic(pp, q, qd, ws)


@njit(cache=True, _nrt=False)
def _form_generic(pp, q, qd, ws):
    """:func:`dynamics_form` for any joint types and axes: the bias pass (all of b in c),
    then the CRBA on the link transforms that pass left in ``ws``."""
    n = int(pp[0])
    o = formed_at(n)
    _zero_tail(pp, ws)
    _newton_euler_generic(pp, q, qd, ws[(WL + 120) * n + n * n + n:], 1.0, True, ws, ws[o:o + n])
    for i in range(n):
        ws[o + n + i] = 0.0
    _crba(pp, q, ws, ws[o + 2 * n:o + 2 * n + n * n], n, True)


@njit(cache=True, _nrt=False)
def _forward_dynamics_generic(pp, q, qd, tau, ws, qdd):
    """:func:`forward_dynamics` by the generic kernels whatever the chain (the z-axis
    kernels' check, tests/test_chain_fast_paths.py)."""
    _form_generic(pp, q, qd, ws)
    dynamics_solve(pp, tau, ws, qdd)


@njit(cache=True, _nrt=False)
def dynamics_solve(pp, tau, ws, qdd):
    """The second half of :func:`forward_dynamics`: q̈ = M⁻¹ ((τ − c) − f) from what
    :func:`dynamics_form` left in ``ws`` (M is factorised in place: form again before the
    next solve)."""
    n = int(pp[0])
    o = formed_at(n)
    for i in range(n):
        qdd[i] = tau[i] - ws[o + i] - ws[o + n + i]
    _cholesky_solve(ws[o + 2 * n:o + 2 * n + n * n], n, qdd)


@njit(cache=True, _nrt=False, inline="always")
def _cholesky_solve(L, n, x):
    """x ← M⁻¹ x for the symmetric positive-definite M in the lower triangle of the flat
    L[i*n + j] (j ≤ i; the upper triangle is not read): M = L Lᵀ in place, then the two
    triangular solves.  The diagonal keeps 1 / L_jj, so that each pivot costs one
    division and the solves none (7 divisions instead of 42 at n = 7, off the solves'
    chains of dependent operations).  A pivot that is not positive (M not positive
    definite in floating point) makes x NaN."""
    for j in range(n):
        d = L[j * n + j]
        for k in range(j):
            d -= L[j * n + k] * L[j * n + k]
        if not d > 0.0:  # not positive definite in floating point (a huge payload): q̈ is
            for i in range(n):  # undefined, and the loop reports the non-finite state
                x[i] = np.nan
            return
        inv = 1.0 / np.sqrt(d)
        L[j * n + j] = inv
        for i in range(j + 1, n):
            s = L[i * n + j]
            for k in range(j):
                s -= L[i * n + k] * L[j * n + k]
            L[i * n + j] = s * inv
    for i in range(n):
        s = x[i]
        for k in range(i):
            s -= L[i * n + k] * x[k]
        x[i] = s * L[i * n + i]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, n):
            s -= L[k * n + i] * x[k]
        x[i] = s * L[i * n + i]


@njit(cache=True, _nrt=False)
def forward_dynamics_aba(pp, q, qd, tau, ws, qdd):
    """q̈ by the articulated-body algorithm (Featherstone, Table 7.1); the same result as
    :func:`forward_dynamics`, kept to measure one against the other (see
    docs/performance.md).  Articulated inertias as explicit 6 × 6 matrices."""
    n = int(pp[0])
    _zero_tail(pp, ws)
    # velocities v, transforms; the accelerations written here are not used
    _forward_pass(pp, q, qd, qd, ws[(WL + 120) * n + n * n + n:], 0.0, False, ws)
    S0 = WL * n  # per link at S0 + 120 i: IA (36), pA (6), U (6), D, u, c (6)
    X = (WL + 120) * n + n * n + 2 * n  # 6 × 6 motion transform, then 6 × 6 product
    T = X + 36
    for i in range(n):
        b = HEADER + i * STRIDE
        o = i * WL
        c = S0 + 120 * i
        m = pp[b + 17]
        h = _get3(pp, b + 34)
        Ib = (pp[b + 37], pp[b + 38], pp[b + 39], pp[b + 40], pp[b + 41], pp[b + 42])
        # IA = [[Ī, [h×]], [[h×]ᵀ, m 1]]
        full = (Ib[0], Ib[1], Ib[2], Ib[1], Ib[3], Ib[4], Ib[2], Ib[4], Ib[5])
        hx = (0.0, -h[2], h[1], h[2], 0.0, -h[0], -h[1], h[0], 0.0)
        for r in range(3):
            for k in range(3):
                ws[c + 6 * r + k] = full[3 * r + k]
                ws[c + 6 * r + 3 + k] = hx[3 * r + k]
                ws[c + 6 * (3 + r) + k] = hx[3 * k + r]
                ws[c + 6 * (3 + r) + 3 + k] = m if r == k else 0.0
        om = _get3(ws, o + _V)
        vl = _get3(ws, o + _V + 3)
        nn, ff = _link_force1(Ib, m, h, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), om, vl)  # v ×* I v
        _put3(ws, c + 36, nn)
        _put3(ws, c + 39, ff)
        u = _get3(pp, b + 2)
        su = _scale(qd[i], u)
        # c_i = v_i × S q̇_i (the velocity-product acceleration)
        if int(pp[b + 1]) == REVOLUTE:
            _put3(ws, c + 50, _cross(om, su))
            _put3(ws, c + 53, _cross(vl, su))
        else:
            _put3(ws, c + 50, (0.0, 0.0, 0.0))
            _put3(ws, c + 53, _cross(om, su))
    for i in range(n - 1, -1, -1):
        b = HEADER + i * STRIDE
        o = i * WL
        c = S0 + 120 * i
        u = _get3(pp, b + 2)
        off = 0 if int(pp[b + 1]) == REVOLUTE else 3
        # U = IA S (column(s) off … off+2 against u), D = Sᵀ U, u_i = τ − F − Sᵀ pA
        for r in range(6):
            ws[c + 42 + r] = (ws[c + 6 * r + off] * u[0] + ws[c + 6 * r + off + 1] * u[1]
                              + ws[c + 6 * r + off + 2] * u[2])
        D = ws[c + 42 + off] * u[0] + ws[c + 43 + off] * u[1] + ws[c + 44 + off] * u[2] + pp[b + 33]
        ui = tau[i] - _friction_one(pp, i, qd[i]) - (ws[c + 36 + off] * u[0] + ws[c + 37 + off] * u[1]
                                                      + ws[c + 38 + off] * u[2])
        ws[c + 48] = D
        ws[c + 49] = ui
        par = int(pp[b])
        if par < 0:
            continue
        # Ia = IA − U Uᵀ / D (in place), pa = pA + Ia c + U u / D
        for r in range(6):
            for k in range(6):
                ws[c + 6 * r + k] -= ws[c + 42 + r] * ws[c + 42 + k] / D
        for r in range(6):
            acc = ws[c + 36 + r] + ws[c + 42 + r] * ui / D
            for k in range(6):
                acc += ws[c + 6 * r + k] * ws[c + 50 + k]
            ws[T + r] = acc
        # to the parent: pA_p += Xᵀ pa, IA_p += Xᵀ Ia X with X = [[E, 0], [−E [r×], E]]
        cp = S0 + 120 * par
        np_, fp = _force_out(ws, o, _get3(ws, T), _get3(ws, T + 3))
        _put3(ws, cp + 36, _add(_get3(ws, cp + 36), np_))
        _put3(ws, cp + 39, _add(_get3(ws, cp + 39), fp))
        rr = _get3(ws, o + _R)
        for r in range(6):
            for k in range(6):
                ws[X + 6 * r + k] = 0.0
        for r in range(3):
            for k in range(3):
                e = ws[o + _E + 3 * r + k]
                ws[X + 6 * r + k] = e
                ws[X + 6 * (3 + r) + 3 + k] = e
        # −E [r×]: row r of E times the columns of [r×]
        rx = (0.0, -rr[2], rr[1], rr[2], 0.0, -rr[0], -rr[1], rr[0], 0.0)
        for r in range(3):
            for k in range(3):
                acc = 0.0
                for j in range(3):
                    acc += ws[o + _E + 3 * r + j] * rx[3 * j + k]
                ws[X + 6 * (3 + r) + k] = -acc
        # T = Ia X, then IA_p += Xᵀ T
        for r in range(6):
            for k in range(6):
                acc = 0.0
                for j in range(6):
                    acc += ws[c + 6 * r + j] * ws[X + 6 * j + k]
                ws[T + 6 * r + k] = acc
        for r in range(6):
            for k in range(6):
                acc = 0.0
                for j in range(6):
                    acc += ws[X + 6 * j + r] * ws[T + 6 * j + k]
                ws[cp + 6 * r + k] += acc
    g = _get3(pp, 3)
    for i in range(n):
        b = HEADER + i * STRIDE
        o = i * WL
        c = S0 + 120 * i
        par = int(pp[b])
        if par < 0:
            aa, al = _motion_in(ws, o, (0.0, 0.0, 0.0), _scale(-1.0, g))
        else:
            aa, al = _motion_in(ws, o, _get3(ws, par * WL + _A), _get3(ws, par * WL + _A + 3))
        aa = _add(aa, _get3(ws, c + 50))
        al = _add(al, _get3(ws, c + 53))
        Ua = _get3(ws, c + 42)
        Ul = _get3(ws, c + 45)
        a_i = (ws[c + 49] - _dot(Ua, aa) - _dot(Ul, al)) / ws[c + 48]
        qdd[i] = a_i
        u = _get3(pp, b + 2)
        if int(pp[b + 1]) == REVOLUTE:
            aa = _add(aa, _scale(a_i, u))
        else:
            al = _add(al, _scale(a_i, u))
        _put3(ws, o + _A, aa)
        _put3(ws, o + _A + 3, al)


@njit(cache=True, _nrt=False)
def regressor(pp, q, qd, qd_r, qdd_r, ws, Y):
    """Slotine–Li regressor Y (n, 13 n): Y θ = M q̈ᵣ + C(q, q̇) q̇ᵣ + g + F_v q̇ + F_c(q̇) + a q̈ᵣ.

    C is the Christoffel matrix (Ṁ − 2C skew); columns 10 i … 10 i + 9 are link i's
    [m, h, Ī], then f_v, f_c and armature per joint (see the module docstring).
    """
    n = int(pp[0])
    _forward_pass(pp, q, qd, qd_r, qdd_r, 1.0, True, ws)
    nt = 13 * n
    for i in range(n):
        for k in range(nt):
            Y[i, k] = 0.0
    R = WL * n  # link i's force for each unit parameter k: (n, f) at R + 60 i + 6 k (of 120 n)
    z3 = (0.0, 0.0, 0.0)
    z6 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for i in range(n):
        o = i * WL
        al = _get3(ws, o + _A + 3)
        aa = _get3(ws, o + _A)
        om = _get3(ws, o + _V)
        vl = _get3(ws, o + _V + 3)
        omr = _get3(ws, o + _W)
        wl = _get3(ws, o + _W + 3)
        c = R + 60 * i
        # one call per parameter with literal unit arguments (the zeros fold away)
        _store(ws, c, _link_force(z6, 1.0, z3, al, aa, om, vl, omr, wl))
        _store(ws, c + 6, _link_force(z6, 0.0, (1.0, 0.0, 0.0), al, aa, om, vl, omr, wl))
        _store(ws, c + 12, _link_force(z6, 0.0, (0.0, 1.0, 0.0), al, aa, om, vl, omr, wl))
        _store(ws, c + 18, _link_force(z6, 0.0, (0.0, 0.0, 1.0), al, aa, om, vl, omr, wl))
        _store(ws, c + 24, _link_force((1.0, 0.0, 0.0, 0.0, 0.0, 0.0), 0.0, z3, al, aa, om, vl, omr, wl))
        _store(ws, c + 30, _link_force((0.0, 1.0, 0.0, 0.0, 0.0, 0.0), 0.0, z3, al, aa, om, vl, omr, wl))
        _store(ws, c + 36, _link_force((0.0, 0.0, 1.0, 0.0, 0.0, 0.0), 0.0, z3, al, aa, om, vl, omr, wl))
        _store(ws, c + 42, _link_force((0.0, 0.0, 0.0, 1.0, 0.0, 0.0), 0.0, z3, al, aa, om, vl, omr, wl))
        _store(ws, c + 48, _link_force((0.0, 0.0, 0.0, 0.0, 1.0, 0.0), 0.0, z3, al, aa, om, vl, omr, wl))
        _store(ws, c + 54, _link_force((0.0, 0.0, 0.0, 0.0, 0.0, 1.0), 0.0, z3, al, aa, om, vl, omr, wl))
    # τ_j = S_jᵀ Σ_{i≥j} X*_{j←i} f_i = Σ_{i≥j} (X_{i←j} S_j) · f_i: carry the joint axis
    # S_j outward (a motion vector) instead of every force column inward
    for j in range(n):
        bj = HEADER + j * STRIDE
        u = _get3(pp, bj + 2)
        if int(pp[bj + 1]) == REVOLUTE:
            sw, sv = u, z3
        else:
            sw, sv = z3, u
        for i in range(j, n):
            if i > j:
                sw, sv = _motion_in(ws, i * WL, sw, sv)
            c = R + 60 * i
            for k in range(10):
                Y[j, 10 * i + k] = _dot(sw, _get3(ws, c + 6 * k)) + _dot(sv, _get3(ws, c + 6 * k + 3))
    for i in range(n):
        b = HEADER + i * STRIDE
        Y[i, 10 * n + i] = qd[i]
        w = pp[b + 32]
        Y[i, 11 * n + i] = np.tanh(qd[i] / w) if w > 0.0 else np.sign(qd[i])
        Y[i, 12 * n + i] = qdd_r[i]


@njit(cache=True, _nrt=False)
def theta_into(pp, th):
    """θ (13 n, the order of :func:`regressor`'s columns) into ``th``: the kernels'
    :func:`theta`."""
    n = int(pp[0])
    for i in range(n):
        b = HEADER + i * STRIDE
        th[10 * i] = pp[b + 17]
        for k in range(9):
            th[10 * i + 1 + k] = pp[b + 34 + k]
        th[10 * n + i] = pp[b + 30]
        th[11 * n + i] = pp[b + 31]
        th[12 * n + i] = pp[b + 33]


@njit(cache=True, _nrt=False)
def two_velocity_pass(pp, q, qd, qd_r, qdd_r, ws):
    """The outward pass of the two-velocity Newton–Euler recursion into ``ws``: the link
    transforms, the velocities v (from q̇) and w (from q̇ᵣ) and the accelerations a (from
    q̈ᵣ and gravity), which :func:`regressor_times` and :func:`regressor_transpose_times`
    read (O(n))."""
    _forward_pass(pp, q, qd, qd_r, qdd_r, 1.0, True, ws)


@njit(cache=True, _nrt=False, inline="always")
def _dry(pp, i, qdi):
    """φ(q̇ᵢ) of the Coulomb column: tanh(q̇ᵢ / w) for a width w > 0, else sign(q̇ᵢ)."""
    w = pp[HEADER + i * STRIDE + 32]
    return np.tanh(qdi / w) if w > 0.0 else np.sign(qdi)


@njit(cache=True, _nrt=False)
def regressor_times(pp, th, qd, qdd_r, ws, out):
    """out = Y(q, q̇, q̇ᵣ, q̈ᵣ) θ for any parameter vector ``th`` (13 n), without forming Y.

    The inward pass of the two-velocity Newton–Euler recursion with link i's spatial
    inertia built from th[10 i: 10 i + 10] (f_i = I_i a_i + ½(v_i ×* I_i w_i + w_i ×* I_i v_i),
    τ_j = S_jᵀ Σ_{i≥j} X*_{j←i} f_i), plus th's friction and armature terms
    f_v q̇ + f_c φ(q̇) + a q̈ᵣ: M̂ q̈ᵣ + Ĉ q̇ᵣ + ĝ + F̂ of the estimated model.  Reads the
    pass :func:`two_velocity_pass` left in ``ws`` (same q̇, q̈ᵣ); O(n).
    """
    n = int(pp[0])
    for i in range(n):
        o = i * WL
        t = 10 * i
        I = (th[t + 4], th[t + 5], th[t + 6], th[t + 7], th[t + 8], th[t + 9])
        nn, ff = _link_force(I, th[t], (th[t + 1], th[t + 2], th[t + 3]), _get3(ws, o + _A + 3),
                             _get3(ws, o + _A), _get3(ws, o + _V), _get3(ws, o + _V + 3),
                             _get3(ws, o + _W), _get3(ws, o + _W + 3))
        _put3(ws, o + _F, nn)
        _put3(ws, o + _F + 3, ff)
    for i in range(n - 1, -1, -1):
        b = HEADER + i * STRIDE
        o = i * WL
        nn = _get3(ws, o + _F)
        ff = _get3(ws, o + _F + 3)
        u = _get3(pp, b + 2)
        t = _dot(u, nn) if int(pp[b + 1]) == REVOLUTE else _dot(u, ff)
        out[i] = t + th[10 * n + i] * qd[i] + th[11 * n + i] * _dry(pp, i, qd[i]) + th[12 * n + i] * qdd_r[i]
        par = int(pp[b])
        if par >= 0:
            np_, fp = _force_out(ws, o, nn, ff)
            op = par * WL + _F
            _put3(ws, op, _add(_get3(ws, op), np_))
            _put3(ws, op + 3, _add(_get3(ws, op + 3), fp))


@njit(cache=True, _nrt=False, inline="always")
def _inertia_gradient(ya, yl, xa, xl):
    """∂(y · I x)/∂θ_link for the 10 link parameters (m, h, Ī): the spatial inertia's
    bilinear form y · I x = m y_l·x_l + h·(x_l × y_a + y_l × x_a) + y_aᵀ Ī x_a."""
    hv = _add(_cross(xl, ya), _cross(yl, xa))
    return (_dot(yl, xl), hv[0], hv[1], hv[2],
            ya[0] * xa[0], ya[0] * xa[1] + ya[1] * xa[0], ya[0] * xa[2] + ya[2] * xa[0],
            ya[1] * xa[1], ya[1] * xa[2] + ya[2] * xa[1], ya[2] * xa[2])


@njit(cache=True, _nrt=False)
def regressor_transpose_times(pp, y, qd, qdd_r, ws, out):
    """out = Yᵀ(q, q̇, q̇ᵣ, q̈ᵣ) y (13 n) for a joint-space vector ``y``, without forming Y.

    yᵀ Y θ = Σ_i z_i · f_i(θ_i) with the motion vectors z_i = X_{i←i−1} z_{i−1} + S_i y_i
    (one outward recursion, like a velocity with q̇ replaced by y), and f_i is linear in
    θ_i, so link i's ten entries are ∂(z_i · f_i)/∂θ_i; with z · (v ×* F) = −(v × z) · F,
    z · f = z · I a − ½ (v × z) · I w − ½ (w × z) · I v, three bilinear forms of the
    spatial inertia (:func:`_inertia_gradient`).  The friction and armature entries are
    y_i q̇_i, y_i φ(q̇_i), y_i q̈ᵣ,i.  Reads the pass :func:`two_velocity_pass` left in
    ``ws``; O(n) (Niemeyer & Slotine 1991 compute the adaptation law recursively in the
    same spirit).  Serial chains only (parent of i is i − 1).
    """
    n = int(pp[0])
    za = (0.0, 0.0, 0.0)
    zl = (0.0, 0.0, 0.0)
    for i in range(n):
        b = HEADER + i * STRIDE
        o = i * WL
        if i > 0:
            za, zl = _motion_in(ws, o, za, zl)
        su = _scale(y[i], _get3(pp, b + 2))
        if int(pp[b + 1]) == REVOLUTE:
            za = _add(za, su)
        else:
            zl = _add(zl, su)
        om = _get3(ws, o + _V)
        vl = _get3(ws, o + _V + 3)
        omr = _get3(ws, o + _W)
        wl = _get3(ws, o + _W + 3)
        aa = _get3(ws, o + _A)
        al = _get3(ws, o + _A + 3)
        # v × z and w × z (motion cross products (ω × z_a, ω × z_l + v × z_a))
        pa = _cross(om, za)
        pl = _add(_cross(om, zl), _cross(vl, za))
        qa = _cross(omr, za)
        ql = _add(_cross(omr, zl), _cross(wl, za))
        g1 = _inertia_gradient(za, zl, aa, al)
        g2 = _inertia_gradient(pa, pl, omr, wl)
        g3 = _inertia_gradient(qa, ql, om, vl)
        t = 10 * i
        for k in range(10):
            out[t + k] = g1[k] - 0.5 * (g2[k] + g3[k])
        out[10 * n + i] = y[i] * qd[i]
        out[11 * n + i] = y[i] * _dry(pp, i, qd[i])
        out[12 * n + i] = y[i] * qdd_r[i]


@njit(cache=True, _nrt=False, inline="always")
def _inertia_times(I, m, h, xa, xl):
    """I x for the spatial inertia (m, h, Ī) and a motion vector x = (xa, xl)."""
    return _add(_sym(I, xa), _cross(h, xl)), _sub(_scale(m, xl), _cross(h, xa))


@njit(cache=True, _nrt=False)
def _unit_columns(ws, c, xa, xl):
    """I_k x for the 10 unit parameters k of a link into ws[c + 6 k: c + 6 k + 6]."""
    z3 = (0.0, 0.0, 0.0)
    z6 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    _store(ws, c, _inertia_times(z6, 1.0, z3, xa, xl))
    _store(ws, c + 6, _inertia_times(z6, 0.0, (1.0, 0.0, 0.0), xa, xl))
    _store(ws, c + 12, _inertia_times(z6, 0.0, (0.0, 1.0, 0.0), xa, xl))
    _store(ws, c + 18, _inertia_times(z6, 0.0, (0.0, 0.0, 1.0), xa, xl))
    _store(ws, c + 24, _inertia_times((1.0, 0.0, 0.0, 0.0, 0.0, 0.0), 0.0, z3, xa, xl))
    _store(ws, c + 30, _inertia_times((0.0, 1.0, 0.0, 0.0, 0.0, 0.0), 0.0, z3, xa, xl))
    _store(ws, c + 36, _inertia_times((0.0, 0.0, 1.0, 0.0, 0.0, 0.0), 0.0, z3, xa, xl))
    _store(ws, c + 42, _inertia_times((0.0, 0.0, 0.0, 1.0, 0.0, 0.0), 0.0, z3, xa, xl))
    _store(ws, c + 48, _inertia_times((0.0, 0.0, 0.0, 0.0, 1.0, 0.0), 0.0, z3, xa, xl))
    _store(ws, c + 54, _inertia_times((0.0, 0.0, 0.0, 0.0, 0.0, 1.0), 0.0, z3, xa, xl))


@njit(cache=True, _nrt=False)
def filter_regressors(pp, q, qd, ws, G, R):
    """The two parts of the regressor that dynamic filtering (the composite law) needs
    without q̈, both (n, 13 n) over the same θ as :func:`regressor`:

    ``G θ = M(q) q̇`` (generalised momentum, armature included) and
    ``R θ = −Cᵀ(q, q̇) q̇ + g(q) + F(q̇)``, so that ``d/dt(G θ) + R θ = τ``
    (M q̈ = d/dt(M q̇) − Ṁ q̇ and Ṁ = C + Cᵀ).

    Recursively: with H_j = Σ_{i≥j} X*_{j←i} I_i v_i the momentum of the links from j out,
    (M q̇)_j = S_jᵀ H_j and (−Cᵀ q̇)_j = S_jᵀ (v_j ×* H_j) = −(v_j × S_j) · H_j; the gravity
    part is S_jᵀ Σ_{i≥j} X*_{j←i} I_i a_g,i with a_g the base's (0, −g) carried outward.
    As in :func:`regressor`, the motion vectors S_j and −(v_j × S_j) are carried outward.
    """
    n = int(pp[0])
    # velocities and transforms (no acceleration needed: gscale 0, q̈ = 0 from the zero tail)
    _zero_tail(pp, ws)
    _forward_pass(pp, q, qd, qd, ws[(WL + 120) * n + n * n + n:], 0.0, False, ws)
    nt = 13 * n
    for i in range(n):
        for k in range(nt):
            G[i, k] = 0.0
            R[i, k] = 0.0
    C0 = WL * n  # momentum columns at C0 + 120 i + 6 k, gravity columns at + 60
    g = _get3(pp, 3)
    z3 = (0.0, 0.0, 0.0)
    ga, gl = z3, z3
    for i in range(n):
        o = i * WL
        if i == 0:
            ga, gl = _motion_in(ws, o, z3, _scale(-1.0, g))
        else:
            ga, gl = _motion_in(ws, o, ga, gl)
        c = C0 + 120 * i
        _unit_columns(ws, c, _get3(ws, o + _V), _get3(ws, o + _V + 3))
        _unit_columns(ws, c + 60, ga, gl)
    for j in range(n):
        bj = HEADER + j * STRIDE
        u = _get3(pp, bj + 2)
        om = _get3(ws, j * WL + _V)
        vl = _get3(ws, j * WL + _V + 3)
        if int(pp[bj + 1]) == REVOLUTE:
            sa, sl = u, z3
            ma, ml = _scale(-1.0, _cross(om, u)), _scale(-1.0, _cross(vl, u))
        else:
            sa, sl = z3, u
            ma, ml = z3, _scale(-1.0, _cross(om, u))
        for i in range(j, n):
            if i > j:
                sa, sl = _motion_in(ws, i * WL, sa, sl)
                ma, ml = _motion_in(ws, i * WL, ma, ml)
            c = C0 + 120 * i
            for k in range(10):
                na = _get3(ws, c + 6 * k)
                nl = _get3(ws, c + 6 * k + 3)
                G[j, 10 * i + k] = _dot(sa, na) + _dot(sl, nl)
                R[j, 10 * i + k] = (_dot(ma, na) + _dot(ml, nl)
                                    + _dot(sa, _get3(ws, c + 60 + 6 * k)) + _dot(sl, _get3(ws, c + 63 + 6 * k)))
    for i in range(n):
        b = HEADER + i * STRIDE
        R[i, 10 * n + i] = qd[i]
        w = pp[b + 32]
        R[i, 11 * n + i] = np.tanh(qd[i] / w) if w > 0.0 else np.sign(qd[i])
        G[i, 12 * n + i] = qd[i]


@njit(cache=True, _nrt=False)
def link_frames(pp, q, ws):
    """World pose of every link frame into ws: rotation at i*WL + 46 (row-major, link →
    base), origin at i*WL + 55."""
    n = int(pp[0])
    for i in range(n):
        _joint_transform(pp, i, q[i], ws)
        o = i * WL
        par = int(pp[HEADER + i * STRIDE])
        # R_link = R_parent Eᵀ ; p = p_parent + R_parent r
        for r in range(3):
            for c in range(3):
                s = 0.0
                for k in range(3):
                    pr = (1.0 if r == k else 0.0) if par < 0 else ws[par * WL + _RW + 3 * r + k]
                    s += pr * ws[o + _E + 3 * c + k]
                ws[o + _RW + 3 * r + c] = s
        rr = _get3(ws, o + _R)
        if par < 0:
            _put3(ws, o + _PW, rr)
        else:
            op = par * WL
            _put3(ws, o + _PW, _add(_get3(ws, op + _PW), _mat(ws, op + _RW, rr)))


@njit(cache=True, _nrt=False)
def forward_kinematics(pp, q, ws, out):
    """Joint-frame origins in base coordinates, out (n + 1, 3): rows 0 … n−1 the joints,
    row n the tip point (``pp[6:9]`` in the last link's frame)."""
    n = int(pp[0])
    link_frames(pp, q, ws)
    for i in range(n):
        for k in range(3):
            out[i, k] = ws[i * WL + _PW + k]
    o = (n - 1) * WL
    tip = _add(_get3(ws, o + _PW), _mat(ws, o + _RW, _get3(pp, 6)))
    for k in range(3):
        out[n, k] = tip[k]
