"""The model-based rules' number search: the one-pass record sums against scoring every candidate, from a run.

    python benchmarks/bench_rule_search.py RUN_DIR [--rule capture_point] [--fold 1] [--repeats 3] [--every 1]

Reads the run's data set (results.json), computes the rule's feature windows as the run did (ideal sensing),
and on the fold's train + validation trajectories times :func:`~falldet.learn.model_selection.rule_search.
search_rule_number` (every candidate at once) against the direct way: for each candidate number, score every
window and classify every trajectory (``trajectory_outcomes`` + ``outcome_metrics``), then take the smallest
feasible number. Checks that both choose the same number and that the fold's saved model has it, and prints
median wall times and their ratio. ``--every K`` scores only every K-th candidate the direct way (its time
then scaled by K) for a quick look.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from falldet.data.store import read_dataset
from falldet.experiments.app.artifacts import load_model
from falldet.experiments.app.registry import DETECTOR_CLASSES
from falldet.learn.config import EvalConfig
from falldet.learn.evaluation import prepare_windows
from falldet.learn.features import compute_features
from falldet.learn.metrics.outcomes import outcome_metrics, trajectory_outcomes
from falldet.learn.model_selection.rule_search import search_rule_number
from falldet.learn.model_selection.splits import split_folds


def direct(rule, windows, trajectories, ids, cfg, candidates, every: int) -> tuple[float | None, int]:
    """The smallest feasible number by scoring each candidate: (number or None, candidates scored)."""
    risk = rule.risk(windows.X)
    scored = 0
    for theta in candidates[::every]:
        scored += 1
        outcomes = trajectory_outcomes(windows, risk > theta, trajectories, ids, n_monitor=cfg.n_monitor)
        if outcome_metrics(outcomes).meets(cfg.max_fpr, cfg.max_fnr):
            return rule.number_of(float(theta)), scored
    return None, scored


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--rule", default="capture_point")
    parser.add_argument("--fold", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--every", type=int, default=1)
    args = parser.parse_args()
    results = json.loads((args.run_dir / "results.json").read_text())
    settings = dict(results["detectors"][args.rule]["config"])
    names, n_window = settings.pop("features"), settings.pop("n_window")
    cfg = EvalConfig(**settings)
    trajectories, samples = read_dataset(Path(results["dataset"]))
    trajectories = trajectories[trajectories["fault_type"].isin(results["fault_types"])].reset_index(drop=True)
    windows = prepare_windows(compute_features(samples), trajectories, cfg, feature_names=names, n_window=n_window)
    split = next(s for s in split_folds(trajectories, cfg.n_folds, val_fraction=cfg.val_fraction, seed=cfg.seed)
                 if s.fold == args.fold)
    ids = np.concatenate([split.train, split.val])
    evaluation = windows.for_trajectories(ids)
    rule = DETECTOR_CLASSES[args.rule](n_window=n_window)
    one_pass, found = [], None
    for _ in range(args.repeats):
        start = time.perf_counter()
        found = search_rule_number(rule, evaluation, trajectories, ids, cfg, windows.for_trajectories(split.train))
        one_pass.append(time.perf_counter() - start)
    candidates = found.table["theta"].to_numpy()
    start = time.perf_counter()
    number, scored = direct(rule, evaluation, trajectories, ids, cfg, candidates, args.every)
    direct_s = (time.perf_counter() - start) * args.every
    saved = load_model(args.run_dir / "models" / f"{args.rule}_fold{args.fold}.skops")
    print(f"{args.rule}, fold {args.fold}: {len(ids)} trajectories, {len(evaluation)} windows, "
          f"{len(candidates)} candidate numbers")
    print("| method | candidates scored | wall (s) | number chosen |")
    print("|---|---|---|---|")
    print(f"| one pass over the records (median of {args.repeats}) | {len(candidates)} | "
          f"{float(np.median(one_pass)):.3f} | {found.number:.6f} |")
    print(f"| scoring each candidate, smallest feasible first (x{args.every}) | {scored} | {direct_s:.3f} | "
          f"{number if number is None else f'{number:.6f}'} |")
    whole = direct_s / scored * len(candidates)
    print(f"| scoring every candidate (the whole curve the fallback and the trade-off need; extrapolated) | "
          f"{len(candidates)} | {whole:.1f} | |")
    print(f"ratio: {direct_s / float(np.median(one_pass)):.0f}x to the first feasible, "
          f"{whole / float(np.median(one_pass)):.0f}x for the whole curve; the run's saved model: "
          f"{getattr(saved, rule.parameter):.6f}")
    if args.every == 1 and found.feasible and number != found.number:
        raise SystemExit("the two searches disagree")


if __name__ == "__main__":
    main()
