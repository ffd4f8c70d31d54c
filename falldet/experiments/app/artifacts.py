"""What a run leaves on disk besides its tables: strict JSON, skops models, and the stage timings.

Every experiment runner writes through these, so results.json and timings.json are always
strict JSON (NaN and infinities as ``null``) and a saved model loads back only if it holds
the project's own detector types.
"""

from __future__ import annotations

import json
import logging
import math
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from falldet.errors import DatasetError

log = logging.getLogger(__name__)

#: The only types a saved model may contain beyond skops' defaults (see :func:`load_model`).
TRUSTED_MODEL_TYPES: frozenset[str] = frozenset(
    {"falldet.learn.detectors.svm.SVMDetector", "falldet.learn.detectors.ward.WardEffortDetector",
     "falldet.learn.detectors.threshold.ThresholdDetector",
     "falldet.learn.identifier.FaultTypeIdentifier",
     "falldet.learn.ttf.TimeToFallRegressor", "sklearn.ensemble._hist_gradient_boosting.predictor.TreePredictor",
     "falldet.learn.detectors.cnn.CNNDetector", "falldet.learn.detectors.cnn.CNNRegressor",
     "falldet.learn.detectors.support_edge.CapturePointDetector",
     "falldet.learn.detectors.support_edge.EdgeTimeDetector", "falldet.learn.detectors.support_edge.CopEdgeDetector"}
)


class Timings:
    """Named wall-clock stage timings (seconds), in the order the stages ran."""

    def __init__(self) -> None:
        self.stages: dict[str, float] = {}

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        start = time.perf_counter()
        try:
            yield
        finally:
            self.stages[name] = time.perf_counter() - start
            log.info("stage %s: %.2f s", name, self.stages[name])


def to_jsonable(value: Any) -> Any:
    """Plain JSON types: numpy scalars and arrays converted, NaN / inf as None, tuples as lists."""
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return [to_jsonable(v) for v in value.tolist()]
    if isinstance(value, np.bool_ | bool):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating | float):
        return float(value) if math.isfinite(value) else None
    return value


def write_json(obj: Any, path: Path) -> Path:
    """Strict JSON (``allow_nan=False``: a NaN that slipped through is an error, not invalid JSON)."""
    path.write_text(json.dumps(to_jsonable(obj), indent=2, allow_nan=False) + "\n", encoding="utf-8")
    return path


def save_model(model: Any, path: Path) -> Path:
    """Save a fitted detector with skops (no pickle)."""
    import skops.io as sio  # lazily (2 s): a config error should not wait for it

    path.parent.mkdir(parents=True, exist_ok=True)
    sio.dump(model, path)
    return path


def load_model(path: str | Path) -> Any:
    """Load a detector saved by :func:`save_model`, trusting only the project's detector classes.

    skops lists the types it does not trust by default; anything beyond
    :data:`TRUSTED_MODEL_TYPES` (and skops' own defaults: numpy, scikit-learn) is refused.
    """
    import skops.io as sio

    untrusted = sio.get_untrusted_types(file=path)
    unexpected = sorted(set(untrusted) - TRUSTED_MODEL_TYPES)
    if unexpected:
        raise DatasetError(f"{path} holds types that are not trusted: {unexpected}")
    return sio.load(path, trusted=untrusted)


__all__ = ["TRUSTED_MODEL_TYPES", "Timings", "load_model", "save_model", "to_jsonable", "write_json"]
