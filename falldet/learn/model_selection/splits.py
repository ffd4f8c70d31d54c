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

from falldet.errors import ConfigError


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
    a 60/20/20 split with 5 folds). Too few trajectories of a stratum for the folds is a ConfigError
    naming ``eval.n_folds`` and the counts.
    """
    ids = trajectories["trajectory_id"].to_numpy()
    key = stratification_key(trajectories)
    skf = StratifiedKFold(n_splits=n_folds, shuffle=True, random_state=seed)
    folds = []
    try:
        for k, (rest, test) in enumerate(skf.split(ids, key)):
            train, val = train_test_split(
                ids[rest], test_size=val_fraction, stratify=key[rest], random_state=seed + 1000 * (k + 1)
            )
            folds.append(FoldSplit(fold=k + 1, train=np.sort(train), val=np.sort(val), test=np.sort(ids[test])))
    except ValueError as exc:  # scikit-learn's: a class with too few members for the folds or the split
        raise ConfigError(too_few_message(trajectories, n_folds, val_fraction)) from exc
    return folds


def min_per_stratum(n_strata: int, n_folds: int, val_fraction: float) -> int:
    """The fewest trajectories per stratum (each of ``n_strata`` as many) that :func:`split_folds` can split."""
    for count in range(max(n_folds, 2), 100 * n_folds):
        key = np.repeat(np.arange(n_strata), count)
        try:
            for rest, _ in StratifiedKFold(n_splits=n_folds).split(key, key):
                train_test_split(rest, test_size=val_fraction, stratify=key[rest], random_state=0)
        except ValueError:
            continue
        return count
    return 100 * n_folds


def too_few_message(trajectories: pd.DataFrame, n_folds: int, val_fraction: float) -> str:
    """Why ``n_folds`` folds (each with a train/validation split) do not fit these trajectories, and the fix."""
    counts = pd.Series(stratification_key(trajectories)).value_counts().sort_index()
    has = ", ".join(f"{int(n)} {name.replace('_', ' ').replace('fall', 'falling')}" for name, n in counts.items())
    need = min_per_stratum(max(len(counts), 2), n_folds, val_fraction)
    return (f"eval.n_folds={n_folds} needs at least {need} falling and {need} safe trajectories of each fault type "
            f"(a test set per fold, the rest split {1 - val_fraction:g}/{val_fraction:g} into training and "
            f"validation by eval.val_fraction); the data set has {has}: lower eval.n_folds or raise "
            "dataset.n_per_fault")


__all__ = ["FoldSplit", "split_folds", "min_per_stratum", "stratification_key", "too_few_message"]
