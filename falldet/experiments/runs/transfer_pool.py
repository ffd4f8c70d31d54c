"""Pooled training for ``+experiment=transfer``: several robots' data sets as one training robot, in common units.

``transfer.mode=pooled`` trains on the pool of every robot of ``transfer.train_robots`` and tests on each
robot of ``transfer.test_robots`` outside it; ``transfer.mode=hold_out`` holds out each test robot in turn,
training on the other train robots (``train_robots`` = ``test_robots`` = the five packaged robots: each
robot tested by detectors that never saw it).

A pool's samples are its members' *dimensionless* features (each over its own robot's scales,
:mod:`falldet.learn.scaling`), so its scale is 1 in every unit and the robot tested against it is read
dimensionless too: a pool runs with ``transfer.scalings=[dimensionless]`` only. Its trajectories are
the members', their ids offset by :data:`ID_STRIDE` per member; its fold k is the union of the
members' fold k parts (each member's folds are its in-domain ones), so every member's test part stays
unseen by its fold's model.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from falldet.learn.metrics.bounds import oracle_lead_times, oracle_summary
from falldet.learn.model_selection.splits import FoldSplit
from falldet.learn.scaling import RobotScale, dimensionless

#: Trajectory-id offset between the members of a pool (a member's ids stay below it).
ID_STRIDE = 10_000_000
#: The scale of a pool's features: already dimensionless.
UNIT_SCALE = RobotScale(length=1.0, mass=1.0, gravity=1.0)


def pool_name(members: list[str]) -> str:
    """``pool(a+b+c)``: the pool's name in the tables."""
    return f"pool({'+'.join(members)})"


def pooled_tables(members: list) -> tuple[pd.DataFrame, pd.DataFrame, list[FoldSplit]]:
    """``(trajectories, dimensionless features, folds)`` of the members (RobotData) as one data set."""
    trajectories, features, offsets = [], [], []
    for i, robot in enumerate(members):
        offset = (i + 1) * ID_STRIDE
        if len(robot.trajectories) and int(robot.trajectories["trajectory_id"].max()) >= ID_STRIDE:
            raise ValueError(f"{robot.name}: trajectory ids reach {ID_STRIDE}, the pool's offset")
        trajectories.append(robot.trajectories.assign(trajectory_id=robot.trajectories["trajectory_id"] + offset))
        scaled = dimensionless(robot.raw, robot.scale)
        features.append(scaled.assign(trajectory_id=scaled["trajectory_id"] + offset))
        offsets.append(offset)
    by_fold = [{split.fold: split for split in robot.folds} for robot in members]
    folds = []
    for fold in sorted(set.intersection(*(set(splits) for splits in by_fold))):
        parts = [(splits[fold], offset) for splits, offset in zip(by_fold, offsets, strict=True)]
        folds.append(FoldSplit(fold, *(np.concatenate([getattr(split, kind) + offset for split, offset in parts])
                                       for kind in ("train", "val", "test"))))
    return pd.concat(trajectories, ignore_index=True), pd.concat(features, ignore_index=True), folds


def make_pool(members: list, robot_data: type):
    """The pool of ``members`` (RobotData) as a RobotData of its own (``robot_data``: the class), its config the
    first member's (every setting but the robot's is shared), its oracle over the pooled folds."""
    trajectories, features, folds = pooled_tables(members)
    oracle = oracle_summary(oracle_lead_times(features, trajectories), folds)
    first = members[0]
    return robot_data(pool_name([m.name for m in members]), first.cfg, first.dataset_dir, trajectories, features,
                      folds, oracle, UNIT_SCALE, members=tuple(m.name for m in members))


__all__ = ["ID_STRIDE", "UNIT_SCALE", "make_pool", "pool_name", "pooled_tables"]
