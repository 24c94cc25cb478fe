"""The built-in Jacobian estimators, each selectable as `estimator: {type: NAME, ...}`:

    kalman           the paper's Kalman filter (Algorithm 1)
    broyden          Broyden's rank-one update, guarded
    rls              exponentially weighted recursive least squares, bounded or directional forgetting
    adaptive_kalman  Kalman filter with innovation-adapted process noise (Sage-Husa or fading memory)
    robust_kalman    row-wise Kalman filter with Huber / maximum-correntropy weights and gating
    windowed_ls      ridge-regularised least squares over recent increments
    oracle           the true Jacobian (simulation only): the calibrated baseline

Each module's docstring gives its equations, units and knobs; all but the oracle are built on the
estimator kit, uvs_core.estimation.
"""

from uvs_core import hookimpl

from .adaptive_kalman import AdaptiveKalman
from .broyden import Broyden
from .kalman import KalmanJacobian
from .oracle import OracleJacobian
from .rls import RecursiveLeastSquares
from .robust_kalman import RobustKalman
from .windowed_ls import WindowedLeastSquares

ESTIMATORS = (KalmanJacobian, Broyden, RecursiveLeastSquares, AdaptiveKalman, RobustKalman, WindowedLeastSquares,
              OracleJacobian)

__all__ = ["AdaptiveKalman", "Broyden", "ESTIMATORS", "KalmanJacobian", "OracleJacobian", "RecursiveLeastSquares",
           "RobustKalman", "WindowedLeastSquares", "uvs_register_stages"]


@hookimpl
def uvs_register_stages(register):
    for cls in ESTIMATORS:
        register(cls)
