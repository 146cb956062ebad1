"""Single-trial closed-loop simulator and its outputs (trace CSV / netCDF, summary JSON).

:func:`simulate` runs one trial slot by slot in Python, calling the closed-loop kernels of
:mod:`uavisac.simulation.closed_loop` — the reference implementation that the Monte Carlo
engine reproduces in compiled code.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from uavisac.design.policies import POLICIES, policy_code
from uavisac.params import ParameterError, SystemParams
from uavisac.simulation.closed_loop import (
    F_ITERS,
    F_NEES,
    F_QOS_OK,
    F_RATE,
    N_FIELDS,
    N_STATE,
    TRACE_FIELDS,
    closed_loop_slot,
    init_trial,
)
from uavisac.simulation.random import run_key, trial_key
from uavisac.simulation.scenario import Scenario

#: Units of the trace columns (netCDF attributes).
TRACE_UNITS = {
    "slot": "1", "time_s": "s", "object_pos_m": "m", "object_vel_mps": "m/s",
    "uav_pos_m": "m", "uav_vel_mps": "m/s", "rel_pos_m": "m", "rel_vel_mps": "m/s",
    "elev_rad": "rad", "design_pos_m": "m", "pred_pos_m": "m", "pred_vel_mps": "m/s",
    "meas_elev_rad": "rad", "meas_delay_s": "s", "meas_doppler_hz": "Hz",
    "est_pos_m": "m", "est_vel_mps": "m/s", "cov_pos_pos": "m2", "cov_pos_vel": "m2/s",
    "cov_vel_vel": "m2/s2", "trace_Mp": "mixed (m2 + m2/s2)", "trace_Mm_pred": "mixed",
    "pcrb_pos_pred": "m2", "pcrb_vel_pred": "m2/s2", "pcrb_weighted_pred": "mixed",
    "pcrb_pos_actual": "m2", "pcrb_vel_actual": "m2/s2", "pcrb_weighted_actual": "mixed",
    "rate_bps_hz": "bps/Hz", "qos_ok": "bool", "design_iters": "1", "nees": "1",
}


def resolve_alpha(params: SystemParams, alpha: float | None) -> float:
    """The weight α to use: ``alpha`` if given (validated) else ``params.alpha``."""
    if alpha is None:
        return params.alpha
    if isinstance(alpha, bool) or not isinstance(alpha, int | float) or not (
        0.0 <= alpha <= 1.0
    ):
        raise ParameterError(f"parameter alpha={alpha!r} out of range; allowed: [0, 1]")
    return float(alpha)


def fixed_angle_target(params: SystemParams, alpha: float) -> float:
    """x* of (SP1) for the ``fixed-angle`` policy (m, >= 0)."""
    from uavisac.design.sp1 import optimal_state

    return float(optimal_state(params, alpha).x_star_m)


def policy_target(params: SystemParams, alpha: float, policy: str) -> float:
    """The ``x_star`` argument of the design kernels for ``policy``: x* of (SP1) for the
    policies that steer to it (``fixed-angle``, ``receding-horizon``), else 0 (m)."""
    if policy in ("fixed-angle", "receding-horizon"):
        return fixed_angle_target(params, alpha)
    return 0.0


def process_noise_chol(params: SystemParams) -> tuple[float, float, float]:
    """Cholesky factor (l11, l21, l22) of Q_s (zeros when q~ = 0)."""
    from uavisac.model.motion import process_noise_cov

    q = process_noise_cov(params.slot_s, params.process_noise)
    if params.process_noise == 0:
        return 0.0, 0.0, 0.0
    low = np.linalg.cholesky(q)
    return float(low[0, 0]), float(low[1, 0]), float(low[1, 1])


@dataclasses.dataclass(frozen=True)
class SimulationResult:
    """Outcome of one closed-loop trial.

    Attributes
    ----------
    trace : ndarray, shape (slots + 1, len(TRACE_FIELDS))
        One row per slot; row 0 holds the initial truth and the prior.
    params : SystemParams
    scenario : Scenario
    policy : str
    alpha : float
    seed : int
    trial : int
    """

    trace: np.ndarray
    params: SystemParams
    scenario: Scenario
    policy: str
    alpha: float
    seed: int
    trial: int

    def column(self, name: str) -> np.ndarray:
        """One trace column by name."""
        return self.trace[:, TRACE_FIELDS.index(name)]

    def summary(self) -> dict[str, Any]:
        """Parameters used and summary metrics (RMSEs, mean PCRBs, QoS, iterations)."""
        return summarise(self)

    def to_dataset(self):
        """The trace as an :class:`xarray.Dataset` with dimension ``slot``."""
        import xarray as xr

        data = {
            name: ("slot", self.trace[:, i], {"units": TRACE_UNITS.get(name, "")})
            for i, name in enumerate(TRACE_FIELDS)
            if name != "slot"
        }
        ds = xr.Dataset(data, coords={"slot": self.trace[:, 0].astype(np.int64)})
        ds.attrs.update(
            policy=self.policy, alpha=self.alpha, seed=self.seed, trial=self.trial,
            params=json.dumps(self.params.to_dict()),
            scenario=json.dumps(dataclasses.asdict(self.scenario)),
        )
        return ds


def simulate(
    params: SystemParams | None = None,
    scenario: Scenario | None = None,
    policy: str = "proposed",
    alpha: float | None = None,
    seed: int = 0,
    trial: int = 0,
) -> SimulationResult:
    """Run one closed-loop trial (paper Sec. II-A, II-C, III-A) slot by slot.

    Parameters
    ----------
    params : SystemParams, optional
        System parameters (defaults of the paper).
    scenario : Scenario, optional
        Initial truth, prior and horizon (defaults: the paper's reference set-up).
    policy : str
        One of ``design.policies.POLICIES``.
    alpha : float, optional
        Weight α in [0, 1]; defaults to ``params.alpha``.
    seed : int
        Run seed (>= 0).
    trial : int
        Trial index: the random stream is that of trial ``trial`` of run ``seed``, the same
        the Monte Carlo engine uses for that trial.

    Returns
    -------
    SimulationResult
    """
    params = params if params is not None else SystemParams()
    scenario = scenario if scenario is not None else Scenario()
    alpha = resolve_alpha(params, alpha)
    code = policy_code(policy)
    try:
        key = run_key(seed)
    except ValueError as exc:
        raise ParameterError(str(exc)) from None
    if isinstance(trial, bool) or not isinstance(trial, int) or trial < 0:
        raise ParameterError(f"trial={trial!r} is not allowed; allowed: an integer >= 0")
    k = params.constants()
    x_star = policy_target(params, alpha, policy)
    lq11, lq21, lq22 = process_noise_chol(params)
    traj = scenario.trajectory(params)
    obj_pos, obj_vel = scenario.object_pos_m, scenario.object_vel_mps
    if traj is not None:
        obj_pos, obj_vel = float(traj[0][0]), float(traj[1][0])
    p0 = scenario.prior_cov
    n_slots = scenario.slots
    trace = np.empty((n_slots + 1, N_FIELDS))
    S = np.empty(N_STATE)
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        tkey = trial_key(key, np.uint64(trial))
        init_trial(S, trace[0], tkey, obj_pos, obj_vel, scenario.uav_pos_m,
                   scenario.uav_vel_mps, p0[0, 0], p0[0, 1], p0[1, 1], k)
        for n in range(1, n_slots + 1):
            tp, tv = (float(traj[0][n]), float(traj[1][n])) if traj is not None else (
                math.nan, math.nan)
            closed_loop_slot(S, trace[n], tkey, n, code, alpha, x_star, lq11, lq21, lq22, k,
                             tp, tv)
    return SimulationResult(trace, params, scenario, policy, alpha, int(seed), trial)


def summarise(result: SimulationResult) -> dict[str, Any]:
    """Summary metrics of a trial over slots 1..N."""
    tr = result.trace[1:]
    col = {name: tr[:, i] for i, name in enumerate(TRACE_FIELDS)}
    err_p = col["est_pos_m"] - col["rel_pos_m"]
    err_v = col["est_vel_mps"] - col["rel_vel_mps"]
    gamma = result.params.rate_threshold_bps_hz

    def mean(name):
        return float(np.mean(col[name]))

    metrics = {
        "rmse_pos_m": float(np.sqrt(np.mean(err_p**2))),
        "rmse_vel_mps": float(np.sqrt(np.mean(err_v**2))),
        "mean_pcrb_pos_pred": mean("pcrb_pos_pred"),
        "mean_pcrb_vel_pred": mean("pcrb_vel_pred"),
        "mean_pcrb_weighted_pred": mean("pcrb_weighted_pred"),
        "mean_pcrb_pos_actual": mean("pcrb_pos_actual"),
        "mean_pcrb_vel_actual": mean("pcrb_vel_actual"),
        "mean_pcrb_weighted_actual": mean("pcrb_weighted_actual"),
        "mean_nees": float(np.mean(tr[:, F_NEES])),
        "qos_infeasible_slots": int(np.sum(tr[:, F_QOS_OK] == 0)),
        "rate_below_threshold_slots": int(np.sum(tr[:, F_RATE] < gamma)),
        "mean_design_iters": float(np.mean(tr[:, F_ITERS])),
        "max_design_iters": int(np.max(tr[:, F_ITERS])),
        "final_elev_deg": float(np.degrees(col["elev_rad"][-1])),
        "final_rel_pos_m": float(col["rel_pos_m"][-1]),
        "final_rel_vel_mps": float(col["rel_vel_mps"][-1]),
    }
    return {
        "params": result.params.to_dict(),
        "scenario": dataclasses.asdict(result.scenario),
        "policy": result.policy,
        "alpha": result.alpha,
        "seed": result.seed,
        "trial": result.trial,
        "slots": result.scenario.slots,
        "metrics": metrics,
    }


def write_outputs(result: SimulationResult, out_dir: Path) -> list[Path]:
    """Write ``trace.csv``, ``trace.nc`` and ``summary.json`` atomically into ``out_dir``."""
    from uavisac.experiments.output import atomic_write_bytes, atomic_write_netcdf, write_csv

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cols = {name: result.trace[:, i] for i, name in enumerate(TRACE_FIELDS)}
    cols["slot"] = cols["slot"].astype(np.int64)
    cols["qos_ok"] = np.where(np.isnan(cols["qos_ok"]), 1, cols["qos_ok"]).astype(bool)
    cols["design_iters"] = np.nan_to_num(cols["design_iters"]).astype(np.int64)
    paths = [write_csv(out_dir / "trace.csv", cols)]
    paths.append(atomic_write_netcdf(result.to_dataset(), out_dir / "trace.nc"))
    summary = json.dumps(result.summary(), indent=2, allow_nan=True)
    atomic_write_bytes(out_dir / "summary.json", summary.encode())
    paths.append(out_dir / "summary.json")
    return paths


__all__ = ["POLICIES", "SimulationResult", "simulate", "summarise", "write_outputs"]
