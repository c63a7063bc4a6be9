"""The left-hand side of eq. 1 from ``mj_inverse``, and the contact rows every reader of a gait shares
(docs/spec.md section 3).

Eq. 1, D qdd + N + Q = B Gamma + J1^T r1 + J2^T r2: MuJoCo's ``mj_inverse`` with contacts and
constraints disabled gives the left-hand side (minus the shoulder springs). The optimiser splits it
into torques and ground reactions in its transcription (:mod:`armswing_mj.optim.transcription`);
:mod:`armswing_mj.robot.laws` checks the split with MuJoCo.

Conventions (docs/spec.md section 6): forces in N act at the contact sites; moments in
N m about +y; single support foot 1 wrench (fx, fz, my) with my about heel_1;
double support point forces at heel_1 and toe_2.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from armswing_mj.robot.biped import Biped


def inverse_dynamics(biped: Biped, qpos: np.ndarray, qvel: np.ndarray, qacc: np.ndarray) -> np.ndarray:
    """Left-hand side of eq. 1, ``D qacc + bias - passive``, (N, nv) in N or N m.

    Args: qpos (N, nq) or (nq,), qvel and qacc (N, nv) or (nv,).
    """
    qpos = biped.check_batch("qpos", qpos, biped.nq)
    qvel = biped.check_batch("qvel", qvel, biped.nv)
    qacc = biped.check_batch("qacc", qacc, biped.nv)
    if not qpos.shape[0] == qvel.shape[0] == qacc.shape[0]:
        raise ValueError(
            f"qpos, qvel, qacc need the same number of rows; got {qpos.shape[0]}, {qvel.shape[0]}, {qacc.shape[0]}"
        )
    m, d = biped.model, biped.data
    out = np.empty((qpos.shape[0], biped.nv))
    for i in range(qpos.shape[0]):
        d.qpos[:] = qpos[i]
        d.qvel[:] = qvel[i]
        d.qacc[:] = qacc[i]
        mujoco.mj_inverse(m, d)
        out[i] = d.qfrc_inverse
    return out


def friction_cone_rows(fx: Any, fz: Any, mu: float, fz_min: Any = 0.0) -> tuple[Any, Any, Any]:
    """The friction cone of a contact force as three rows >= 0: fz - fz_min, mu fz - fx, mu fz + fx
    (eq. 14-15). Plain arithmetic, so it takes arrays or CasADi symbols alike: the optimiser's
    transcription, Appendix A's r2x interval and MuJoCo's laws share it."""
    return fz - fz_min, mu * fz - fx, mu * fz + fx


def zmp_rows(fz: Any, my: Any, sole_length: float, margin: Any = 0.0) -> tuple[Any, Any]:
    """The ZMP of a foot wrench inside its sole as two rows >= 0 (eq. 16): the ZMP behind the heel,
    -my / fz, in [margin, Lp - margin], multiplied through by fz > 0: -my - margin fz and
    (Lp - margin) fz + my. Arrays or CasADi symbols alike."""
    return -my - margin * fz, (sole_length - margin) * fz + my


def centre_of_pressure(fz: Any, my: Any) -> Any:
    """The ZMP of a foot wrench (fz N, my N m about the heel) as its distance ahead of the heel, m."""
    return -my / fz
