"""flexlink_estimation: discretisation and Kalman filters (pure) and the estimator node."""

from flexlink_estimation.kalman.filter import ArmKalmanFilter, FilterConfig, FilterError, continuous_model

__all__ = ["ArmKalmanFilter", "FilterConfig", "FilterError", "continuous_model"]
