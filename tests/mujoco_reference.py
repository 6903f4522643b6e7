"""MuJoCo's own statics and mass matrix of an exported model, for the tests to compare with.

Nothing here calls flexchain: the equilibrium is MuJoCo's force balance (its springs in
``qfrc_passive``, gravity in ``qfrc_bias``, a tip force through ``mj_applyFT``) root-solved by
SciPy, and the mass matrix is MuJoCo's ``mj_fullM``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.optimize


def full_mass(mujoco: Any, m: Any, d: Any) -> np.ndarray:
    """MuJoCo's joint-space mass matrix at ``d``'s state (kg·m², kg), any MuJoCo version."""
    out = np.zeros((m.nv, m.nv))
    try:
        mujoco.mj_fullM(m, d, out)          # MuJoCo >= 3.3.x / 4
    except TypeError:
        mujoco.mj_fullM(m, out, d.qM)       # older MuJoCo
    return out


def equilibrium(mujoco: Any, m: Any, site: int, force: Any = None, free: Any = None,
                tol: float = 1e-14) -> tuple[Any, float, np.ndarray]:
    """MuJoCo's static equilibrium of ``m`` (hinge chains: nq = nv), the coordinates ``free``
    (a mask; all when None) root-solved from zero with the others held at zero, under a force
    ``force`` (N, world frame) at the site ``site``: (SciPy's root result, the largest
    residual force there, N·m, the site's position there, m)."""
    d = mujoco.MjData(m)
    free = np.ones(m.nv, dtype=bool) if free is None else np.asarray(free, dtype=bool)
    f = None if force is None else np.asarray(force, dtype=float)

    def residual(qf: np.ndarray) -> np.ndarray:
        d.qpos[:], d.qvel[:] = 0.0, 0.0
        d.qpos[free] = qf
        mujoco.mj_forward(m, d)
        out = d.qfrc_passive - d.qfrc_bias
        if f is not None:
            applied = np.zeros(m.nv)
            mujoco.mj_applyFT(m, d, f, np.zeros(3), d.site_xpos[site].copy(),
                              int(m.site_bodyid[site]), applied)
            out = out + applied
        return out[free]

    sol = scipy.optimize.root(residual, np.zeros(int(free.sum())), method="hybr", tol=tol)
    worst = float(np.abs(residual(sol.x)).max())
    return sol, worst, d.site_xpos[site].copy()


def held_state(mujoco: Any, m: Any, joint_names: Any, q: Any, pds: Any = ()) -> Any:
    """MuJoCo data of ``m`` with each named joint at its angle in ``q`` (rad, in
    ``joint_names``' order) and each PD actuator's control at its target (rad)."""
    d = mujoco.MjData(m)
    for name, angle in zip(joint_names, q, strict=True):
        d.qpos[m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)]] = angle
    for pd in pds:
        d.ctrl[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, pd.joint)] = pd.target
    return d
