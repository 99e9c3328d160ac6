"""Fused chain kernels of the model-based and adaptive laws: one outward and one inward
loop per law evaluation, the per-link quantities kept in registers.

The chain's own kernels (:mod:`..chain`) are built for reuse: :func:`..chain.two_velocity_pass`
stores every link's transform, velocities and acceleration in the work array, then
:func:`..chain.regressor_times` (Y θ̂) and :func:`..chain.regressor_transpose_times`
(Yᵀ r) read them back, one loop each, and the true f_rigid = Y θ needs a fourth loop
(and θ copied out of the model).  A law evaluation needs all of them at the same
(q, q̇, q̇ᵣ, q̈ᵣ), so here they run fused, with the same arithmetic in the same order
(the generic kernel's results are those of the separate kernels, bit for bit):

* outward, link i = 0 … n − 1: the link transform, the velocities v (from q̇), w (from
  q̇ᵣ), the acceleration a (from q̈ᵣ and gravity), the motion vector z of Yᵀ y
  (z_i = X z_{i−1} + S_i y_i), link i's 10 + 3 entries of θ̂̇ = −Γ Yᵀ y − Γ ℓ θ̂, and the
  link force f_i = I_i a_i + ½(v_i ×* I_i w_i + w_i ×* I_i v_i) with θ̂ (and with the
  model's θ if ``record``);
* inward, i = n − 1 … 0: τ_i = S_iᵀ Σ_{j≥i} X*_{i←j} f_j, plus the friction and
  armature terms: (Y θ̂)_i (and (Y θ)_i).

The Coulomb column φ(q̇_i) (a tanh) is evaluated once per joint for both.  On a chain
whose joints are all revolute about z (:func:`..chain.all_revolute_z`, every bundled
model) :func:`slotine_li_z` does the same with S = (e_z, 0) written out, the link
rotations from :func:`..chain.sincos` (or the plant's, :func:`..chain.dynamics_form` at the
same q) and the inward forces in registers (the same mathematics; the results differ from
the generic kernel's by rounding).  Every kernel
uses the chain's work-array layout (:data:`..chain.WL` entries per link) for the link
transforms and forces; serial chains only (parent of i is i − 1, as the regressor
kernels assume).  None allocates (``_nrt=False``).
"""

from __future__ import annotations

from numba import njit

from .. import chain
from ..chain import (HEADER, REVOLUTE, STRIDE, WL, _add, _cross, _dot, _dry, _e_get, _e_times, _e_z,
                     _force_out, _force_to_parent, _friction_one, _get3, _inertia_gradient, _joint_transform,
                     _link_force, _link_force1, _motion_in, _put3, _scale)

# per link, in the chain's layout: the transform at _E, _R (written by _joint_transform),
# the force with θ̂ at _F, the force with the true θ at _IC, φ(q̇ᵢ) at _RW
_F = chain._F
_FT = chain._IC
_PHI = chain._RW


@njit(cache=True, _nrt=False, inline="always")
def slotine_li(pp, th, q, qd, qd_r, qdd_r, y, Gamma, ell, hat, record, ws, yth, dth, ytrue):
    """The Slotine–Li regressor Y = Y(q, q̇, q̇ᵣ, q̈ᵣ) of :func:`..chain.regressor` applied
    three ways in one outward and one inward pass, without forming Y:

    * if ``hat``: yth = Y θ̂ (θ̂ = ``th``, 13 n) and dth = −Γ Yᵀ y − Γ ℓ θ̂ (13 n);
    * if ``record``: ytrue = Y θ with the model's own θ (:func:`..chain.theta`).

    On a z-axis chain (:func:`..chain.all_revolute_z`) :func:`slotine_li_z`, else
    :func:`_slotine_li_generic` (the values of :func:`..chain.two_velocity_pass` followed by
    :func:`..chain.regressor_times` and :func:`..chain.regressor_transpose_times`, bit for
    bit); tests/test_laws_chain.py checks both against the explicit regressor.
    """
    if chain.all_revolute_z(pp):
        slotine_li_z(pp, th, q, qd, qd_r, qdd_r, y, Gamma, ell, hat, record, ws, ws, False, yth, dth, ytrue)
    else:
        _slotine_li_generic(pp, th, q, qd, qd_r, qdd_r, y, Gamma, ell, hat, record, ws, yth, dth, ytrue)


@njit(cache=True, _nrt=False)
def slotine_li_z(pp, th, q, qd, qd_r, qdd_r, y, Gamma, ell, hat, record, ws, es, given, yth, dth, ytrue):
    """:func:`slotine_li` on a z-axis chain (:func:`..chain.all_revolute_z`), S = (e_z, 0):
    S q̇ adds to ω_z, v × S q̇ᵣ is (ω_y q̇ᵣ, −ω_x q̇ᵣ, 0) on each half, Sᵀ f is n_z; the link
    rotations E = Rot_z(−q) R0ᵀ (with :func:`..chain.sincos`) and the velocities,
    accelerations, the Yᵀ y motion vector and the inward forces carried in registers.

    ``given``: the rotations are in ``es`` already (``es`` the plant's work array after
    :func:`..chain.dynamics_form` at the same q: the same E, so the same result bit for
    bit), else they are computed into ``ws`` (pass ``es = ws``).  The link forces go to
    ``ws``.
    """
    n = int(pp[0])
    z = (0.0, 0.0, 0.0)
    om, vl, omr, wl, aa, al, za, zl = z, z, z, z, z, z, z, z
    gl = Gamma * ell
    for i in range(n):
        b = HEADER + i * STRIDE
        o = i * WL
        E = _e_get(es, i) if given else _e_z(pp, i, q[i], ws)
        if i == 0:
            al = _e_times(E, _scale(-1.0, _get3(pp, 3)))
        else:
            r = _get3(pp, b + 14)
            vl = _e_times(E, _add(vl, _cross(om, r)))
            om = _e_times(E, om)
            wl = _e_times(E, _add(wl, _cross(omr, r)))
            omr = _e_times(E, omr)
            al = _e_times(E, _add(al, _cross(aa, r)))
            aa = _e_times(E, aa)
            zl = _e_times(E, _add(zl, _cross(za, r)))
            za = _e_times(E, za)
        w = qd[i]
        wr = qd_r[i]
        # a += e_z q̈ᵣ + ½(v × e_z q̇ᵣ + w × e_z q̇), with ω, ωᵣ before their e_z parts
        aa = (aa[0] + 0.5 * (om[1] * wr + omr[1] * w), aa[1] - 0.5 * (om[0] * wr + omr[0] * w), aa[2] + qdd_r[i])
        al = (al[0] + 0.5 * (vl[1] * wr + wl[1] * w), al[1] - 0.5 * (vl[0] * wr + wl[0] * w), al[2])
        om = (om[0], om[1], om[2] + w)
        omr = (omr[0], omr[1], omr[2] + wr)
        za = (za[0], za[1], za[2] + y[i])
        phi = _dry(pp, i, w)
        ws[o + _PHI] = phi
        if hat:
            t = 10 * i
            # Yᵀ y: z · f = z · I a − ½ (v × z) · I w − ½ (w × z) · I v
            pa = _cross(om, za)
            pl = _add(_cross(om, zl), _cross(vl, za))
            qa = _cross(omr, za)
            ql = _add(_cross(omr, zl), _cross(wl, za))
            g1 = _inertia_gradient(za, zl, aa, al)
            g2 = _inertia_gradient(pa, pl, omr, wl)
            g3 = _inertia_gradient(qa, ql, om, vl)
            for k in range(10):
                dth[t + k] = -Gamma * (g1[k] - 0.5 * (g2[k] + g3[k])) - gl * th[t + k]
            dth[10 * n + i] = -Gamma * (y[i] * w) - gl * th[10 * n + i]
            dth[11 * n + i] = -Gamma * (y[i] * phi) - gl * th[11 * n + i]
            dth[12 * n + i] = -Gamma * (y[i] * qdd_r[i]) - gl * th[12 * n + i]
            I = (th[t + 4], th[t + 5], th[t + 6], th[t + 7], th[t + 8], th[t + 9])
            nn, ff = _link_force(I, th[t], (th[t + 1], th[t + 2], th[t + 3]), al, aa, om, vl, omr, wl)
            _put3(ws, o + _F, nn)
            _put3(ws, o + _F + 3, ff)
        if record:
            I = (pp[b + 37], pp[b + 38], pp[b + 39], pp[b + 40], pp[b + 41], pp[b + 42])
            nn, ff = _link_force(I, pp[b + 17], _get3(pp, b + 34), al, aa, om, vl, omr, wl)
            _put3(ws, o + _FT, nn)
            _put3(ws, o + _FT + 3, ff)
    cn, cf, tn, tf = z, z, z, z  # the child's forces (θ̂, θ) in this link's coordinates
    for i in range(n - 1, -1, -1):
        b = HEADER + i * STRIDE
        o = i * WL
        phi = ws[o + _PHI]
        E = _e_get(es, i)
        r = _get3(pp, b + 14)
        if hat:
            nn = _add(_get3(ws, o + _F), cn)
            ff = _add(_get3(ws, o + _F + 3), cf)
            yth[i] = nn[2] + th[10 * n + i] * qd[i] + th[11 * n + i] * phi + th[12 * n + i] * qdd_r[i]
            if i > 0:
                cn, cf = _force_to_parent(E, r, nn, ff)
        if record:
            nn = _add(_get3(ws, o + _FT), tn)
            ff = _add(_get3(ws, o + _FT + 3), tf)
            ytrue[i] = nn[2] + pp[b + 30] * qd[i] + pp[b + 31] * phi + pp[b + 33] * qdd_r[i]
            if i > 0:
                tn, tf = _force_to_parent(E, r, nn, ff)


@njit(cache=True, _nrt=False)
def _slotine_li_generic(pp, th, q, qd, qd_r, qdd_r, y, Gamma, ell, hat, record, ws, yth, dth, ytrue):
    """:func:`slotine_li` for any joint types and axes (serial)."""
    n = int(pp[0])
    g = _get3(pp, 3)
    z = (0.0, 0.0, 0.0)
    om, vl, omr, wl, aa, al, za, zl = z, z, z, z, z, z, z, z
    gl = Gamma * ell
    for i in range(n):
        b = HEADER + i * STRIDE
        o = i * WL
        _joint_transform(pp, i, q[i], ws)
        if i == 0:
            aa, al = _motion_in(ws, o, z, _scale(-1.0, g))
        else:
            om, vl = _motion_in(ws, o, om, vl)
            omr, wl = _motion_in(ws, o, omr, wl)
            aa, al = _motion_in(ws, o, aa, al)
            za, zl = _motion_in(ws, o, za, zl)
        u = _get3(pp, b + 2)
        su = _scale(qd[i], u)
        sr = _scale(qd_r[i], u)
        sy = _scale(y[i], u)
        if int(pp[b + 1]) == REVOLUTE:
            aa = _add(aa, _add(_scale(qdd_r[i], u), _scale(0.5, _add(_cross(om, sr), _cross(omr, su)))))
            al = _add(al, _scale(0.5, _add(_cross(vl, sr), _cross(wl, su))))
            om = _add(om, su)
            omr = _add(omr, sr)
            za = _add(za, sy)
        else:
            al = _add(al, _add(_scale(qdd_r[i], u), _scale(0.5, _add(_cross(om, sr), _cross(omr, su)))))
            vl = _add(vl, su)
            wl = _add(wl, sr)
            zl = _add(zl, sy)
        phi = _dry(pp, i, qd[i])
        ws[o + _PHI] = phi
        if hat:
            t = 10 * i
            # Yᵀ y: z · f = z · I a − ½ (v × z) · I w − ½ (w × z) · I v
            pa = _cross(om, za)
            pl = _add(_cross(om, zl), _cross(vl, za))
            qa = _cross(omr, za)
            ql = _add(_cross(omr, zl), _cross(wl, za))
            g1 = _inertia_gradient(za, zl, aa, al)
            g2 = _inertia_gradient(pa, pl, omr, wl)
            g3 = _inertia_gradient(qa, ql, om, vl)
            for k in range(10):
                dth[t + k] = -Gamma * (g1[k] - 0.5 * (g2[k] + g3[k])) - gl * th[t + k]
            dth[10 * n + i] = -Gamma * (y[i] * qd[i]) - gl * th[10 * n + i]
            dth[11 * n + i] = -Gamma * (y[i] * phi) - gl * th[11 * n + i]
            dth[12 * n + i] = -Gamma * (y[i] * qdd_r[i]) - gl * th[12 * n + i]
            I = (th[t + 4], th[t + 5], th[t + 6], th[t + 7], th[t + 8], th[t + 9])
            nn, ff = _link_force(I, th[t], (th[t + 1], th[t + 2], th[t + 3]), al, aa, om, vl, omr, wl)
            _put3(ws, o + _F, nn)
            _put3(ws, o + _F + 3, ff)
        if record:
            I = (pp[b + 37], pp[b + 38], pp[b + 39], pp[b + 40], pp[b + 41], pp[b + 42])
            nn, ff = _link_force(I, pp[b + 17], _get3(pp, b + 34), al, aa, om, vl, omr, wl)
            _put3(ws, o + _FT, nn)
            _put3(ws, o + _FT + 3, ff)
    for i in range(n - 1, -1, -1):
        b = HEADER + i * STRIDE
        o = i * WL
        u = _get3(pp, b + 2)
        rev = int(pp[b + 1]) == REVOLUTE
        phi = ws[o + _PHI]
        if hat:
            nn = _get3(ws, o + _F)
            ff = _get3(ws, o + _F + 3)
            t = _dot(u, nn) if rev else _dot(u, ff)
            yth[i] = t + th[10 * n + i] * qd[i] + th[11 * n + i] * phi + th[12 * n + i] * qdd_r[i]
            if i > 0:
                np_, fp = _force_out(ws, o, nn, ff)
                op = (i - 1) * WL + _F
                _put3(ws, op, _add(_get3(ws, op), np_))
                _put3(ws, op + 3, _add(_get3(ws, op + 3), fp))
        if record:
            nn = _get3(ws, o + _FT)
            ff = _get3(ws, o + _FT + 3)
            t = _dot(u, nn) if rev else _dot(u, ff)
            ytrue[i] = t + pp[b + 30] * qd[i] + pp[b + 31] * phi + pp[b + 33] * qdd_r[i]
            if i > 0:
                np_, fp = _force_out(ws, o, nn, ff)
                op = (i - 1) * WL + _FT
                _put3(ws, op, _add(_get3(ws, op), np_))
                _put3(ws, op + 3, _add(_get3(ws, op + 3), fp))


@njit(cache=True, _nrt=False)
def rnea(pp, q, qd, qdd, ws, out):
    """Inverse dynamics τ = M(q) q̈ + C(q, q̇) q̇ + g(q) + F(q̇) + armature·q̈ (RNEA) in one
    outward pass that computes each link's force as soon as its acceleration is known,
    and one inward pass: :func:`..chain.rnea` with the same arithmetic, bit for bit,
    without storing and re-reading the velocities and accelerations."""
    n = int(pp[0])
    g = _get3(pp, 3)
    z = (0.0, 0.0, 0.0)
    om, vl, aa, al = z, z, z, z
    for i in range(n):
        b = HEADER + i * STRIDE
        o = i * WL
        _joint_transform(pp, i, q[i], ws)
        if i == 0:
            aa, al = _motion_in(ws, o, z, _scale(-1.0, g))
        else:
            om, vl = _motion_in(ws, o, om, vl)
            aa, al = _motion_in(ws, o, aa, al)
        u = _get3(pp, b + 2)
        su = _scale(qd[i], u)
        if int(pp[b + 1]) == REVOLUTE:
            aa = _add(aa, _add(_scale(qdd[i], u), _cross(om, su)))
            al = _add(al, _cross(vl, su))
            om = _add(om, su)
        else:
            al = _add(al, _add(_scale(qdd[i], u), _cross(om, su)))
            vl = _add(vl, su)
        I = (pp[b + 37], pp[b + 38], pp[b + 39], pp[b + 40], pp[b + 41], pp[b + 42])
        nn, ff = _link_force1(I, pp[b + 17], _get3(pp, b + 34), al, aa, om, vl)
        _put3(ws, o + _F, nn)
        _put3(ws, o + _F + 3, ff)
    for i in range(n - 1, -1, -1):
        b = HEADER + i * STRIDE
        o = i * WL
        nn = _get3(ws, o + _F)
        ff = _get3(ws, o + _F + 3)
        u = _get3(pp, b + 2)
        t = _dot(u, nn) if int(pp[b + 1]) == REVOLUTE else _dot(u, ff)
        out[i] = t + (_friction_one(pp, i, qd[i]) + pp[b + 33] * qdd[i])
        if i > 0:
            np_, fp = _force_out(ws, o, nn, ff)
            op = (i - 1) * WL + _F
            _put3(ws, op, _add(_get3(ws, op), np_))
            _put3(ws, op + 3, _add(_get3(ws, op + 3), fp))
