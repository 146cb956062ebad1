"""State estimation (paper Sec. II-A): the extended Kalman filter of the relative state."""

from uavisac.estimation.ekf import ExtendedKalmanFilter, ekf_predict, ekf_update

__all__ = ["ExtendedKalmanFilter", "ekf_predict", "ekf_update"]
