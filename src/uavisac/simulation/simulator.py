"""Single-trial closed-loop simulator and its outputs (trace CSV / netCDF, summary JSON).

:func:`simulate` runs one trial slot by slot in Python (:func:`run_trial`), calling the
slot kernels of the geometry (:mod:`uavisac.simulation.geometry`) and the policy — the
reference implementation that the Monte Carlo engine reproduces in compiled code. A policy
that numba cannot compile still runs here.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np

from uavisac.design.registry import POLICIES
from uavisac.params import ParameterError, SystemParams
from uavisac.simulation.geometry import get_geometry
from uavisac.simulation.random import trial_key
from uavisac.simulation.scenario import Scenario
from uavisac.simulation.schema import LINE_TRACE
from uavisac.simulation.setup import (  # noqa: F401 (re-exported)
    fixed_angle_target,
    prepare_run,
    process_noise_chol,
    resolve_alpha,
)

#: Units of the trace columns (netCDF attributes), from the declared schema.
TRACE_UNITS = LINE_TRACE.units


@dataclasses.dataclass(frozen=True)
class SimulationResult:
    """Outcome of one closed-loop trial.

    Attributes
    ----------
    trace : ndarray, shape (slots + 1, n_columns)
        Columns of the geometry's declared trace schema (:attr:`schema`).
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
        return self.trace[:, self.schema.index(name)]

    @property
    def geometry(self) -> str:
        """``"line"`` or ``"plane"``."""
        return self.scenario.geometry

    @property
    def schema(self):
        """The schema (names and units of the columns) of the trace rows: the geometry's
        output rows (``Geometry.output_trace``; objects: one row per (slot, object)) or its
        trace."""
        geom = get_geometry(self.scenario.geometry)
        return geom.output_trace or geom.trace

    def summary(self) -> dict[str, Any]:
        """Parameters used and summary metrics (RMSEs, mean PCRBs, QoS, iterations)."""
        return summarise(self)

    def to_dataset(self):
        """The trace as an :class:`xarray.Dataset` with dimension ``slot``."""
        import xarray as xr

        data = {
            name: ("slot", self.trace[:, i], {"units": unit})
            for i, (name, unit) in enumerate(self.schema.columns)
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
    policy : str or PolicySpec
        A registered policy name (``uavisac policies``), ``PATH.py:NAME`` or ``MODULE:NAME``
        (``design.registry``).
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
    if isinstance(trial, bool) or not isinstance(trial, int) or trial < 0:
        raise ParameterError(f"trial={trial!r} is not allowed; allowed: an integer >= 0")
    run = prepare_run(params, scenario, policy, alpha, seed)
    trace = run_trial(run, trial)
    if run.geom.to_output is not None:  # the geometry's output rows (objects: long form)
        trace = run.geom.to_output(trace)
    return SimulationResult(trace, run.params, run.scenario, run.policy, run.alpha, int(seed),
                            trial)


def run_trial(run, trial: int) -> np.ndarray:
    """One trial of the run set-up ``run`` (``simulation.setup.RunSetup``) slot by slot in
    Python, for any geometry and policy: the trace, shape (slots + 1, trace columns).

    The same kernels, in the same order, as the engine's compiled trial loop
    (``engine.montecarlo``), so that trial ``trial`` here is trial ``trial`` there.
    """
    from uavisac.design.step import work_factory

    if run.spec.batch:  # a batch policy: called from Python with N = 1
        from uavisac.simulation.batch import run_batch_trial

        if run.scenario.measurement_model == "signal":
            raise ParameterError(f"policy {run.policy!r} is a batch policy, which runs with "
                                 "measurement_model='gaussian' only; allowed with 'signal': "
                                 "a compiled policy")

        return run_batch_trial(run, trial)
    geom = run.geom
    k = run.k
    lq11, lq21, lq22 = run.lq
    init = np.concatenate([run.init, run.p0])
    trace = np.empty((run.slots + 1, geom.n_fields))
    S = np.empty(run.n_state)
    work = work_factory(run.spec)()
    path = run.path
    slot = geom.slot
    if run.scenario.measurement_model == "signal":  # estimates from synthesised echoes
        from uavisac.simulation.signal_loop import signal_slot_for

        slot = signal_slot_for(run)
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        tkey = trial_key(run.key, np.uint64(trial))
        geom.init(S, trace[0], tkey, init, k)
        for n in range(1, run.slots + 1):
            slot(S, trace[n], tkey, n, run.kernel, run.alpha, run.x_star, run.options,
                 lq11, lq21, lq22, run.truth, k, path, work)
    return trace


def summarise(result: SimulationResult) -> dict[str, Any]:
    """Summary metrics of a trial over slots 1..N."""
    tr = result.trace[result.trace[:, 0] >= 1]  # slots 1..N (objects: every object's rows)
    col = {name: tr[:, i] for i, name in enumerate(result.schema.names)}
    vmax = result.params.max_speed_mps
    roles = get_geometry(result.geometry).roles  # errors as Euclidean norms

    def sum_sq(names, minus=None):
        out = 0.0
        for i, name in enumerate(names):
            d = col[name] if minus is None else col[name] - col[minus[i]]
            out = out + d * d
        return out

    speed = np.sqrt(sum_sq(roles.object_vel))
    se_p = sum_sq(roles.est_pos, roles.rel_pos)
    se_v = sum_sq(roles.est_vel, roles.rel_vel)
    final = {key: float(col[name][-1]) for key, name in roles.final.items()}
    gamma = result.params.rate_threshold_bps_hz

    def mean(name):
        return float(np.mean(col[name]))

    metrics = {
        "rmse_pos_m": float(np.sqrt(np.mean(se_p))),
        "rmse_vel_mps": float(np.sqrt(np.mean(se_v))),
        "mean_pcrb_pos_pred": mean("pcrb_pos_pred"),
        "mean_pcrb_vel_pred": mean("pcrb_vel_pred"),
        "mean_pcrb_weighted_pred": mean("pcrb_weighted_pred"),
        "mean_pcrb_pos_actual": mean("pcrb_pos_actual"),
        "mean_pcrb_vel_actual": mean("pcrb_vel_actual"),
        "mean_pcrb_weighted_actual": mean("pcrb_weighted_actual"),
        "mean_nees": float(np.mean(col["nees"])),
        "qos_infeasible_slots": int(np.sum(col["qos_ok"] == 0)),
        "rate_below_threshold_slots": int(np.sum(col["rate_bps_hz"] < gamma)),
        "mean_design_iters": float(np.mean(col["design_iters"])),
        "max_design_iters": int(np.max(col["design_iters"])),
        "outrun_slots": int(np.sum(speed > vmax)),
        "projected_slots": int(np.sum(col["projected"] == 1.0)),
        "final_elev_deg": float(np.degrees(col["elev_rad"][-1])),
        **final,
    }
    extra = get_geometry(result.geometry).summary_extra
    if extra is not None:  # the geometry's own metrics (objects: per object)
        metrics.update(extra(col, se_p, se_v))
    return {
        "params": result.params.to_dict(),
        "geometry": result.geometry,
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
    from uavisac.io import atomic_write_bytes, atomic_write_netcdf, write_csv

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cols = {name: result.trace[:, i] for i, name in enumerate(result.schema.names)}
    cols["slot"] = cols["slot"].astype(np.int64)
    cols["qos_ok"] = np.where(np.isnan(cols["qos_ok"]), 1, cols["qos_ok"]).astype(bool)
    cols["design_iters"] = np.nan_to_num(cols["design_iters"]).astype(np.int64)
    paths = [write_csv(out_dir / "trace.csv", cols)]
    paths.append(atomic_write_netcdf(result.to_dataset(), out_dir / "trace.nc"))
    summary = json.dumps(result.summary(), indent=2, allow_nan=True)
    atomic_write_bytes(out_dir / "summary.json", summary.encode())
    paths.append(out_dir / "summary.json")
    return paths


__all__ = ["POLICIES", "SimulationResult", "run_trial", "simulate", "summarise",
           "write_outputs"]
