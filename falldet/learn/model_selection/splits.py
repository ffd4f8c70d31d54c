"""Stratified folds over trajectories, each with a train / validation / test split (Section II.D).

Splits are by trajectory, never by window: the windows of one trajectory overlap, so
splitting them would leak the test set into training. Stratified by outcome (and fault
type where mixed: abrupt, incipient and intermittent are separate strata), seeded: the same
seed gives the same folds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from sklearn.model_selection import StratifiedKFold, train_test_split


@dataclass(frozen=True)
class FoldSplit:
    """Trajectory ids of one fold's train / validation / test sets."""

    fold: int
    train: np.ndarray
    val: np.ndarray
    test: np.ndarray


def stratification_key(trajectories: pd.DataFrame) -> np.ndarray:
    """Outcome (fell), combined with the fault type when the data set mixes fault types."""
    key = trajectories["fell"].astype(bool).map({True: "fall", False: "safe"}).astype(str)
    if trajectories["fault_type"].nunique() > 1:
        key = trajectories["fault_type"].astype(str) + "_" + key
    return key.to_numpy()


def split_folds(
    trajectories: pd.DataFrame, n_folds: int = 5, *, val_fraction: float = 0.25, seed: int = 0
) -> list[FoldSplit]:
    """Stratified K folds over trajectories; each fold's rest is split train/val (stratified, seeded).

    ``val_fraction`` of the non-test trajectories go to validation (0.25 of 80 % = 20 %:
    a 60/20/20 split with 5 folds).
    """
    ids = trajectories["trajectory_id"].to_numpy()
    key = stratification_key(trajectories)
    skf = StratifiedKFold(n_splits=n_folds, shuffle=True, random_state=seed)
    folds = []
    for k, (rest, test) in enumerate(skf.split(ids, key)):
        train, val = train_test_split(
            ids[rest], test_size=val_fraction, stratify=key[rest], random_state=seed + 1000 * (k + 1)
        )
        folds.append(FoldSplit(fold=k + 1, train=np.sort(train), val=np.sort(val), test=np.sort(ids[test])))
    return folds


__all__ = ["FoldSplit", "split_folds", "stratification_key"]
