"""One step of the PCRB recursion in the plane geometry (beside the line's
:func:`uavisac.bounds.pcrb.pcrb_recursion_step`).

    M⁺ = ((G M Gᵀ + Q_s)⁻¹ + J)⁻¹,

with the covariance prediction of eq. ``SEmodel`` on each horizontal axis
(:func:`uavisac.model.motion.plane_predict_cov`, the plane filter's) and the 4 × 4
measurement Fisher information J of the next slot
(:func:`uavisac.bounds.plane.plane_fisher_information`, evaluated by the caller at the
planned geometry).
"""

from __future__ import annotations

from uavisac._jit import jitable
from uavisac.model.motion import plane_predict_cov
from uavisac.sym4 import sym4_add, sym4_inverse


@jitable
def plane_pcrb_recursion_step(m, j, k):
    """M⁺ = ((G M Gᵀ + Q_s)⁻¹ + J)⁻¹ for the plane state s = [x, y, v_x, v_y].

    Parameters
    ----------
    m : Sym4
        MSE matrix of the previous slot (m², m²/s, m²/s²), positive definite.
    j : Sym4
        Fisher information of the next slot (m⁻², m⁻¹(m/s)⁻¹, (m/s)⁻²), positive
        semi-definite.
    k : ModelConstants
        Uses slot_s and process_noise.

    Returns
    -------
    Sym4
        M⁺ (certainty equivalent: with J at a planned state, the predicted MSE M̆ of the
        planned slot, eq. ``formu::PCRB``).
    """
    return sym4_inverse(sym4_add(sym4_inverse(plane_predict_cov(m, k)), j))


__all__ = ["plane_pcrb_recursion_step"]
