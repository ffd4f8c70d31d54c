"""What the window detectors share in ``fit``: the safe/faulty target and the window shape of a row.

Both are scikit-learn-style checks (they raise ``ValueError``, as estimators must), used by
:class:`~falldet.learn.detectors.ward.WardEffortDetector` and
:class:`~falldet.learn.detectors.threshold.ThresholdDetector`.
"""

from __future__ import annotations

import numpy as np
from sklearn.utils.multiclass import check_classification_targets, type_of_target


def safe_faulty_target(y: np.ndarray, detector: str) -> tuple[np.ndarray, np.ndarray]:
    """``(classes_, safe mask)`` of a binary target: ``classes_[1]`` is safe (+1 in falldet's labels)."""
    check_classification_targets(y)
    y_type = type_of_target(y, input_name="y", raise_unknown=True)
    if y_type != "binary":
        raise ValueError(f"Only binary classification is supported. The type of the target is {y_type}.")
    classes, y_idx = np.unique(y, return_inverse=True)
    if len(classes) != 2:
        raise ValueError(f"{detector} needs 2 classes (faulty, safe) to know which is safe, got {len(classes)} class")
    return classes, y_idx == 1


def window_shape(n_columns: int, n_window: int | None, detector: str) -> tuple[int, int]:
    """``(samples per window, features per sample)`` of a flattened row; ``n_window=None``: one feature per sample."""
    m = n_columns if n_window is None else n_window
    if m < 2:  # n_window=None on a single column (n_window itself is validated by the parameter constraints)
        raise ValueError(f"{detector} needs windows of at least 2 samples (n_window={n_window!r}, "
                         f"n_features = {n_columns})")
    if n_columns % m:
        raise ValueError(f"n_features = {n_columns} columns are not a whole number of n_window={m} samples")
    return m, n_columns // m
