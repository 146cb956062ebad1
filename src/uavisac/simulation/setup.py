"""The run set-up shared by the single-trial simulator, the Monte Carlo engine and the
real-time tracker: everything a closed-loop run needs besides its random numbers.

:func:`prepare_run` validates the inputs once and resolves them into a :class:`RunSetup`
(the policy, its kernel and options, the weight α, the run's random key, the model
constants, the SP1 target x* of the policy context, the Cholesky factor of Q_s, the
initial truth and prior, the
object's given path and the truth-model constants), so that the three callers cannot
disagree on any of them.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, NamedTuple

import numpy as np

from uavisac.params import (
    LineConstants,
    ModelConstants,
    ParameterError,
    SystemParams,
    check_geometry_params,
)
from uavisac.simulation.scenario import Scenario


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
    """x* of (SP1) for the weight α (m, >= 0): ``ctx.x_star`` of every policy context (the
    ``fixed-angle`` policy steers to it)."""
    from uavisac.design.sp1 import optimal_state

    return float(optimal_state(params, alpha).x_star_m)


def process_noise_chol(params: SystemParams) -> tuple[float, float, float]:
    """Cholesky factor (l11, l21, l22) of Q_s (zeros when q~ = 0)."""
    from uavisac.model.motion import process_noise_cov

    q = process_noise_cov(params.slot_s, params.process_noise)
    if params.process_noise == 0:
        return 0.0, 0.0, 0.0
    low = np.linalg.cholesky(q)
    return float(low[0, 0]), float(low[1, 0]), float(low[1, 1])


def check_seed(seed) -> np.uint64:
    """The run key of ``seed`` (ParameterError for a seed outside 0 <= seed < 2**64)."""
    from uavisac.simulation.random import run_key

    try:
        return run_key(seed)
    except ValueError as exc:
        raise ParameterError(str(exc)) from None


class TruthModel(NamedTuple):
    """Constants of the object's motion model passed to the slot kernels.

    Attributes
    ----------
    turn_rad_s : float
        Coordinated-turn rate (plane geometry), rad/s; 0 = straight.
    decay : float
        exp(−ΔT/τ) of the mean-reverting velocity (``Scenario.object_speed_tau_s``); 1 = the
        CV random walk.
    mean_vx_mps, mean_vy_mps : float
        The velocity it reverts to (the initial object velocity; line: mean_vx only), m/s.
    """

    turn_rad_s: float
    decay: float
    mean_vx_mps: float
    mean_vy_mps: float


@dataclasses.dataclass(frozen=True)
class RunSetup:
    """Resolved inputs of a closed-loop run (see :func:`prepare_run`).

    Attributes
    ----------
    params : SystemParams
    scenario : Scenario
    geometry : str
        ``"line"`` or ``"plane"``; ``geom`` its descriptor
        (:class:`uavisac.simulation.geometry.Geometry`).
    policy : str
        The policy's reference (a registered name, ``PATH.py:NAME`` or ``MODULE:NAME``);
        ``spec`` the registered policy (``design.registry.PolicySpec``), ``kernel`` its
        policy kernel, ``options`` its options of this run.
    alpha : float
    seed : int
    key : numpy.uint64
        The run's random key (``simulation.random.run_key``).
    k : ModelConstants or LineConstants
        The kernels' constants (:class:`~uavisac.params.LineConstants` for the line geometry).
    x_star : float
        SP1 optimum x* (m) of α (``ctx.x_star``).
    lq : tuple of float
        Cholesky factor (l11, l21, l22) of Q_s.
    init : ndarray
        Initial truth (``Scenario.initial_state``), the object's part replaced by the given
        path's first row when there is one.
    p0 : ndarray, shape (3,)
        Prior MSE per axis (p0_11, p0_12, p0_22); empty for a geometry with its own initial
        array (``Geometry.setup``: the objects geometry, whose priors are in ``init``).
    path : ndarray, shape (slots + 1, 4)
        The object's given path (NaN rows: move by the truth model), ``Scenario.path``.
    truth : TruthModel
        Constants of the object's motion model (turn rate, mean reversion).
    """

    params: SystemParams
    scenario: Scenario
    geometry: str
    geom: Any
    policy: str
    spec: Any
    kernel: Any
    options: Any
    alpha: float
    seed: int
    key: np.uint64
    k: ModelConstants | LineConstants
    x_star: float
    lq: tuple[float, float, float]
    init: np.ndarray
    p0: np.ndarray
    path: np.ndarray
    truth: TruthModel

    @property
    def slots(self) -> int:
        return self.scenario.slots

    @property
    def n_state(self) -> int:
        """Floats of a trial's carried state (the geometry's and the policy's)."""
        return self.geom.n_state + self.spec.state_length


def prepare_run(params: SystemParams | None, scenario: Scenario | None, policy,
                alpha: float | None, seed: int, base_dir=None) -> RunSetup:
    """Validate and resolve the inputs of a closed-loop run.

    Parameters
    ----------
    policy : str or PolicySpec
        A registered name, ``PATH.py:NAME`` or ``MODULE:NAME`` (``design.registry``), or a
        registered policy.
    base_dir : path-like, optional
        Directory of relative ``PATH.py`` references (a sweep spec's).

    Raises
    ------
    ParameterError
        For an unknown policy or one of another geometry, α outside [0, 1], a bad seed, or a
        path file that cannot be used (FileNotFoundError when it is missing).
    """
    from uavisac.design.registry import PolicySpec, get_policy
    from uavisac.design.step import policy_kernel
    from uavisac.simulation.geometry import get_geometry
    from uavisac.simulation.signal_loop import waveform_params

    params = params if params is not None else SystemParams()
    scenario = scenario if scenario is not None else Scenario()
    params = waveform_params(params, scenario)  # a [waveform] table: its a_i, n_symbols
    alpha = resolve_alpha(params, alpha)
    geometry = scenario.geometry
    geom = get_geometry(geometry)
    check_geometry_params(params, geometry)  # a plane-only parameter on the line: refused
    if isinstance(policy, PolicySpec):
        spec = policy if policy.geometry == geometry else get_policy(policy.ref, geometry)
    else:
        spec = get_policy(policy, geometry, base_dir)
    key = check_seed(seed)
    x_star = fixed_angle_target(params, alpha)
    path = scenario.path(params)
    init = scenario.initial_state()
    if not math.isnan(path[0, 0]):  # a given path replaces the object's initial state
        m = 2 * len(geom.path_columns[0])
        init[:m] = path[0, :m]
    p0 = scenario.prior_cov
    p0 = np.array([p0[0, 0], p0[0, 1], p0[1, 1]])
    if geom.setup is not None:  # a geometry whose initial array is its own (objects)
        init, path = geom.setup(scenario, params)
        p0 = np.empty(0)
    return RunSetup(
        params=params, scenario=scenario, geometry=geometry, geom=geom, policy=spec.ref,
        spec=spec, kernel=policy_kernel(spec), options=spec.options_for(params), alpha=alpha,
        seed=int(seed), key=key, k=geom.constants(params), x_star=x_star,
        lq=process_noise_chol(params), init=init, p0=p0, path=path,
        truth=truth_model(scenario, params, init),
    )


def truth_model(scenario: Scenario, params: SystemParams, init: np.ndarray) -> TruthModel:
    """The :class:`TruthModel` of a scenario (``init``: its initial truth)."""
    from uavisac.simulation.geometry import get_geometry

    tau = scenario.object_speed_tau_s
    decay = math.exp(-params.slot_s / tau) if tau > 0 else 1.0
    vel = [float(init[i]) for i in get_geometry(scenario.geometry).velocity_index]
    # a geometry without a turn-rate key keeps its default 0 (no turn)
    # a geometry whose truth constants live in its own initial array (objects): zeros here
    return TruthModel(math.radians(scenario.object_turn_rate_dps), decay,
                      vel[0] if vel else 0.0, vel[1] if len(vel) > 1 else 0.0)


__all__ = ["RunSetup", "TruthModel", "check_seed", "fixed_angle_target",
           "prepare_run", "process_noise_chol", "resolve_alpha", "truth_model"]
