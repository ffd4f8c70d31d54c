"""The private scikit-learn APIs the project relies on, imported in this one place.

scikit-learn keeps private the parameter-constraint machinery and the ``fit`` context
(``sklearn.utils._param_validation``, ``sklearn.base._fit_context``, ``_validate_params``)
that its own estimators use, and a fitted SVC's resolved RBF width (``_gamma``). The
detectors declare their ``_parameter_constraints`` with them, the experiments check a
config's detector settings with the validation ``fit`` runs (without fitting), and the SVM
scores windows with the width. A scikit-learn release that moves any of these breaks here,
and only here.
"""

from __future__ import annotations

from sklearn.base import BaseEstimator
from sklearn.base import _fit_context as fit_context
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


__all__ = ["Interval", "InvalidParameterError", "StrOptions", "fit_context", "svc_gamma", "validate_params"]
