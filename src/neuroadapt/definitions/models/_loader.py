"""Reading a serial chain from a URDF or MJCF file.

The parser is MuJoCo's (``mujoco.MjSpec.from_file`` and its compiler): one well-kept
parser for both formats, which resolves URDF ``<origin>``/``rpy`` and MJCF frames
(``pos``/``quat``/``euler``/``axisangle``, defaults, includes) alike, merges bodies fixed to
their parent (``fusestatic``; URDF fixed joints) and checks the physical consistency of
every inertia.  It is imported here only: the kernels never need it.

What is read: the kinematic tree (must be one serial chain of hinge or slide joints, one
joint per body), each body's mass, centre of mass and inertia (MuJoCo stores the principal
moments ``body_inertia`` in a frame ``body_iquat`` at ``body_ipos``; the full tensor is
rebuilt as Q diag(I) Qᵀ), joint damping (→ viscous friction), frictionloss (→ Coulomb
friction, unsmoothed), armature, joint ranges, actuator force ranges (→ effort limits),
the gravity option, and a site of the last body (its first, as the drawing's tip; otherwise
the last link's centre of mass).  Inertia is never computed from geometry
(``inertiafromgeom`` off): a moving link without an explicit inertial is refused.
Not read: contacts, tendons, equality constraints, actuator dynamics, joint springs.
"""

from __future__ import annotations

import os
import re
from importlib import resources
from pathlib import Path

import numpy as np

from ...errors import ScenarioError
from ._chain import Chain

_SUFFIXES = (".xml", ".urdf")


def _data_dir():
    return resources.files("neuroadapt.definitions.models") / "data"


def available() -> list[str]:
    """Names of the bundled models (``neuroadapt.definitions.models.load(name)`` reads them)."""
    return sorted(p.name.rsplit(".", 1)[0] for p in _data_dir().iterdir()
                  if p.name.endswith(_SUFFIXES))


def _resolve(path_or_name) -> Path:
    s = str(path_or_name)
    for suf in _SUFFIXES:
        p = _data_dir() / f"{s}{suf}"
        if p.is_file():
            return Path(str(p))
    p = Path(os.path.expanduser(s))  # Path.expanduser raises on an unknown ~user
    if p.is_file():
        return p
    raise ScenarioError(f"model '{s}': neither a bundled model ({', '.join(available())}) nor a file")


def _mat(quat) -> np.ndarray:
    import mujoco
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.asarray(quat, dtype=float))
    return R.reshape(3, 3)


def load(path_or_name) -> Chain:
    """Read a serial chain from a bundled name (see :func:`available`) or a URDF/MJCF file.

    Raises
    ------
    ScenarioError
        The file is missing, not XML, not a model, or not a serial chain of revolute and
        prismatic joints with a positive mass and a physical inertia on every moving link;
        the message names the file and the link or joint.
    """
    import mujoco

    path = _resolve(path_or_name)
    where = f"model file '{path.name}'"
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except Exception as err:  # MuJoCo raises ValueError with the parser's message
        raise ScenarioError(f"{where}: cannot be read as URDF or MJCF: {str(err).strip()}") from None
    spec.compiler.fusestatic = True
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    for body in spec.bodies:
        joints = list(body.joints)
        if not joints or body.name == "world":
            continue
        jn = joints[0].name
        if not body.explicitinertial:
            raise ScenarioError(f"{where}: link '{body.name}' (joint '{jn}') has no inertial "
                                "(mass, centre of mass and inertia are required on every moving link)")
        if not np.isfinite(body.mass) or body.mass <= 0.0:
            raise ScenarioError(f"{where}: link '{body.name}' (joint '{jn}') has mass {body.mass:g}; "
                                "it must be positive")
    try:
        m = spec.compile()
    except Exception as err:  # e.g. "Error: inertia must satisfy A + B >= C; …\nElement name 'l2', id 3"
        text = str(err)
        found = re.search(r"Error: ([^;\n]*).*?Element name '([^']*)'", text, re.S)
        msg = (f"link '{found.group(2)}': {found.group(1).strip()} (MuJoCo's check of the inertial)"
               if found else " ".join(text.split()))
        raise ScenarioError(f"{where}: {msg}") from None
    return _chain_from(m, path, where)


def _chain_from(m, path: Path, where: str) -> Chain:
    import mujoco

    nb = m.nbody
    bname = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}" for b in range(nb)]
    jname = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}" for j in range(m.njnt)]
    if nb < 2:
        raise ScenarioError(f"{where}: no moving link (the file defines no joints)")
    children = {b: [c for c in range(1, nb) if m.body_parentid[c] == b] for b in range(nb)}
    typename = {int(mujoco.mjtJoint.mjJNT_FREE): "free (floating base)", int(mujoco.mjtJoint.mjJNT_BALL): "ball"}
    for b in range(1, nb):
        nj = int(m.body_jntnum[b])
        if nj == 0:
            raise ScenarioError(f"{where}: link '{bname[b]}' has no joint and is not fixed to its parent")
        adr = int(m.body_jntadr[b])
        for j in range(adr, adr + nj):
            t = int(m.jnt_type[j])
            if t not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
                raise ScenarioError(f"{where}: joint '{jname[j]}' of link '{bname[b]}' is a {typename.get(t, t)} "
                                    "joint; only revolute (hinge) and prismatic (slide) joints are supported, "
                                    "on a fixed base")
        if nj > 1:
            names = ", ".join(f"'{jname[j]}'" for j in range(adr, adr + nj))
            raise ScenarioError(f"{where}: link '{bname[b]}' moves by {nj} joints ({names}); one joint per "
                                "link is supported (a URDF planar or floating joint is several)")
    for b in range(nb):
        if len(children[b]) > 1:
            names = ", ".join(f"'{bname[c]}'" for c in children[b])
            raise ScenarioError(f"{where}: link '{bname[b]}' has {len(children[b])} moving children ({names}); "
                                "only serial chains are supported, not branching trees")
    n = nb - 1
    ref = m.qpos0
    for b in range(1, nb):
        j = int(m.body_jntadr[b])
        if ref[m.jnt_qposadr[j]] != 0.0:
            raise ScenarioError(f"{where}: joint '{jname[j]}' has a reference position "
                                f"{ref[m.jnt_qposadr[j]]:g}; only ref = 0 is supported")

    jt = np.zeros(n, dtype=int)
    axis = np.zeros((n, 3))
    rot = np.zeros((n, 3, 3))
    trans = np.zeros((n, 3))
    mass = np.zeros(n)
    com = np.zeros((n, 3))
    inertia = np.zeros((n, 3, 3))
    visc, coul, arm = np.zeros(n), np.zeros(n), np.zeros(n)
    eff = np.full(n, np.inf)
    lim = np.tile([-np.inf, np.inf], (n, 1))
    names = []
    jp_parent = np.zeros(3)
    for i, b in enumerate(range(1, nb)):
        j = int(m.body_jntadr[b])
        dof = int(m.jnt_dofadr[j])
        names.append(jname[j])
        jt[i] = 0 if int(m.jnt_type[j]) == int(mujoco.mjtJoint.mjJNT_HINGE) else 1
        a = np.array(m.jnt_axis[j], dtype=float)
        axis[i] = a / np.linalg.norm(a)
        jp = np.array(m.jnt_pos[j], dtype=float)  # joint anchor in the body frame
        Rb = _mat(m.body_quat[b])
        rot[i] = Rb
        trans[i] = m.body_pos[b] + Rb @ jp - jp_parent
        jp_parent = jp
        mass[i] = m.body_mass[b]
        com[i] = m.body_ipos[b] - jp
        Q = _mat(m.body_iquat[b])
        I = Q @ np.diag(m.body_inertia[b]) @ Q.T
        inertia[i] = 0.5 * (I + I.T)
        visc[i] = m.dof_damping[dof]
        coul[i] = m.dof_frictionloss[dof]
        arm[i] = m.dof_armature[dof]
        if m.jnt_limited[j]:
            lim[i] = m.jnt_range[j]
        if m.jnt_actfrclimited[j]:
            eff[i] = np.max(np.abs(m.jnt_actfrcrange[j]))
    last = nb - 1
    sites = [s for s in range(m.nsite) if m.site_bodyid[s] == last]
    tip = (m.site_pos[sites[0]] - jp_parent) if sites else com[-1].copy()
    return Chain(joint_names=tuple(names), joint_type=jt, axis=axis, rotation=rot, translation=trans,
                 mass=mass, com=com, inertia=inertia, viscous=visc, coulomb=coul, width=np.zeros(n),
                 armature=arm, gravity_acceleration=np.array(m.opt.gravity, dtype=float), tip=np.asarray(tip),
                 effort_limits=eff if np.isfinite(eff).any() else None,
                 position_limits=lim if np.isfinite(lim).any() else None,
                 name=path.name.rsplit(".", 1)[0], source=str(path))
