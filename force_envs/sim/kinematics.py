"""Placing the robot: inverse kinematics of a site by damped least squares (used at reset, not in the step loop)."""

from __future__ import annotations

import mujoco
import numpy as np

from force_envs.sim.rotations import rotation_between


def solve_site_ik(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    site: str,
    pos: np.ndarray,
    quat: np.ndarray,
    dofs: np.ndarray,
    max_iters: int = 200,
    tol: float = 1e-5,
    damping: float = 1e-3,
) -> float:
    """Move ``data.qpos`` of hinge ``dofs`` so that ``site`` reaches ``pos`` (m) and ``quat``; return the residual.

    Joint limits are respected by clipping after each step. ``data`` is left after ``mj_forward``. The residual is
    ``|position error| + 0.1 m/rad * |orientation error|``.
    """
    sid = model.site(site).id
    jacp = np.zeros((3, model.nv))
    jacr = np.zeros((3, model.nv))
    qadr = model.jnt_qposadr[model.dof_jntid[dofs]]
    lo = model.jnt_range[model.dof_jntid[dofs], 0]
    hi = model.jnt_range[model.dof_jntid[dofs], 1]
    limited = model.jnt_limited[model.dof_jntid[dofs]].astype(bool)
    residual = np.inf
    for _ in range(max_iters):
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        cur = np.empty(4)
        mujoco.mju_mat2Quat(cur, data.site_xmat[sid])
        err = np.concatenate([pos - data.site_xpos[sid], rotation_between(quat, cur)])
        residual = float(np.linalg.norm(err[:3]) + 0.1 * np.linalg.norm(err[3:]))
        if residual < tol:
            break
        mujoco.mj_jacSite(model, data, jacp, jacr, sid)
        j = np.vstack([jacp, jacr])[:, dofs]
        dq = j.T @ np.linalg.solve(j @ j.T + damping * np.eye(6), err)
        q = data.qpos[qadr] + np.clip(dq, -0.3, 0.3)
        data.qpos[qadr] = np.where(limited, np.clip(q, lo, hi), q)
    mujoco.mj_forward(model, data)
    return residual
