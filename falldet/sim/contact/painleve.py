"""Painlevé's paradox in the rigid contact: when a sliding mode has no consistent (or no unique) force.

A sliding mode's normal rows obey ``a_n = A lam + b_n`` with the *normal response*
``A = G_n M^-1 (G_n - mu s G_t)^T`` (:func:`normal_response`): the normal acceleration of the held
points per unit normal force, their friction ``-mu s lam`` included. With ``A`` a P-matrix (one
point: ``A > 0``) the sliding mode's forces are unique for every free acceleration ``b_n``
(the P-matrix theorem of linear complementarity: Murty 1972; Cottle, Pang & Stone 1992, ch. 3). When ``A`` is not
(one point: ``A <= 0``: pressing harder accelerates the point *into* the ground, because the
friction it brings turns the body), the mode is either inconsistent (no compressive force) or
indeterminate (a compressive force and a lift-off both solve it): Painlevé's paradox (Painlevé 1895;
Stewart, SIAM Review 42, 2000; Génot & Brogliato, Eur. J. Mech. A 18, 1999; Champneys & Várkonyi,
IMA J. Appl. Math. 81, 2016). The rigid contact resolves it by two rules, both from the
Delassus matrix ``D = J M^-1 J^T`` of the point's (t, n) rows, ``A = d_nn - mu s d_tn``:

- **From rest** (a sticking point whose force reaches the friction cone): with the sticking force
  outside the cone by a margin ``m < 0`` (``m = mu f_n + s f_t``), the sliding mode's tangential
  acceleration is ``s a_t = -m det(D) / A``. With ``A > 0`` it slides the way its friction opposes;
  with ``A <= 0`` it would accelerate *against* its own friction, so the sliding mode is not
  consistent, and it is not chosen (:func:`response_margin` > 0 is part of a sliding mode's
  consistency). There ``b_n = -A lam > 0``: the point lifts off, the mode the selection reaches next.
- **While sliding** (``A`` reaching zero, witness ``painleve``, or a sliding state where ``A <= 0``):
  a *tangential impact* ("impact without collision": Génot & Brogliato 1999, the contact force
  growing without bound while its impulse stays bounded; Stewart 2000's measure-differential
  solution; the compliant limit of Hogan & Kristiansen, Proc. R. Soc. A 473, 2017; observed on a
  robot arm by Zhao et al., J. Appl. Mech. 2008): the sliding point stops, by the plastic impulse
  ``P = -D^-1 (v_t, 0)``. For one point it is compressive and inside the friction cone exactly when
  ``A <= 0`` (``mu P_n - |P_t| = -A |v_t| / det(D)``), the kinetic energy drops by
  ``v_c^T D^-1 v_c / 2`` (a plastic impact's loss) and the generalized momentum jumps by ``J^T P``.
  The impact itself is :meth:`falldet.sim.contact.rigid.RigidContact.impact` (sticking first).

Where ``A`` stays positive nothing here acts: the witness never crosses zero and the extra
consistency test always passes, so trajectories without the paradox are unchanged.
"""

from __future__ import annotations

import numpy as np

__all__ = ["PAINLEVE", "normal_response", "response_margin"]

#: The witness of a sliding mode whose normal response reaches zero (the tangential impact's event).
PAINLEVE = "painleve"


def normal_response(M: np.ndarray, Jc: np.ndarray, normal_rows: np.ndarray, tangent_rows: np.ndarray,
                    friction: float, slip: int) -> np.ndarray:
    """``A = G_n M^-1 (G_n - mu s G_t)^T``: the held points' normal accelerations per unit normal force (1/kg)."""
    G = Jc[normal_rows]
    W = G - (friction * slip) * Jc[tangent_rows]
    return G @ np.linalg.solve(M, W.T)


def response_margin(A: np.ndarray) -> float:
    """Positive exactly when ``A`` (1x1 or 2x2) is a P-matrix (every principal minor positive), in 1/kg.

    One point: ``A`` itself. Two: the least of the diagonal and det(A) over the larger diagonal entry
    (continuous, and of the units of ``A``, where it matters: near zero with a positive diagonal).
    """
    if A.shape == (1, 1):
        return float(A[0, 0])
    a, d = float(A[0, 0]), float(A[1, 1])
    det = a * d - float(A[0, 1]) * float(A[1, 0])
    return min(a, d, det / max(a, d)) if max(a, d) > 0.0 else min(a, d)
