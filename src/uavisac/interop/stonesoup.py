"""uavisac's plane geometry as Stone Soup components (optional extra ``uavisac[stonesoup]``).

Stone Soup (``stonesoup`` on PyPI, 1.9.x) holds object states in a Cartesian state space
(x, v_x, y, v_y [, z, v_z]; m and m/s) in a world frame. uavisac's plane geometry
(:mod:`uavisac.model.plane`) measures the object from the UAV: relative position and
velocity (object − UAV), the UAV's altitude H above the object and its vertical speed. This
module is the bridge, one component per piece of uavisac:

- :class:`UavisacRadarModel` (a Stone Soup ``NonLinearGaussianMeasurement``): h(s)
  (:func:`~uavisac.model.plane.plane_measurement`), its Jacobian
  (:func:`~uavisac.model.plane.plane_jacobian_terms`) and the noise variances of eq.
  ``predMeaNoiVar`` (:func:`~uavisac.model.plane.plane_noise_variances`);
- :class:`UavisacRadar` (a ``Sensor``): the radar of the closed loop, noise at the true
  state;
- :class:`UavMovable`, :class:`UavPlatform`: the UAV, which flies to a designed point in one
  slot and reports its real velocity, under the speed limit and the climb limits;
- :class:`WeightedPCRBReward` (a ``RewardFunction``): the (P1) objective
  α PCRB_r + (1 − α) PCRB_v (:func:`~uavisac.bounds.plane.plane_predicted_pcrb`); several
  tracks: its weighted sum or maximum at each track's power share;
- :class:`UavisacDesignManager` (a ``SensorManager``): the design step, the global (P1)
  solver over the QoS disc and the speed disc
  (:func:`~uavisac.design.plane_policies.plane_design_step`); several tracks: the joint
  design of the objects geometry (:func:`~uavisac.design.objects.solve_objects`);
- :class:`UavisacIteratedKalmanUpdater`, :class:`UavisacKalmanUpdater`: Stone Soup's
  iterated and extended Kalman updaters with the noise at the prediction and uavisac's
  number of linearisations;
- :func:`transition_model`: eq. ``SEmodel`` per axis (Stone Soup's ``ConstantVelocity``).

**Units of the measurement** (``units``). uavisac measures (elevation rad, azimuth rad,
round-trip delay s, Doppler Hz). The delay is ~1e-7 s with σ ~1e-11 s beside a Doppler of
~1e3 Hz; Stone Soup's Kalman updaters work in covariance form (S = H P Hᵀ + R inverted by
``numpy.linalg.inv``, P = P_p − K S Kᵀ) and in SI units lose many digits
(``estimation/ekf.py``). The default ``units="scaled"`` measures the same quantities in
metres and metres per second:

    (φ, θ, d, ḋ) = (φ, θ, c τ / 2, −c μ / (2 f_c)),

the range d (m) and the range rate ḋ (m/s). It is a fixed linear change of the measurement
coordinates, so the Kalman update is mathematically the same and every number of uavisac is
one multiplication away (:func:`to_model_units`, :func:`from_model_units`). ``units="si"``
keeps uavisac's units (for comparison; ``benchmarks/bench_stonesoup.py`` and
``tests/test_stonesoup.py`` report how many digits it loses).

**Noise at the prediction** (how to use the model with Stone Soup's updaters). uavisac's
noise variances depend on the geometry: the true ones at the true state generate
the measurement, the predicted ones at the prediction go into the filter (eq.
``predMeaNoiVar``). Stone Soup's Kalman updaters call ``measurement_model.covar()`` without
a state, so a :class:`UavisacRadarModel` carries the noise of one state (``noise_state``):
the sensor attaches to each detection a model with the noise at the *true* state, and the
model must be rebuilt at the *prediction* before the update:
``detection.measurement_model.at_state(prediction)`` (:func:`detection_at_prediction`). The
updaters of this module (:class:`UavisacKalmanUpdater`,
:class:`UavisacIteratedKalmanUpdater`) do this for every hypothesis, in
``predict_measurement`` (used by hypothesisers for gating and association) and in
``update``; with Stone Soup's own updaters, rebuild the detection yourself.

**Iterations.** uavisac's plane EKF linearises ``PLANE_UPDATE_ITERATIONS`` (3) times per
update, the same Gauss-Newton iteration as Stone Soup's ``IteratedKalmanUpdater`` (x_{i+1} =
x̆ + K_i (z − h(x_i) − H_i (x̆ − x_i)), P = P̆ − K_i S_i K_iᵀ at the last iterate). Stone
Soup iterates to a tolerance; :class:`UavisacIteratedKalmanUpdater` with ``linearisations =
n`` runs exactly n (tolerance −∞ and ``max_iterations = n − 2``), which is what makes its
posterior equal to uavisac's (``tests/test_stonesoup.py``); ``linearisations = None`` keeps
Stone Soup's tolerance.

**Several objects** (issue 18, :mod:`uavisac.design.objects`). Given several tracks,
:class:`UavisacDesignManager` runs the objects geometry's joint design
(:func:`~uavisac.design.objects.solve_objects`: the UAV's displacement, its altitude and the
power shares β over ideal orthogonal beams, ``objective`` "sum" or "max", ``weights`` per
track id, the served track by ``track_selector``); its actions carry the shares
(:class:`FlyToAction` ``power_shares``, ``last_shares``). A detection of a beam with share β
has the noise variances divided by β (:class:`UavisacRadarModel` ``power_share``, kept by
``at_state`` and so by the updaters); :meth:`UavisacRadar.measure` takes the shares per truth
and skips a truth with β = 0 (its track only predicts). :class:`WeightedPCRBReward` scores
several tracks by −Σ_k w_k f_k or −max_k w_k f_k at the action's shares.

**Limits.**

- Near the nadir (ρ → 0) uavisac's own filter switches the angle pair to direction cosines
  (:mod:`uavisac.estimation.ekf_plane`); this model does not (it is the plain (φ, θ, d, ḋ)
  model, whose azimuth variance is infinite at ρ = 0: a model built at ρ = 0 is refused).
  The ``proposed`` policy keeps away from the nadir; ``right-above`` does not.
- The UAV's altitude is measured from the object's plane z = 0 for 4-D states, from the
  object's z for 6-D ones.
"""

from __future__ import annotations

import copy
import datetime
import math
import warnings
from collections.abc import Callable, Mapping, Sequence

import numpy as np

try:
    from stonesoup.base import Property
    from stonesoup.models.measurement.nonlinear import NonLinearGaussianMeasurement
    from stonesoup.models.transition.linear import (
        CombinedLinearGaussianTransitionModel,
        ConstantVelocity,
    )
    from stonesoup.movable import Movable
    from stonesoup.platform.base import Platform
    from stonesoup.predictor import Predictor
    from stonesoup.sensor.sensor import Sensor
    from stonesoup.sensormanager.action import Action, ActionGenerator
    from stonesoup.sensormanager.base import SensorManager
    from stonesoup.sensormanager.reward import RewardFunction
    from stonesoup.types.angle import Bearing, Elevation
    from stonesoup.types.array import CovarianceMatrix, StateVector, StateVectors
    from stonesoup.types.detection import TrueDetection
    from stonesoup.types.state import State
    from stonesoup.updater.kalman import ExtendedKalmanUpdater, IteratedKalmanUpdater
except ImportError as exc:  # pragma: no cover - exercised only without the extra
    raise ImportError(
        "uavisac.interop.stonesoup needs Stone Soup: pip install 'uavisac[stonesoup]'"
    ) from exc

from uavisac.bounds.plane import plane_fisher_information, plane_predicted_pcrb
from uavisac.design.objects import (
    MAX_OBJECTS,
    OBJ_MAX,
    OBJ_SUM,
    OBJECTIVES,
    allocate,
    object_terms,
    objects_slot_arrays,
    power_constants,
    qos_share,
    solve_objects,
)
from uavisac.design.plane_policies import plane_design_step
from uavisac.estimation.ekf_plane import PLANE_UPDATE_ITERATIONS
from uavisac.model.plane import (
    plane_jacobian_terms,
    plane_measurement,
    plane_noise_variances,
)
from uavisac.params import ParameterError, SystemParams
from uavisac.simulation.setup import fixed_angle_target, resolve_alpha
from uavisac.sym4 import Sym4, sym4_inverse

#: Measurement units of :class:`UavisacRadarModel` (see the module docstring).
UNITS = ("scaled", "si")


# ------------------------------------------------------------------------------- units
def measurement_scale(params: SystemParams, units: str = "scaled") -> np.ndarray:
    """Factors from uavisac's (rad, rad, s, Hz) to the model's units, shape (4,).

    ``"scaled"``: (1, 1, c/2, −c/(2 f_c)) (delay → range m, Doppler → range rate m/s);
    ``"si"``: ones.
    """
    if units not in UNITS:
        raise ParameterError(f"parameter units={units!r} is not allowed; allowed: "
                             f"{', '.join(UNITS)}")
    if units == "si":
        return np.ones(4)
    k = params.constants()
    return np.array([1.0, 1.0, 0.5 * k.c_mps, -0.5 * k.c_mps / k.carrier_hz])


def to_model_units(y, params: SystemParams, units: str = "scaled") -> np.ndarray:
    """uavisac's measurement(s) (..., 4) [φ rad, θ rad, τ s, μ Hz] in the model's units."""
    return np.asarray(y, dtype=float) * measurement_scale(params, units)


def from_model_units(z, params: SystemParams, units: str = "scaled") -> np.ndarray:
    """Inverse of :func:`to_model_units`: the model's units back to [φ, θ, τ s, μ Hz]."""
    return np.asarray(z, dtype=float) / measurement_scale(params, units)


def state_order(ndim_state: int) -> tuple[list[int], list[int]]:
    """Default position and velocity mappings of Stone Soup's (x, v_x, y, v_y [, z, v_z])."""
    if ndim_state == 4:
        return [0, 2], [1, 3]
    if ndim_state == 6:
        return [0, 2, 4], [1, 3, 5]
    raise ParameterError(f"parameter ndim_state={ndim_state!r} is not allowed; allowed: 4, 6")


def transition_model(params: SystemParams, ndim_state: int = 4, seed: int | None = None):
    """uavisac's motion model (eq. ``SEmodel``, process noise q̃ = ``process_noise`` on
    each axis) as Stone Soup's ``CombinedLinearGaussianTransitionModel`` of
    ``ConstantVelocity`` per axis (2 axes for 4-D states, 3 for 6-D).

    ``seed`` seeds the model's own noise generator: Stone Soup's ground-truth simulators
    draw the process noise from it (without one, a run is not reproducible)."""
    n_axes = len(state_order(ndim_state)[0])
    return CombinedLinearGaussianTransitionModel(
        [ConstantVelocity(params.process_noise) for _ in range(n_axes)], seed=seed)


def _sym4_from_stonesoup(covar, pos_map, vel_map) -> Sym4:
    """The (x, y, v_x, v_y) block of a Stone Soup covariance as uavisac's Sym4."""
    idx = [pos_map[0], pos_map[1], vel_map[0], vel_map[1]]
    m = np.asarray(covar, dtype=float)[np.ix_(idx, idx)]
    m = 0.5 * (m + m.T)
    return Sym4(m[0, 0], m[0, 1], m[0, 2], m[0, 3], m[1, 1], m[1, 2], m[1, 3], m[2, 2],
                m[2, 3], m[3, 3])


# ------------------------------------------------------------------- measurement model
class UavisacRadarModel(NonLinearGaussianMeasurement):
    """uavisac's plane radar (elevation, azimuth, delay, Doppler) as a Stone Soup
    nonlinear Gaussian measurement model of a Cartesian object state.

    The object state is Stone Soup's (x, v_x, y, v_y [, z, v_z]) (m, m/s) in the world
    frame; the sensor (the UAV) is at ``sensor_position`` (x, y, z) with velocity
    ``sensor_velocity`` (v_x, v_y, v_z). With the relative state s = object − UAV
    (horizontal), H = z_UAV − z_object and v_z = v_z,UAV − v_z,object the model is
    :func:`uavisac.model.plane.plane_measurement` (see :mod:`uavisac.model.plane`), in the
    units ``units`` (module docstring), with the analytic Jacobian
    (:func:`~uavisac.model.plane.plane_jacobian_terms`, reordered to Stone Soup's state
    order) and the diagonal noise covariance of eq. ``predMeaNoiVar`` evaluated at
    ``noise_state`` (:func:`~uavisac.model.plane.plane_noise_variances`), or
    ``noise_covar`` if given.

    Build one per detection: :meth:`at_state` returns the same model with the noise at
    another state (the prediction, before a Kalman update).
    """

    ndim_state: int = Property(default=4, doc="Object state dimension: 4 or 6.")
    mapping: Sequence[int] = Property(
        default=None, doc="Position indices (x, y [, z]); default (0, 2 [, 4]).")
    params: SystemParams = Property(default=None, doc="uavisac system parameters.")
    sensor_position: StateVector = Property(
        default=None, doc="UAV position (x, y, z), m; z is the altitude above z = 0.")
    sensor_velocity: StateVector = Property(
        default=None, doc="UAV velocity (v_x, v_y, v_z), m/s; default zero.")
    velocity_mapping: Sequence[int] = Property(
        default=None, doc="Velocity indices (v_x, v_y [, v_z]); default (1, 3 [, 5]).")
    units: str = Property(default="scaled", doc="'scaled' (range m, range rate m/s) or 'si'.")
    noise_state: StateVector = Property(
        default=None, doc="Object state at which the noise variances are evaluated.")
    noise_covar: CovarianceMatrix = Property(
        default=None, doc="Noise covariance (default: uavisac's at ``noise_state``).")
    power_share: float = Property(
        default=1.0, doc="The beam's power share β in (0, 1] (several objects): the noise "
                         "variances are divided by β (share 0: no measurement).")

    def __init__(self, *args, **kwargs):
        # NonLinearGaussianMeasurement's own __init__ only converts noise_covar; done below
        super(NonLinearGaussianMeasurement, self).__init__(*args, **kwargs)
        self.power_share = _check_share(self.power_share)
        pos_map, vel_map = state_order(self.ndim_state)
        if self.mapping is None:
            self.mapping = tuple(pos_map)
        if self.velocity_mapping is None:
            self.velocity_mapping = tuple(vel_map)
        if len(self.mapping) != len(pos_map) or len(self.velocity_mapping) != len(vel_map):
            raise ParameterError(
                f"parameter mapping={self.mapping!r} / velocity_mapping="
                f"{self.velocity_mapping!r} do not fit ndim_state={self.ndim_state}; allowed: "
                f"{len(pos_map)} indices each")
        if self.params is None:
            self.params = SystemParams()
        k = self.params.constants()
        self._k = k if self.power_share == 1.0 else power_constants(k, self.power_share)
        self._scale = measurement_scale(self.params, self.units)
        self._p = _vector3("sensor_position", self.sensor_position, None)
        self._v = _vector3("sensor_velocity", self.sensor_velocity, 0.0)
        if self.noise_covar is None and self.noise_state is not None:
            self.noise_covar = self._noise_at(self.noise_state)
        elif self.noise_covar is not None:
            self.noise_covar = CovarianceMatrix(self.noise_covar)

    # -- geometry
    def _relative(self, state_vector):
        """(x, y, v_x, v_y, H, v_z) of the object relative to the UAV, arrays (N,)."""
        sv = np.asarray(state_vector, dtype=float)
        if sv.ndim == 1:
            sv = sv[:, None]
        pos = sv[list(self.mapping), :]
        vel = sv[list(self.velocity_mapping), :]
        p, v = self._p, self._v
        three = len(self.mapping) == 3
        h = p[2] - (pos[2] if three else 0.0)
        vz = v[2] - (vel[2] if three else 0.0)
        return (pos[0] - p[0], pos[1] - p[1], vel[0] - v[0], vel[1] - v[1],
                h + np.zeros(sv.shape[1]), vz + np.zeros(sv.shape[1]))

    def _noise_at(self, state_vector) -> CovarianceMatrix:
        x, y, _, _, h, _ = (float(a[0]) for a in self._relative(state_vector))
        if not h > 0.0:
            raise ParameterError(f"UAV altitude above the object H={h!r} m out of range; "
                                 "allowed: > 0")
        if x == 0.0 and y == 0.0:
            raise ParameterError("object right below the UAV (rho = 0 m): the azimuth "
                                 "variance is infinite there; allowed: rho > 0")
        var = np.array(plane_noise_variances(x, y, h, self._k)) * self._scale ** 2
        return CovarianceMatrix(np.diag(var))

    def at_state(self, state) -> UavisacRadarModel:
        """This model with the noise variances at ``state`` (a State or a state vector):
        the model to update with, built at the prediction."""
        sv = getattr(state, "state_vector", state)
        return type(self)(ndim_state=self.ndim_state, mapping=self.mapping,
                          params=self.params, sensor_position=self._p.copy(),
                          sensor_velocity=self._v.copy(),
                          velocity_mapping=self.velocity_mapping, units=self.units,
                          noise_state=StateVector(np.asarray(sv, dtype=float)[:, :1]),
                          rotation_offset=self.rotation_offset, power_share=self.power_share)

    # -- Stone Soup interface
    @property
    def ndim_meas(self) -> int:
        """Number of measured components: 4 (elevation, azimuth, delay, Doppler)."""
        return 4

    def covar(self, **kwargs) -> CovarianceMatrix:
        """The noise covariance (at ``noise_state``)."""
        if self.noise_covar is None:
            raise ValueError("UavisacRadarModel without noise: build it at a state with "
                             "at_state(state) (the prediction, before an update)")
        return self.noise_covar

    @staticmethod
    def _typed_vector():
        return np.array([[Elevation(0.0)], [Bearing(0.0)], [0.0], [0.0]])

    def function(self, state, noise=False, **kwargs):
        """h(state) (+ noise), rows (elevation, azimuth, delay, Doppler) in the model's units.

        ``noise``: False/None (none), True (a draw from :meth:`rvs`) or an array.
        """
        sv = state.state_vector
        if isinstance(noise, bool) or noise is None:
            noise = self.rvs(num_samples=sv.shape[1], **kwargs) if noise else 0.0
        x, y, vx, vy, h, vz = self._relative(sv)
        e, a, d, m = plane_measurement(x, y, vx, vy, h, vz, self._k)
        s = self._scale
        out = StateVectors([e, a, d * s[2], m * s[3]]) + noise
        return self._typed_vector() + out

    def rvs(self, num_samples=1, **kwargs):
        """Noise draw(s) N(0, covar()) (angles typed as Stone Soup's Elevation, Bearing)."""
        return self._typed_vector() + super().rvs(num_samples, **kwargs)

    def jacobian(self, state, **kwargs) -> np.ndarray:
        """Analytic Jacobian ∂h/∂state, shape (4, ndim_state), in the model's units.

        The columns of x, y, v_x, v_y are :func:`uavisac.model.plane.plane_jacobian_terms`;
        for 6-D states the z and v_z columns are −∂/∂H and −∂/∂v_z (H = z_UAV − z): by the
        symmetry of τ and μ in the three relative coordinates, ∂τ/∂H and ∂μ/∂(H, v_z) are
        the x-entries of ``plane_jacobian_terms`` with H in the role of x; ∂φ/∂H = ρ/d².
        """
        x, y, vx, vy, h, vz = (float(a[0]) for a in self._relative(state.state_vector))
        k = self._k
        jt = plane_jacobian_terms(x, y, vx, vy, h, vz, k)
        out = np.zeros((4, self.ndim_state))
        ix, iy = self.mapping[0], self.mapping[1]
        ivx, ivy = self.velocity_mapping[0], self.velocity_mapping[1]
        out[0, ix], out[0, iy] = jt.elev_x, jt.elev_y
        out[1, ix], out[1, iy] = jt.azim_x, jt.azim_y
        out[2, ix], out[2, iy] = jt.delay_x, jt.delay_y
        out[3, ix], out[3, iy] = jt.dopp_x, jt.dopp_y
        out[3, ivx], out[3, ivy] = jt.dopp_vx, jt.dopp_vy
        if len(self.mapping) == 3:
            iz, ivz = self.mapping[2], self.velocity_mapping[2]
            jh = plane_jacobian_terms(h, y, vz, vy, x, vx, k)  # H in the role of x
            out[0, iz] = -math.sqrt(x * x + y * y) / (x * x + y * y + h * h)
            out[2, iz] = -jh.delay_x
            out[3, iz] = -jh.dopp_x
            out[3, ivz] = -jh.dopp_vx
        out[2] *= self._scale[2]
        out[3] *= self._scale[3]
        return out


def _check_share(value) -> float:
    """A power share in (0, 1] as a float (ParameterError otherwise)."""
    try:
        b = float(value)
    except (TypeError, ValueError):
        b = math.nan
    if isinstance(value, bool) or not 0.0 < b <= 1.0:
        raise ParameterError(f"parameter power_share={value!r} out of range; allowed: 0 < "
                             "power_share <= 1 (share 0: no measurement, do not measure)")
    return b


def _vector3(name, value, default):
    if value is None:
        if default is None:
            raise ParameterError(f"parameter {name}=None is not allowed; allowed: 3 finite "
                                 "numbers (x, y, z)")
        return np.full(3, float(default))
    v = np.asarray(value, dtype=float).reshape(-1)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ParameterError(f"parameter {name}={v.tolist()!r} is not allowed; allowed: 3 "
                             "finite numbers (x, y, z)")
    return v


def detection_at_prediction(detection, prediction):
    """A copy of ``detection`` whose :class:`UavisacRadarModel` has its noise at
    ``prediction`` (eq. ``predMeaNoiVar``); other detections are returned as they are."""
    mm = detection.measurement_model
    if not isinstance(mm, UavisacRadarModel):
        return detection
    new = copy.copy(detection)
    new.measurement_model = mm.at_state(prediction)
    return new


# ------------------------------------------------------------------------------ updaters
class _PredictedNoise:
    """Mixin for Stone Soup's Kalman updaters: rebuild each detection's uavisac model at
    the hypothesis' prediction before predicting the measurement and updating."""

    def predict_measurement(self, predicted_state, measurement_model=None,
                            measurement_noise=True, **kwargs):
        mm = self._check_measurement_model(measurement_model)
        if isinstance(mm, UavisacRadarModel):
            mm = mm.at_state(predicted_state)
        return super().predict_measurement(predicted_state, mm, measurement_noise, **kwargs)

    def _rebound(self, hypothesis):
        det = detection_at_prediction(hypothesis.measurement, hypothesis.prediction)
        if det is hypothesis.measurement:
            return hypothesis
        hyp = copy.copy(hypothesis)
        hyp.measurement = det
        hyp.measurement_prediction = None  # recomputed with the rebuilt model
        return hyp


class UavisacKalmanUpdater(_PredictedNoise, ExtendedKalmanUpdater):
    """Stone Soup's ``ExtendedKalmanUpdater`` (one linearisation at the prediction) with
    uavisac's noise at the prediction (module docstring): uavisac's
    :func:`~uavisac.estimation.ekf_plane.plane_ekf_update`."""

    force_symmetric_covariance: bool = Property(
        default=True,
        doc="Symmetrise each posterior covariance, (P + Pᵀ)/2 (default True here: without it "
            "the covariance form's asymmetric rounding error grows by ~1.3× per update over "
            "a long track, 1e-17 to 1e-1 in 80 updates in examples/stonesoup_tracking.py).")

    def update(self, hypothesis, **kwargs):
        return super().update(self._rebound(hypothesis), **kwargs)


class UavisacIteratedKalmanUpdater(_PredictedNoise, IteratedKalmanUpdater):
    """Stone Soup's ``IteratedKalmanUpdater`` with uavisac's noise at the prediction and,
    by default, uavisac's number of linearisations (module docstring)."""

    force_symmetric_covariance: bool = Property(
        default=True,
        doc="Symmetrise each posterior covariance, (P + Pᵀ)/2 (default True here: without it "
            "the covariance form's asymmetric rounding error grows by ~1.3× per update over "
            "a long track, 1e-17 to 1e-1 in 80 updates in examples/stonesoup_tracking.py).")

    linearisations: int = Property(
        default=PLANE_UPDATE_ITERATIONS,
        doc="Linearisations per update (>= 2), exactly; None: Stone Soup's tolerance.")

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        n = self.linearisations
        if n is not None:
            if isinstance(n, bool) or not isinstance(n, int) or n < 2:
                raise ParameterError(f"parameter linearisations={n!r} out of range; allowed: "
                                     "an integer >= 2 (UavisacKalmanUpdater for 1), or None")
            self.tolerance = -math.inf
            self.max_iterations = n - 2

    def update(self, hypothesis, **kwargs):
        hyp = self._rebound(hypothesis)
        if self.linearisations is None:
            return super().update(hyp, **kwargs)
        with warnings.catch_warnings():
            # the fixed count ends every update at max_iterations, by design
            warnings.filterwarnings("ignore", "Iterated Kalman update did not converge")
            return super().update(hyp, **kwargs)


# ------------------------------------------------------------------------- the UAV
class FlyToAction(Action):
    """Fly to ``target_value`` (x, y, z), m, by the end of the slot (``end_time``), and
    split the power as ``power_shares`` (several objects: track id -> β, summing to 1; None:
    not given, see :class:`WeightedPCRBReward`)."""

    power_shares: dict = Property(
        default=None, doc="Power share β per track id (several objects); None: not given.")

    def act(self, current_time, timestamp, init_value, **kwargs):
        return self.target_value


class FlyToActionGenerator(ActionGenerator):
    """The UAV's reachable positions in one slot: the horizontal speed disc (radius
    ``speed_limit_mps`` × slot) and the climb interval (``altitude_range``).

    Membership (``in``) checks a target (or a :class:`FlyToAction`); iterating yields a
    coarse sample (hover, then ``n_directions`` points at full and half speed at the current
    altitude) for Stone Soup's grid-searching managers; :class:`UavisacDesignManager` does
    not iterate, it solves (P1).
    """

    speed_limit_mps: float = Property(doc="Horizontal speed limit (max_speed_mps), m/s.")
    altitude_range: tuple = Property(doc="(lowest, highest) reachable altitude, m.")
    n_directions: int = Property(default=8, doc="Directions of the sample.")

    @property
    def _dt(self) -> float:
        return (self.end_time - self.start_time).total_seconds()

    def __contains__(self, item):
        target = getattr(item, "target_value", item)
        return self.owner.reachable(target, self._dt, self.altitude_range)

    def __iter__(self):
        p = np.asarray(self.current_value, dtype=float).reshape(-1)
        yield self.default_action
        r = self.speed_limit_mps * self._dt
        for frac in (1.0, 0.5):
            for i in range(self.n_directions):
                a = 2.0 * np.pi * i / self.n_directions
                t = p + np.array([frac * r * np.cos(a), frac * r * np.sin(a), 0.0])
                yield FlyToAction(generator=self, end_time=self.end_time,
                                  target_value=StateVector(t))

    @property
    def default_action(self):
        """Hover (stay where it is)."""
        return FlyToAction(generator=self, end_time=self.end_time,
                           target_value=StateVector(np.asarray(self.current_value,
                                                               dtype=float).reshape(-1)))


#: Relative tolerance of the speed and climb checks of :class:`UavMovable` (rounding).
LIMIT_RTOL = 1e-9


class UavMovable(Movable):
    """The UAV's motion: in each slot it flies at constant velocity to the point a manager
    chose (:class:`FlyToAction`), and its state holds that real velocity.

    Stone Soup's ``MaxSpeedActionableMovable`` is a fixed movable that jumps and reports zero
    velocity, which would make every Doppler wrong; this one reports v = (p_n − p_{n−1})/ΔT
    (uavisac's v_{A,n}). State (x, v_x, y, v_y, z, v_z), m and m/s; ``z`` is the altitude.
    Limits (uavisac's parameters): horizontal speed ≤ ``max_speed_mps``; with
    ``max_climb_mps`` = 0 the altitude stays fixed, else it stays in
    [``min_altitude_m``, ``max_altitude_m``] and changes by at most ``max_climb_mps`` × ΔT per
    slot. A target outside them raises ParameterError. Without an action it hovers.
    """

    position_mapping: Sequence[int] = Property(default=(0, 2, 4), doc="(x, y, z) indices.")
    velocity_mapping: Sequence[int] = Property(default=(1, 3, 5), doc="Velocity indices.")
    params: SystemParams = Property(default=None, doc="uavisac system parameters (limits).")

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        if self.params is None:
            self.params = SystemParams()
        self._next_action = None

    @property
    def velocity(self) -> StateVector:
        """The real velocity of the last slot (m/s)."""
        return self.state_vector[list(self.velocity_mapping), :]

    @property
    def orientation(self) -> StateVector:
        """Level (the radar's angles are measured in the world frame)."""
        return StateVector([0.0, 0.0, 0.0])

    @property
    def is_moving(self) -> bool:
        return bool(np.any(self.velocity != 0))

    def _set_position(self, value) -> None:
        raise AttributeError("the UAV's position changes only by flying: add a FlyToAction")

    def altitude_range(self, dt_s: float) -> tuple[float, float]:
        """Reachable altitudes (m) in a slot of ``dt_s`` seconds."""
        p = self.params
        h = float(self.position[2, 0])
        if p.max_climb_mps == 0:
            return h, h
        return (max(p.min_altitude_m, h - p.max_climb_mps * dt_s),
                min(p.max_altitude_m, h + p.max_climb_mps * dt_s))

    def reachable(self, target, dt_s: float, altitude_range=None) -> bool:
        """Whether ``target`` (x, y, z) is reachable within the limits in ``dt_s`` s."""
        return self._limit_error(target, dt_s, altitude_range) is None

    def _limit_error(self, target, dt_s, altitude_range=None):
        t = np.asarray(target, dtype=float).reshape(-1)
        p = np.asarray(self.position, dtype=float).reshape(-1)
        if t.shape != (3,) or not np.all(np.isfinite(t)):
            return f"target={t.tolist()!r} is not allowed; allowed: 3 finite numbers (x, y, z)"
        vmax = self.params.max_speed_mps
        speed = math.hypot(t[0] - p[0], t[1] - p[1]) / dt_s
        if speed > vmax * (1.0 + LIMIT_RTOL) + 1e-12:
            return (f"horizontal speed {speed!r} m/s to target={t.tolist()!r} out of range; "
                    f"allowed: <= max_speed_mps={vmax!r}")
        lo, hi = altitude_range if altitude_range is not None else self.altitude_range(dt_s)
        tol = LIMIT_RTOL * max(1.0, abs(hi))
        if not lo - tol <= t[2] <= hi + tol:
            return (f"target altitude {t[2]!r} m out of range; allowed: [{lo!r}, {hi!r}] "
                    "(max_climb_mps, min_altitude_m, max_altitude_m)")
        return None

    def actions(self, timestamp, start_timestamp=None):
        """The action generator of the slot ending at ``timestamp``."""
        if start_timestamp is None:
            start_timestamp = self.states[-1].timestamp
        dt = (timestamp - start_timestamp).total_seconds()
        return {FlyToActionGenerator(
            owner=self, attribute="position", start_time=start_timestamp, end_time=timestamp,
            speed_limit_mps=self.params.max_speed_mps, altitude_range=self.altitude_range(dt))}

    def add_actions(self, actions) -> bool:
        self._next_action = actions[0]
        return True

    def act(self, timestamp, *args, **kwargs):
        self.move(timestamp)

    def move(self, timestamp, **kwargs) -> None:
        """Fly to the action's target by ``timestamp`` (hover without one)."""
        t0 = self.state.timestamp
        p = np.asarray(self.position, dtype=float).reshape(-1)
        action = self._next_action
        self._next_action = None
        target = p if action is None else np.asarray(action.target_value,
                                                     dtype=float).reshape(-1)
        if t0 is None:
            raise ValueError("the UAV's state has no timestamp")
        dt = (timestamp - t0).total_seconds()
        if not dt > 0:
            raise ValueError(f"timestamp {timestamp} is not after the UAV's {t0}")
        err = self._limit_error(target, dt)
        if err is not None:
            raise ParameterError(err)
        sv = np.array(self.state_vector, dtype=float)
        v = (target - p) / dt
        for i in range(3):
            sv[self.position_mapping[i], 0] = target[i]
            sv[self.velocity_mapping[i], 0] = v[i]
        self.states.append(State(StateVector(sv), timestamp=timestamp))


class UavPlatform(Platform):
    """A Stone Soup platform moved by a :class:`UavMovable` (keyword arguments not of the
    platform go to the movable: ``states``, ``params``, …)."""

    _default_movable_class = UavMovable


def uav_platform(params: SystemParams, position, velocity, timestamp, sensors=()):
    """A :class:`UavPlatform` at ``position`` (x, y, z) m with ``velocity`` (m/s)."""
    p = _vector3("position", position, None)
    v = _vector3("velocity", velocity, 0.0)
    sv = StateVector([p[0], v[0], p[1], v[1], p[2], v[2]])
    return UavPlatform(states=[State(sv, timestamp=timestamp)], params=params,
                       sensors=list(sensors))


# ---------------------------------------------------------------------------- the radar
class UavisacRadar(Sensor):
    """uavisac's radar on a UAV: measures every ground truth with :class:`UavisacRadarModel`
    at the platform's position and real velocity, the noise drawn at the true state (as
    uavisac's closed loop does). Each detection carries the model at its true state; rebuild
    it at the prediction before a Kalman update (module docstring).

    Several objects (ideal orthogonal beams, :mod:`uavisac.design.objects`): ``measure``'s
    ``shares`` gives each truth its beam's power share β (its noise variances divided by β,
    carried by the detection's model so that the updaters use it too); a truth with β = 0
    is not measured (its track only predicts)."""

    params: SystemParams = Property(default=None, doc="uavisac system parameters.")
    ndim_state: int = Property(default=4, doc="Object state dimension: 4 or 6.")
    position_mapping: Sequence[int] = Property(default=None, doc="Object position indices.")
    velocity_mapping: Sequence[int] = Property(default=None, doc="Object velocity indices.")
    units: str = Property(default="scaled", doc="Measurement units (UavisacRadarModel).")
    seed: int = Property(default=None, doc="Seed of the noise generator.")

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        if self.params is None:
            self.params = SystemParams()
        pos_map, vel_map = state_order(self.ndim_state)
        if self.position_mapping is None:
            self.position_mapping = tuple(pos_map)
        if self.velocity_mapping is None:
            self.velocity_mapping = tuple(vel_map)
        measurement_scale(self.params, self.units)  # validates units
        self.random_state = np.random.RandomState(self.seed) if self.seed is not None else None

    def model(self, noise_state=None, power_share: float = 1.0) -> UavisacRadarModel:
        """The measurement model at the platform's current position and velocity, with the
        noise at ``noise_state`` (None: no noise yet) for the beam's ``power_share``."""
        vel = self.velocity
        return UavisacRadarModel(
            ndim_state=self.ndim_state, mapping=self.position_mapping,
            velocity_mapping=self.velocity_mapping, params=self.params,
            sensor_position=np.asarray(self.position, dtype=float).reshape(-1),
            sensor_velocity=(None if vel is None else np.asarray(vel, dtype=float).reshape(-1)),
            units=self.units, power_share=power_share,
            noise_state=(None if noise_state is None else getattr(noise_state, "state_vector",
                                                                  noise_state)))

    @property
    def measurement_model(self) -> UavisacRadarModel:
        """The model at the current platform state, without noise (:meth:`model`)."""
        return self.model()

    def measure(self, ground_truths, noise=True, random_state=None, shares=None, **kwargs):
        """One detection per ground truth (``noise``: True, False or a (4,) array added in the
        model's units, for replaying given noise; a mapping truth -> such an array for
        several truths).

        ``shares``: None (every beam at full power), a mapping truth -> power share β in
        [0, 1] or a callable truth -> β; β = 0: no detection of that truth.
        """
        rs = random_state if random_state is not None else self.random_state
        detections = set()
        # a stable order (by state), so that a seed gives the same draws to the same objects
        # whatever the order of iteration of a set of truths
        ordered = sorted(ground_truths, key=lambda t: tuple(
            np.asarray(t.state_vector, dtype=float).ravel()))
        for truth in ordered:
            if shares is None:
                beta = 1.0
            else:
                try:
                    beta = shares(truth) if callable(shares) else shares[truth]
                except (KeyError, TypeError):
                    raise ParameterError(f"parameter shares has no share for the truth {truth!r}"
                                         "; allowed: a mapping truth -> share in [0, 1] for "
                                         "every truth, or a callable") from None
                if beta == 0:
                    continue
            mm = self.model(truth, beta)
            z = mm.function(truth, noise=False)
            nz = noise.get(truth) if isinstance(noise, Mapping) else noise
            if nz is True:
                z = z + mm.rvs(random_state=rs)
            elif nz is not False and nz is not None:
                z = z + StateVector(np.asarray(nz, dtype=float).reshape(-1))
            detections.add(TrueDetection(z, measurement_model=mm, timestamp=truth.timestamp,
                                         groundtruth_path=truth))
        return detections


# ------------------------------------------------------------------ reward and manager
def _uav_of(actionable) -> UavMovable:
    mc = getattr(actionable, "movement_controller", actionable)
    if not isinstance(mc, UavMovable):
        raise TypeError(f"{actionable!r} is not a UAV (UavPlatform or UavMovable)")
    return mc


def _split(state, ndim_state):
    """Position (x, y[, z]) and velocity of a Stone Soup Cartesian state, floats."""
    pos_map, vel_map = state_order(ndim_state)
    sv = np.asarray(state.state_vector, dtype=float).reshape(-1)
    return sv[pos_map], sv[vel_map], pos_map, vel_map


def _objective_code(objective) -> int:
    """:data:`~uavisac.design.objects.OBJ_SUM` or ``OBJ_MAX`` of ``objective`` (ParameterError
    otherwise)."""
    if objective not in OBJECTIVES:
        raise ParameterError(f"parameter objective={objective!r} is not allowed; allowed: "
                             f"{', '.join(OBJECTIVES)}")
    return OBJ_SUM if objective == "sum" else OBJ_MAX


def ordered_tracks(tracks) -> list:
    """The tracks in the order of a design with several tracks: a list or tuple as given,
    any other collection (a set) by ``str(track.id)`` (reproducible for given ids)."""
    if isinstance(tracks, list | tuple):
        return list(tracks)
    return sorted(tracks, key=lambda t: str(t.id))


def _weights_of(weights, tracks) -> np.ndarray:
    """The weights w_k of ``tracks`` (``weights``: None or a mapping track id -> w >= 0,
    default 1; not all 0)."""
    try:
        w = np.array([1.0 if weights is None else float(weights.get(t.id, 1.0))
                      for t in tracks])
    except (AttributeError, TypeError, ValueError):
        w = np.array([np.nan])
    if not (np.all(np.isfinite(w)) and np.all(w >= 0.0) and np.any(w > 0.0)):
        raise ParameterError(f"parameter weights={weights!r} is not allowed; allowed: None or "
                             "a mapping track id -> weight >= 0 (default 1), not all 0")
    return w


def _served_index(selector, tracks) -> int:
    """Index in ``tracks`` of the served track ``(selector or longest_track)(tracks)``."""
    served = (selector or longest_track)(tracks)
    for i, t in enumerate(tracks):
        if t is served:
            return i
    raise ParameterError(f"parameter track_selector={selector!r} returned {served!r}, not one "
                         "of the tracks; allowed: a callable tracks -> one of them")


def _share_of(shares, track) -> float:
    try:
        b = float(shares[track.id])
    except (KeyError, TypeError, ValueError):
        b = math.nan
    if not 0.0 <= b <= 1.0:
        raise ParameterError(f"parameter power_shares={shares!r} is not allowed for track "
                             f"{track.id!r}; allowed: a mapping track id -> share in [0, 1] "
                             "for every track")
    return b


class WeightedPCRBReward(RewardFunction):
    """The (P1) objective as a Stone Soup reward (m², m²/s²; Stone Soup maximises rewards).

    One track: −w [α PCRB_r + (1 − α) PCRB_v] of the slot ending at ``metric_time`` when the
    UAV flies to the action's target, from :func:`uavisac.bounds.plane.plane_predicted_pcrb`
    (eq. ``formu::PCRB`` in the plane, noise at the prediction; w = 1 by default).

    Several tracks (issue 18, :mod:`uavisac.design.objects`): −Σ_k w_k f_k (``objective =
    "sum"``) or −max_k w_k f_k (``"max"``), f_k = α PCRB_r,k + (1 − α) PCRB_v,k with track
    k's noise variances divided by its power share β_k (β_k = 0: the prior alone, f_k = the
    weighted trace of M_p,k). The shares are the action's ``power_shares``
    (:class:`FlyToAction`; the design manager's actions carry them); an action without
    them (a grid action) gets the exact allocation at its target (the best shares there,
    under the served track's QoS bound β_s >= :func:`~uavisac.design.objects.qos_share`;
    reward −inf where the QoS cannot be met).

    For each track: the prediction (M_p, x̆) by ``predictor``, the prior information
    M_p⁻¹, the designed relative state r̆ = x̆_object − p_target, v̆ = v̆_object − (p_target −
    p_UAV)/ΔT, H̆ = z_target − z_object, v̆_z = (z_target − z_UAV)/ΔT.
    """

    predictor: Predictor = Property(doc="Stone Soup predictor of the tracks.")
    params: SystemParams = Property(default=None, doc="uavisac system parameters.")
    alpha: float = Property(default=None, doc="Weight α of (P1); default params.alpha.")
    objective: str = Property(default="sum", doc="Several tracks: 'sum' or 'max'.")
    weights: Mapping = Property(default=None, doc="Track id -> weight w_k >= 0 (default 1).")
    track_selector: Callable = Property(
        default=None, doc="tracks -> the served track (QoS); default longest_track.")

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        if self.params is None:
            self.params = SystemParams()
        self.alpha = resolve_alpha(self.params, self.alpha)
        self._code = _objective_code(self.objective)
        self._k = self.params.constants()

    def _designed(self, track, uav: UavMovable, target, metric_time):
        """(x, y, v_x, v_y, H, v_z) of ``track`` relative to the UAV at ``target``, M_p⁻¹ and
        the prior's weighted trace α tr_r M_p + (1 − α) tr_v M_p."""
        pred = self.predictor.predict(track.state, timestamp=metric_time)
        ndim = pred.state_vector.shape[0]
        xp, vp, pos_map, vel_map = _split(pred, ndim)
        mp = _sym4_from_stonesoup(pred.covar, pos_map, vel_map)
        info = sym4_inverse(mp)
        p = np.asarray(uav.position, dtype=float).reshape(-1)
        t = np.asarray(target, dtype=float).reshape(-1)
        dt = (metric_time - uav.state.timestamp).total_seconds()
        u = (t - p) / dt
        zo, vzo = (xp[2], vp[2]) if ndim == 6 else (0.0, 0.0)
        prior = self.alpha * (mp.m00 + mp.m11) + (1.0 - self.alpha) * (mp.m22 + mp.m33)
        return ((xp[0] - t[0], xp[1] - t[1], vp[0] - u[0], vp[1] - u[1], t[2] - zo,
                 u[2] - vzo), info, prior)

    def weighted_pcrb(self, track, uav: UavMovable, target, metric_time,
                      power_share: float = 1.0) -> float:
        """α PCRB_r + (1 − α) PCRB_v of ``track`` when the UAV flies to ``target`` and gives
        it the power share ``power_share`` (noise variances divided by it; 0: the prior)."""
        rel, info, prior = self._designed(track, uav, target, metric_time)
        if power_share == 0.0:
            return prior
        k = self._k if power_share == 1.0 else power_constants(self._k, power_share)
        pp, pv = plane_predicted_pcrb(*rel, info, k)
        return self.alpha * pp + (1.0 - self.alpha) * pv

    def best_shares(self, tracks, uav: UavMovable, target, metric_time):
        """The exact allocation (:func:`uavisac.design.objects.allocate`) of the ``tracks``
        (in this order) at ``target``: the shares, array (M,); None when the served track's
        QoS cannot be met there (its least share > 1)."""
        m = len(tracks)
        w = _weights_of(self.weights, tracks)
        s = _served_index(self.track_selector, tracks)
        c = np.zeros((m, 4))
        lam = np.zeros((m, 4))
        lo = np.zeros(m)
        for i, track in enumerate(tracks):
            (x, y, vx, vy, h, vz), info, _ = self._designed(track, uav, target, metric_time)
            j = plane_fisher_information(x, y, vx, vy, h, vz, self._k)
            object_terms(info, j, self.alpha, c, lam, i)
            if i == s:
                lo[i] = qos_share(x, y, h, self._k)
        if lo[s] > 1.0:
            return None
        beta = np.zeros(m)
        allocate(self._code, c, lam, w, lo, m, beta, np.zeros(m))
        return beta

    def objective_value(self, tracks, uav: UavMovable, target, metric_time,
                        power_shares=None) -> float:
        """Σ_k w_k f_k or max_k w_k f_k (one track: w f) when the UAV flies to ``target``
        with the shares ``power_shares`` (track id -> β; None: one track at full power,
        several at :meth:`best_shares`; +inf where the QoS cannot be met)."""
        tracks = ordered_tracks(tracks)
        if not tracks:
            return 0.0
        w = _weights_of(self.weights, tracks)
        if power_shares is not None:
            beta = [_share_of(power_shares, t) for t in tracks]
        elif len(tracks) == 1:
            beta = [1.0]
        else:
            beta = self.best_shares(tracks, uav, target, metric_time)
            if beta is None:
                return math.inf
        vals = [w[i] * self.weighted_pcrb(t, uav, target, metric_time, float(beta[i]))
                for i, t in enumerate(tracks)]
        return sum(vals) if self._code == OBJ_SUM else max(vals)

    def __call__(self, config, tracks, metric_time, *args, **kwargs) -> float:
        total = 0.0
        for actionable, actions in config.items():
            uav = _uav_of(actionable)
            for action in actions:
                total += self.objective_value(tracks, uav, action.target_value, metric_time,
                                              getattr(action, "power_shares", None))
        return -total


def longest_track(tracks):
    """The default track of :class:`UavisacDesignManager` (and its served track with several
    tracks): the one with the most states (ties: the smallest id), i.e. the object the UAV
    has served longest."""
    return min(tracks, key=lambda t: (-len(t), str(t.id)))


#: Policies of :class:`UavisacDesignManager` with several tracks (shares fixed or not).
JOINT_POLICIES = {"proposed": False, "uniform": True}


class UavisacDesignManager(SensorManager):
    """A Stone Soup sensor manager whose ``choose_actions`` solves uavisac's design step
    rather than searching a grid of actions.

    **One track**: the slot's design by any registered plane policy (``uavisac policies``;
    for ``proposed`` the global (P1) solver over the speed disc ∩ QoS disc [∩ climb
    interval]). The prediction by ``predictor`` to ``timestamp`` gives M_p and η = x̆_object −
    p_UAV (the relative position if the UAV hovers); r̂ = x̂_object − p_UAV; the design r̆, H̆
    gives the target p_UAV + η − r̆ at altitude z_object + H̆, returned as one
    :class:`FlyToAction` per platform (one UAV: ``platforms`` holds one
    :class:`UavPlatform`). The previous design warm-starts the next, as in uavisac's closed
    loop, and a policy's own state (the receding-horizon plan) is carried per track.
    ``last_design`` holds the ``design.step.Design`` of the last call.
    (``uniform`` with one track: the plane's ``proposed``, the only share being 1.)

    **Several tracks** (issue 18, at most 16): the joint design of the objects geometry
    (:func:`uavisac.design.objects.solve_objects`, as its ``proposed`` and ``uniform``
    policies call it): the UAV displacement D (every r̆_k = η_k − D), the altitude and the
    power shares β (``uniform``: β = 1/M, the displacement designed), minimising Σ_k w_k f_k
    (``objective = "sum"``) or max_k w_k f_k (``"max"``) with the weights ``weights`` (track
    id -> w_k, default 1), the served track ``track_selector(tracks)`` (default
    :func:`longest_track`) getting its QoS from its own share. The tracks are taken in the
    order of :func:`ordered_tracks`; with 6-D states the altitude is measured from the served
    track's z. ``last_design`` is the :class:`~uavisac.design.objects.ObjectsDesign` (its
    ``value`` is the objective, the reward's negative at the design), the action carries the
    shares (:class:`FlyToAction` ``power_shares``) and ``last_shares`` maps each track id to
    its share (one track: 1.0): pass them to :meth:`UavisacRadar.measure` (``shares``) so
    that each object is measured with its beam's noise.
    """

    predictor: Predictor = Property(default=None, doc="Stone Soup predictor of the tracks.")
    params: SystemParams = Property(default=None, doc="uavisac system parameters.")
    policy: str = Property(default="proposed", doc="A plane policy of uavisac (a name, "
                           "PATH.py:NAME or MODULE:NAME); several tracks: proposed or "
                           "uniform.")
    alpha: float = Property(default=None, doc="Weight α of (P1); default params.alpha.")
    track_selector: Callable = Property(
        default=None, doc="tracks -> the track to design for (one track) or the served track "
                          "(several); default longest_track.")
    objective: str = Property(default="sum", doc="Several tracks: 'sum' or 'max'.")
    weights: Mapping = Property(default=None, doc="Track id -> weight w_k >= 0 (default 1).")

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        if self.params is None:
            self.params = SystemParams()
        from uavisac.design.registry import get_policy
        from uavisac.design.step import work_factory

        self._code = _objective_code(self.objective)
        plane_policy = "proposed" if self.policy == "uniform" else self.policy
        self._spec = get_policy(plane_policy, "plane")
        self._options = self._spec.options_for(self.params)
        self._work = work_factory(self._spec)()
        self.alpha = resolve_alpha(self.params, self.alpha)
        self._x_star = fixed_angle_target(self.params, self.alpha)
        if self.predictor is None:
            raise ParameterError("parameter predictor=None is not allowed; allowed: a Stone "
                                 "Soup predictor (e.g. ExtendedKalmanPredictor("
                                 "transition_model(params)))")
        if self.reward_function is None:
            self.reward_function = WeightedPCRBReward(
                predictor=self.predictor, params=self.params, alpha=self.alpha,
                objective=self.objective, weights=self.weights,
                track_selector=self.track_selector)
        self._prev = {}
        self._state = {}
        self._slot = {}
        self._prev_joint = {}
        self.last_design = None
        self.last_shares = None

    def design(self, track, uav: UavMovable, timestamp: datetime.datetime):
        """(target (x, y, z) m, ``design.step.Design``) of the slot ending at ``timestamp``."""
        k = self.params.constants()
        pred = self.predictor.predict(track.state, timestamp=timestamp)
        ndim = pred.state_vector.shape[0]
        xp, _, pos_map, vel_map = _split(pred, ndim)
        xh, _, _, _ = _split(track.state, ndim)
        info = sym4_inverse(_sym4_from_stonesoup(pred.covar, pos_map, vel_map))
        p = np.asarray(uav.position, dtype=float).reshape(-1)
        zo = xp[2] if ndim == 6 else 0.0
        eta_x, eta_y = xp[0] - p[0], xp[1] - p[1]
        prev_x, prev_y = self._prev.get(track.id, (np.nan, np.nan))
        state = self._state.setdefault(track.id, np.full(self._spec.state_length, np.nan))
        slot = self._slot.get(track.id, 0) + 1
        d = plane_design_step(self._spec, eta_x, eta_y, xh[0] - p[0], xh[1] - p[1],
                              p[2] - zo, info, self.alpha, self._x_star, k, prev_x, prev_y,
                              state=state, options=self._options, slot=slot, work=self._work)
        self._prev[track.id] = (d.x_m, d.y_m)
        self._slot[track.id] = slot
        target = np.array([p[0] + (eta_x - d.x_m), p[1] + (eta_y - d.y_m), zo + d.altitude_m])
        return target, d

    def design_objects(self, tracks, uav: UavMovable, timestamp: datetime.datetime):
        """(target (x, y, z) m, ObjectsDesign, shares (M,)) of the slot ending at
        ``timestamp`` for the ``tracks`` (a list, in this order; 2..16)."""
        fixed = JOINT_POLICIES.get(self.policy)
        m = len(tracks)
        if fixed is None:
            raise ParameterError(f"parameter policy={self.policy!r} is not allowed with {m} "
                                 f"tracks; allowed: {', '.join(JOINT_POLICIES)}")
        if m > MAX_OBJECTS:
            raise ParameterError(f"{m} tracks is not allowed; allowed: 1..{MAX_OBJECTS} "
                                 "(design.objects.MAX_OBJECTS)")
        k = self.params.constants()
        w = _weights_of(self.weights, tracks)
        s = _served_index(self.track_selector, tracks)
        p = np.asarray(uav.position, dtype=float).reshape(-1)
        eta_x, eta_y, xhat, yhat = (np.empty(m) for _ in range(4))
        infos = np.empty((m, 10))
        zo = 0.0
        for i, track in enumerate(tracks):
            pred = self.predictor.predict(track.state, timestamp=timestamp)
            ndim = pred.state_vector.shape[0]
            xp, _, pos_map, vel_map = _split(pred, ndim)
            xh, _, _, _ = _split(track.state, ndim)
            infos[i] = sym4_inverse(_sym4_from_stonesoup(pred.covar, pos_map, vel_map))
            eta_x[i], eta_y[i] = xp[0] - p[0], xp[1] - p[1]
            xhat[i], yhat[i] = xh[0] - p[0], xh[1] - p[1]
            if i == s and ndim == 6:
                zo = xp[2]
        sid = tracks[s].id
        prev_x, prev_y = self._prev_joint.get(sid, (np.nan, np.nan))
        sl = objects_slot_arrays(m, eta_x, eta_y, xhat, yhat, w)
        kk = power_constants(k, 1.0 / m) if fixed else k
        d = solve_objects(p[2] - zo, infos, self.alpha, s, self._code, m, sl,
                          eta_x[s] - prev_x, eta_y[s] - prev_y, kk, fixed)
        shares = np.full(m, 1.0 / m) if fixed else np.array(sl.beta, dtype=float)
        self._prev_joint[sid] = (eta_x[s] - d.dx_m, eta_y[s] - d.dy_m)
        target = np.array([p[0] + d.dx_m, p[1] + d.dy_m, zo + d.altitude_m])
        return target, d, shares

    def choose_actions(self, tracks, timestamp, nchoose=1, **kwargs):
        """``[{platform: [FlyToAction]}]``: the design of the slot ending at ``timestamp``
        (hover when there is no track)."""
        config = {}
        tracks = ordered_tracks(tracks)
        for platform in self.platforms:
            uav = _uav_of(platform)
            (gen,) = uav.actions(timestamp)
            if not tracks:
                config[platform] = [gen.default_action]
                self.last_shares = {}
                continue
            if len(tracks) == 1:
                track = (self.track_selector or longest_track)(tracks)
                target, d = self.design(track, uav, timestamp)
                shares = {track.id: 1.0}
            else:
                target, d, beta = self.design_objects(tracks, uav, timestamp)
                shares = {t.id: float(b) for t, b in zip(tracks, beta, strict=True)}
            self.last_design = d
            self.last_shares = shares
            config[platform] = [FlyToAction(generator=gen, end_time=timestamp,
                                            target_value=StateVector(target),
                                            power_shares=dict(shares))]
        return [config] * nchoose


__all__ = ["JOINT_POLICIES", "UNITS", "FlyToAction", "FlyToActionGenerator", "UavMovable",
           "UavPlatform", "UavisacDesignManager", "UavisacIteratedKalmanUpdater",
           "UavisacKalmanUpdater", "UavisacRadar", "UavisacRadarModel", "WeightedPCRBReward",
           "detection_at_prediction", "from_model_units", "longest_track", "measurement_scale",
           "ordered_tracks", "state_order", "to_model_units", "transition_model",
           "uav_platform"]
