"""The private scikit-learn APIs the project relies on, imported in this one place.

scikit-learn keeps private the parameter-constraint machinery and the ``fit`` context
(``sklearn.utils._param_validation``, ``sklearn.base._fit_context``, ``_validate_params``)
that its own estimators use, a fitted SVC's resolved RBF width (``_gamma``), and a fitted
histogram gradient boosting model's trees (``_predictors``, ``_baseline_prediction``). The
detectors declare their ``_parameter_constraints`` with them, the experiments check a
config's detector settings with the validation ``fit`` runs (without fitting), and the SVM
scores windows with the width; the time-to-fall regressor walks the trees online. A
scikit-learn release that moves any of these breaks here, and only here.
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator
from sklearn.base import _fit_context as fit_context
from sklearn.ensemble import HistGradientBoostingRegressor
from sklearn.svm import SVC
from sklearn.utils._param_validation import Interval, InvalidParameterError, StrOptions


def validate_params(estimator: BaseEstimator) -> None:
    """Check the estimator's parameters against its ``_parameter_constraints`` (what ``fit`` checks first).

    Raises scikit-learn's :class:`InvalidParameterError` (a ValueError) naming the parameter.
    """
    estimator._validate_params()


def svc_gamma(svc: SVC) -> float:
    """The RBF width a fitted SVC used (``"scale"`` and ``"auto"`` resolved)."""
    return float(svc._gamma)


def hgb_trees(model: HistGradientBoostingRegressor) -> tuple[list[np.ndarray], float]:
    """The node arrays of a fitted single-output regressor's trees (fields ``value, feature_idx, num_threshold,
    left, right, is_leaf``; ``x[feature_idx] <= num_threshold`` goes left) and its baseline prediction."""
    nodes = [predictors[0].nodes for predictors in model._predictors]
    return nodes, float(np.asarray(model._baseline_prediction).reshape(-1)[0])


__all__ = ["Interval", "InvalidParameterError", "StrOptions", "fit_context", "hgb_trees", "svc_gamma",
           "validate_params"]
