"""uavisac: UAV-enabled ISAC target tracking (Jiang, Wu, Chen, Meng).

Layout follows the paper: :mod:`uavisac.model` (Sec. II system model) →
:mod:`uavisac.estimation` (EKF, Sec. II-A) → :mod:`uavisac.bounds` (PCRBs, Sec. II-C) →
:mod:`uavisac.design` (P1 and SP1, Sec. III) → :mod:`uavisac.simulation` (closed loop) →
:mod:`uavisac.engine` (Monte Carlo) → :mod:`uavisac.experiments` (figures, Sec. IV).
"""

from uavisac.design.registry import get_policy, policy
from uavisac.params import ModelConstants, ParameterError, SystemParams

__version__ = "0.1.0"

__all__ = ["ModelConstants", "ParameterError", "SystemParams", "__version__", "get_policy",
           "policy"]
