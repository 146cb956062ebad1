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
  α PCRB_r + (1 − α) PCRB_v (:func:`~uavisac.bounds.plane.plane_predicted_pcrb`);
- :class:`UavisacDesignManager` (a ``SensorManager``): the design step, the global (P1)
  solver over the QoS disc and the speed disc
  (:func:`~uavisac.design.plane_policies.plane_design_step`);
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
from collections.abc import Callable, Sequence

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

from uavisac.bounds.plane import plane_predicted_pcrb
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

    def __init__(self, *args, **kwargs):
        # NonLinearGaussianMeasurement's own __init__ only converts noise_covar; done below
        super(NonLinearGaussianMeasurement, self).__init__(*args, **kwargs)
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
        self._k = self.params.constants()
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
                          rotation_offset=self.rotation_offset)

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
    """Fly to ``target_value`` (x, y, z), m, by the end of the slot (``end_time``)."""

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
    it at the prediction before a Kalman update (module docstring)."""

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

    def model(self, noise_state=None) -> UavisacRadarModel:
        """The measurement model at the platform's current position and velocity, with the
        noise at ``noise_state`` (None: no noise yet)."""
        vel = self.velocity
        return UavisacRadarModel(
            ndim_state=self.ndim_state, mapping=self.position_mapping,
            velocity_mapping=self.velocity_mapping, params=self.params,
            sensor_position=np.asarray(self.position, dtype=float).reshape(-1),
            sensor_velocity=(None if vel is None else np.asarray(vel, dtype=float).reshape(-1)),
            units=self.units,
            noise_state=(None if noise_state is None else getattr(noise_state, "state_vector",
                                                                  noise_state)))

    @property
    def measurement_model(self) -> UavisacRadarModel:
        """The model at the current platform state, without noise (:meth:`model`)."""
        return self.model()

    def measure(self, ground_truths, noise=True, random_state=None, **kwargs):
        """One detection per ground truth (``noise``: True, False or a (4,) array added in the
        model's units, for replaying given noise)."""
        rs = random_state if random_state is not None else self.random_state
        detections = set()
        # a stable order (by state), so that a seed gives the same draws to the same objects
        # whatever the order of iteration of a set of truths
        ordered = sorted(ground_truths, key=lambda t: tuple(
            np.asarray(t.state_vector, dtype=float).ravel()))
        for truth in ordered:
            mm = self.model(truth)
            z = mm.function(truth, noise=False)
            if noise is True:
                z = z + mm.rvs(random_state=rs)
            elif noise is not False and noise is not None:
                z = z + StateVector(np.asarray(noise, dtype=float).reshape(-1))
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


class WeightedPCRBReward(RewardFunction):
    """The (P1) objective as a Stone Soup reward: −Σ_tracks [α PCRB_r + (1 − α) PCRB_v]
    (m², m²/s²) of the slot ending at ``metric_time`` when the UAV flies to the action's
    target, from :func:`uavisac.bounds.plane.plane_predicted_pcrb` (eq. ``formu::PCRB`` in
    the plane, noise at the prediction; Stone Soup maximises rewards).

    For each track: the prediction (M_p, x̆) by ``predictor``, the prior information
    M_p⁻¹, the designed relative state r̆ = x̆_object − p_target, v̆ = v̆_object − (p_target −
    p_UAV)/ΔT, H̆ = z_target − z_object, v̆_z = (z_target − z_UAV)/ΔT.
    """

    predictor: Predictor = Property(doc="Stone Soup predictor of the tracks.")
    params: SystemParams = Property(default=None, doc="uavisac system parameters.")
    alpha: float = Property(default=None, doc="Weight α of (P1); default params.alpha.")

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        if self.params is None:
            self.params = SystemParams()
        self.alpha = resolve_alpha(self.params, self.alpha)

    def weighted_pcrb(self, track, uav: UavMovable, target, metric_time) -> float:
        """α PCRB_r + (1 − α) PCRB_v of ``track`` when the UAV flies to ``target``."""
        k = self.params.constants()
        pred = self.predictor.predict(track.state, timestamp=metric_time)
        ndim = pred.state_vector.shape[0]
        xp, vp, pos_map, vel_map = _split(pred, ndim)
        info = sym4_inverse(_sym4_from_stonesoup(pred.covar, pos_map, vel_map))
        p = np.asarray(uav.position, dtype=float).reshape(-1)
        t = np.asarray(target, dtype=float).reshape(-1)
        dt = (metric_time - uav.state.timestamp).total_seconds()
        u = (t - p) / dt
        zo, vzo = (xp[2], vp[2]) if ndim == 6 else (0.0, 0.0)
        pp, pv = plane_predicted_pcrb(xp[0] - t[0], xp[1] - t[1], vp[0] - u[0], vp[1] - u[1],
                                      t[2] - zo, u[2] - vzo, info, k)
        return self.alpha * pp + (1.0 - self.alpha) * pv

    def __call__(self, config, tracks, metric_time, *args, **kwargs) -> float:
        total = 0.0
        for actionable, actions in config.items():
            uav = _uav_of(actionable)
            for action in actions:
                for track in tracks:
                    total += self.weighted_pcrb(track, uav, action.target_value, metric_time)
        return -total


def longest_track(tracks):
    """The default track of :class:`UavisacDesignManager`: the one with the most states
    (ties: the smallest id), i.e. the object the UAV has served longest."""
    return min(tracks, key=lambda t: (-len(t), str(t.id)))


class UavisacDesignManager(SensorManager):
    """A Stone Soup sensor manager whose ``choose_actions`` solves uavisac's design step
    (the slot's design by any registered plane policy, ``uavisac policies``; for
    ``proposed`` the global (P1) solver over the speed disc ∩ QoS disc [∩ climb interval])
    for one track, rather than searching a grid of actions.

    Each slot, for the track ``track_selector(tracks)`` (default :func:`longest_track`):
    the prediction by ``predictor`` to ``timestamp`` gives M_p and η = x̆_object − p_UAV (the
    relative position if the UAV hovers); r̂ = x̂_object − p_UAV; the design r̆, H̆ gives the
    target p_UAV + η − r̆ at altitude z_object + H̆, returned as one :class:`FlyToAction` per
    platform (one UAV: ``platforms`` holds one :class:`UavPlatform`). The previous design
    warm-starts the next, as in uavisac's closed loop, and a policy's own state (the
    receding-horizon plan) is carried per track. ``last_design`` holds the
    :class:`~uavisac.design.p1_plane.PlaneDesign` of the last call.
    """

    predictor: Predictor = Property(default=None, doc="Stone Soup predictor of the tracks.")
    params: SystemParams = Property(default=None, doc="uavisac system parameters.")
    policy: str = Property(default="proposed", doc="A plane policy of uavisac (a name, "
                           "PATH.py:NAME or MODULE:NAME).")
    alpha: float = Property(default=None, doc="Weight α of (P1); default params.alpha.")
    track_selector: Callable = Property(default=None, doc="tracks -> the track to design for.")

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        if self.params is None:
            self.params = SystemParams()
        from uavisac.design.registry import get_policy
        from uavisac.design.step import work_factory

        self._spec = get_policy(self.policy, "plane")
        self._options = self._spec.options_for(self.params)
        self._work = work_factory(self._spec)()
        self.alpha = resolve_alpha(self.params, self.alpha)
        self._x_star = fixed_angle_target(self.params, self.alpha)
        if self.predictor is None:
            raise ParameterError("parameter predictor=None is not allowed; allowed: a Stone "
                                 "Soup predictor (e.g. ExtendedKalmanPredictor("
                                 "transition_model(params)))")
        if self.reward_function is None:
            self.reward_function = WeightedPCRBReward(predictor=self.predictor,
                                                      params=self.params, alpha=self.alpha)
        self._prev = {}
        self._state = {}
        self._slot = {}
        self.last_design = None

    def design(self, track, uav: UavMovable, timestamp: datetime.datetime):
        """(target (x, y, z) m, PlaneDesign) of the slot ending at ``timestamp``."""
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

    def choose_actions(self, tracks, timestamp, nchoose=1, **kwargs):
        """``[{platform: [FlyToAction]}]``: the design of the slot ending at ``timestamp``
        (hover when there is no track)."""
        config = {}
        tracks = list(tracks)
        for platform in self.platforms:
            uav = _uav_of(platform)
            (gen,) = uav.actions(timestamp)
            if not tracks:
                config[platform] = [gen.default_action]
                continue
            track = (self.track_selector or longest_track)(tracks)
            target, d = self.design(track, uav, timestamp)
            self.last_design = d
            config[platform] = [FlyToAction(generator=gen, end_time=timestamp,
                                            target_value=StateVector(target))]
        return [config] * nchoose


__all__ = ["UNITS", "FlyToAction", "FlyToActionGenerator", "UavMovable", "UavPlatform",
           "UavisacDesignManager", "UavisacIteratedKalmanUpdater", "UavisacKalmanUpdater",
           "UavisacRadar", "UavisacRadarModel", "WeightedPCRBReward", "detection_at_prediction",
           "from_model_units", "longest_track", "measurement_scale", "state_order",
           "to_model_units", "transition_model", "uav_platform"]
