"""The built-in Jacobian estimators, each selectable as `estimator: {type: NAME, ...}`:

    kalman           the paper's Kalman filter (Algorithm 1)
    broyden          Broyden's rank-one update, guarded
    rls              exponentially weighted recursive least squares, bounded or directional forgetting
    adaptive_kalman  Kalman filter with innovation-adapted process noise (Sage-Husa or fading memory)
    robust_kalman    row-wise Kalman filter with Huber / maximum-correntropy weights and gating
    windowed_ls      ridge-regularised least squares over recent increments
    oracle           the true Jacobian (simulation only): the calibrated baseline
    tracking_kalman  Kalman filter of J and the moving target's image velocity together
    dynamic_broyden  Broyden's update with the target's image velocity estimated beside J
    tracking_oracle  the true Jacobian and the true target image velocity (simulation only)

Each module's docstring gives its equations, units and knobs; all but the oracle are built on the
estimator kit, uvs_core.estimation.
"""

from uvs_core import hookimpl

from .adaptive_kalman import AdaptiveKalman
from .broyden import Broyden
from .dynamic_broyden import DynamicBroyden
from .kalman import KalmanJacobian
from .oracle import OracleJacobian
from .rls import RecursiveLeastSquares
from .robust_kalman import RobustKalman
from .tracking_kalman import TrackingKalman
from .tracking_oracle import TrackingOracle
from .windowed_ls import WindowedLeastSquares

ESTIMATORS = (KalmanJacobian, Broyden, RecursiveLeastSquares, AdaptiveKalman, RobustKalman, WindowedLeastSquares,
              OracleJacobian, TrackingKalman, DynamicBroyden, TrackingOracle)

__all__ = ["AdaptiveKalman", "Broyden", "DynamicBroyden", "ESTIMATORS", "KalmanJacobian", "OracleJacobian",
           "RecursiveLeastSquares", "RobustKalman", "TrackingKalman", "TrackingOracle", "WindowedLeastSquares",
           "uvs_register_stages"]


@hookimpl
def uvs_register_stages(register):
    for cls in ESTIMATORS:
        register(cls)
