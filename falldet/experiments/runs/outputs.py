"""What a detection run writes into its directory (:func:`write_outputs`; the layout is in
:mod:`falldet.experiments.runs.pipeline`): results.json and results.md, the predictions, decisions
and TLT-search tables, the figures, and every fold's model with its model card
(:func:`save_models`, :mod:`falldet.experiments.runs.model_card`), plus the lines the run prints.
"""

from __future__ import annotations

from dataclasses import asdict, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pandas as pd

from falldet.experiments.app.artifacts import write_json
from falldet.experiments.app.config import RunConfig
from falldet.experiments.app.registry import BASELINE, MODEL_BASED, SIGNAL_DETECTORS
from falldet.experiments.reports.baselines import BASELINES_NOTE, baseline_line, baselines_block, baselines_markdown
from falldet.experiments.reports.directions import directions_block, directions_markdown, plot_polar
from falldet.experiments.reports.numbers import number
from falldet.experiments.reports.results import plot_decisions, plot_lead_time_histogram, write_results_md
from falldet.experiments.runs.model_card import ModelCard, write_model
from falldet.learn.chain import FittedChain
from falldet.learn.evaluation import Evaluation
from falldet.learn.metrics.bounds import beats, oracle_lead_times
from falldet.learn.metrics.ttf import TTFRun

if TYPE_CHECKING:  # the run's type only: the pipeline imports this module
    from falldet.experiments.runs.pipeline import Run


def fold_chain(run: Run, name: str, ev: Evaluation, model: Any) -> FittedChain:
    """The fitted chain of one fold's ``model`` of detector ``name``: the run's chain front on the evaluated
    windows' inputs, their window, the latch, the sample period and the selection's start."""
    front = run.signal_inputs if name in SIGNAL_DETECTORS else run.inputs
    if front is None:
        raise RuntimeError(f"the run has no chain inputs for {name}")  # start_run makes them: a bug if missing
    e = ev.config
    return FittedChain(replace(front, names=ev.feature_names), model, n_window=ev.n_window, n_monitor=e.n_monitor,
                       period=run.cfg.sim.record_period, t_transient=e.t_transient,
                       incipient_from_onset=e.incipient_from_onset)


def save_models(run: Run, evaluations: dict[str, Evaluation]) -> None:
    """``models/<detector>_fold<k>.skops`` and its card for every fold with a model (its chain checked)."""
    cfg = run.cfg
    for name, ev in evaluations.items():
        for f in ev.folds:
            if f.model is None:
                continue
            card = ModelCard.of(fold_chain(run, name, ev, f.model), detector=name, fold=f.fold, job=cfg.job,
                                training_lead_time=f.training_lead_time, robot=cfg.robot,
                                velocity_cutoff=cfg.sensors.velocity_cutoff, sensor_period=cfg.sensors.period,
                                dataset=run.dataset_dir)
            write_model(f.model, run.run_dir / "models" / f"{name}_fold{f.fold}.skops", card)


def results_dict(run: Run, evaluations: dict[str, Evaluation]) -> dict[str, Any]:
    """results.json's content: the experiment, its data, each detector's folds and summary, the bounds."""
    cfg, trajectories = run.cfg, run.trajectories
    results = {
        "experiment": cfg.job,
        "dataset": str(Path(run.dataset_dir).resolve()),
        "fault_types": list(cfg.fault_types),
        "n_trajectories": int(len(trajectories)),
        "n_fell": int(trajectories["fell"].sum()),
        "detectors": {name: ev.to_dict() for name, ev in evaluations.items()},
        "oracle": honest_bounds(evaluations, run.oracle),
        "svm": asdict(cfg.svm),
        "ward": asdict(cfg.ward),
        "threshold": asdict(cfg.threshold),
    }
    if "cnn" in evaluations:
        results["cnn"] = asdict(cfg.cnn)
    for name in MODEL_BASED:
        if name in evaluations:
            results[name] = asdict(getattr(cfg, name))
    baselines = baselines_block(evaluations, run.oracle)
    if baselines is not None:
        results["baselines"] = baselines
    if BASELINE in evaluations:
        baseline = evaluations[BASELINE].summary.to_dict()
        results["baseline"] = {"detector": BASELINE, "beaten_by": {
            name: beats(ev.summary.to_dict(), baseline) for name, ev in evaluations.items() if name != BASELINE}}
    return results


def write_tables(run_dir: Path, evaluations: dict[str, Evaluation]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """predictions.parquet, decisions.parquet and tlt_search.csv (when a TLT was searched); returns the first two."""
    predictions = pd.concat([ev.predictions for ev in evaluations.values()], ignore_index=True)
    predictions.to_parquet(run_dir / "predictions.parquet", index=False)
    decisions = pd.concat([ev.decisions for ev in evaluations.values()], ignore_index=True)
    decisions.to_parquet(run_dir / "decisions.parquet", index=False)
    searches = [ev.tlt_search.assign(detector=name) for name, ev in evaluations.items() if not ev.tlt_search.empty]
    if searches:
        pd.concat(searches, ignore_index=True).to_csv(run_dir / "tlt_search.csv", index=False)
    return predictions, decisions


def results_notes(cfg: RunConfig, dataset_dir: Path, trajectories: pd.DataFrame) -> str:
    """The paragraph under results.md's title: the data, the folds and how the training lead time was set."""
    e, tlt = cfg.eval, cfg.eval.training_lead_time
    return (
        f"Experiment `{cfg.job}`: fault types {list(cfg.fault_types)}, {len(trajectories)} trajectories "
        f"({int(trajectories['fell'].sum())} fell), {e.n_folds} folds, "
        + (f"training lead time fixed at {tlt} s." if tlt is not None else
           f"training lead time searched on [0, {e.tlt_max}] s in steps of {e.tlt_step} s "
           f"({e.search}), bounds FPR <= {e.max_fpr}, FNR <= {e.max_fnr}.")
        + f"\n\nData set: `{Path(dataset_dir).resolve()}`."
    )


def write_outputs(run: Run, evaluations: dict[str, Evaluation], ttf: TTFRun | None = None,
                  cnn_head: TTFRun | None = None) -> dict[str, Any]:
    """results.json, results.md, predictions / decisions / TLT-search tables, figures and models (and, given
    ``ttf``, the time-to-fall outputs; given ``cnn_head`` too, the CNN time-to-fall head's)."""
    from falldet.experiments.reports.ttf import attach_all, write_cnn_head, write_ttf

    cfg, run_dir = run.cfg, run.run_dir
    results = results_dict(run, evaluations)
    appendix = ""
    if ttf is not None:
        attach_all(evaluations, ttf)
        results["ttf"], appendix = write_ttf(run_dir, evaluations, ttf)
        results["ttf_regressor"] = asdict(cfg.ttf) | {
            "fit_s": [f.fit_s for f in ttf.folds], "n_train_windows": [f.n_train for f in ttf.folds]}
        if cnn_head is not None:
            results["ttf_cnn_head"], head_section = write_cnn_head(run_dir, evaluations, cnn_head, results["ttf"])
            results["ttf_cnn_head_regressor"] = asdict(cfg.cnn) | {
                "fit_s": [f.fit_s for f in cnn_head.folds], "n_train_windows": [f.n_train for f in cnn_head.folds]}
            appendix += "\n" + head_section
    predictions, decisions = write_tables(run_dir, evaluations)
    figures = [plot_decisions(decisions, predictions, run_dir / f"decisions_{name}.png", detector=name,
                              seed=cfg.eval.seed).name for name in evaluations]
    figures.append(plot_lead_time_histogram(predictions, run_dir / "lead_time_histogram.png").name)
    if "azimuth" in run.trajectories.columns:  # a whole 3D robot pushed from several directions
        oracle = oracle_lead_times(run.features, run.trajectories)
        results["directions"] = directions_block(predictions, run.trajectories, run.features, oracle)
        figures.append(plot_polar(predictions, run.trajectories, oracle, run_dir / "lead_polar.png").name)
        appendix = ("## By push direction\n\n" + directions_markdown(results["directions"]) + "\n"
                    + ("\n" + appendix if appendix else ""))
    write_json(results, run_dir / "results.json")
    save_models(run, evaluations)
    write_results_md(
        run_dir / "results.md",
        {cfg.job: {name: [f.to_dict() for f in ev.folds] for name, ev in evaluations.items()}},
        title=f"Fall prediction results: {cfg.job}",
        notes=results_notes(cfg, run.dataset_dir, run.trajectories),
        figures=figures,
        bounds=results,
    )
    if "baselines" in results:
        appendix = ("## Model-based baselines\n\n" + baselines_markdown(results["baselines"]) + "\n\n"
                       + BASELINES_NOTE + "\n" + ("\n" + appendix if appendix else ""))
    if appendix:
        with open(run_dir / "results.md", "a", encoding="utf-8") as md:
            md.write("\n" + appendix)
    return results


def honest_bounds(evaluations: dict[str, Evaluation], oracle: dict[str, Any]) -> dict[str, Any]:
    """The oracle summary with each detector's mean lead as a fraction of the oracle's (fold means)."""
    bound = oracle["mean_lead_time"]
    fraction = {name: ev.summary.mean_lead_time / bound if bound > 0 else float("nan")
                for name, ev in evaluations.items()}
    return oracle | {"lead_fraction": fraction}


def summary_lines(evaluations: dict[str, Evaluation], oracle: dict[str, Any]) -> list[str]:
    """One line per detector (fold-mean FPR, FNR, early-alarm rate, lead time, its fraction of the oracle's, TLT),
    then the oracle's lead time."""
    bound = oracle["mean_lead_time"]
    width = max([10] + [len(name) + 1 for name in evaluations])
    lines = [f"{'detector':<{width}}{'FPR':>8}{'FNR':>8}{'early':>8}{'lead (s)':>10}{'/oracle':>9}{'TLT (s)':>9}"
             "  feasible"]
    for name, ev in evaluations.items():
        s = ev.summary
        lines.append(
            f"{name:<{width}}{s.fpr:>8.3f}{s.fnr:>8.3f}{s.early_alarm_rate:>8.3f}{s.mean_lead_time:>10.3f}"
            f"{s.mean_lead_time / bound:>9.2f}{number(s.training_lead_time, 2):>9}  {'yes' if s.all_feasible else 'no'}"
        )
    lines.append(f"{'oracle':<{width}}{'':>24}{bound:>10.3f}{1.0:>9.2f}   (first sample at or after the onset)")
    line = baseline_line(baselines_block(evaluations, oracle))
    return lines + ([line] if line else [])


__all__ = [
    "fold_chain",
    "honest_bounds",
    "results_dict",
    "results_notes",
    "save_models",
    "summary_lines",
    "write_outputs",
    "write_tables",
]
