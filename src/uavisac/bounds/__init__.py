"""Measurement Fisher information, measurement CRBs and predicted PCRBs (paper Sec. II-C,
eqs. ``formu::PCRB``, ``ABdef``, ``Ldef``; Sec. III-B CRB_x, CRB_v, g)."""

from uavisac.bounds.pcrb import (
    crb_pos,
    crb_vel,
    fisher_information,
    inverse_diag_2x2,
    measurement_crb,
    measurement_mse,
    pcrb_recursion_step,
    predicted_pcrb,
    sp1_objective,
)

__all__ = [
    "crb_pos",
    "crb_vel",
    "fisher_information",
    "inverse_diag_2x2",
    "measurement_crb",
    "measurement_mse",
    "pcrb_recursion_step",
    "predicted_pcrb",
    "sp1_objective",
]
