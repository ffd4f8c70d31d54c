"""Multi-class detection (Section IV): identifier labels and delay, the switching rule offline and streaming,
the per-fold evaluation on synthetic pendulum data (real scikit-learn), and that no test trajectory reaches training."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from helpers.cli import SMALL, run_app, strict_json
from helpers.learning import FEATURES, PERIOD, make_dataset

from falldet.errors import ConfigError
from falldet.learn.config import EvalConfig
from falldet.learn.detectors import SVMDetector, WardEffortDetector
from falldet.learn.detectors.multiclass import MulticlassDetector, MulticlassOnlineDetector, select_features
from falldet.learn.evaluation import prepare_windows
from falldet.learn.identifier import (
    ABRUPT,
    INCIPIENT,
    UNLABELLED,
    FaultTypeIdentifier,
    identification_times,
    identifier_labels,
    identifier_report,
)
from falldet.learn.metrics.outcomes import declaration_index, faulty_from_decision
from falldet.learn.model_selection.splits import split_folds
from falldet.learn.multiclass import MulticlassFeatures, evaluate_multiclass
from falldet.learn.windows import make_windows

N_WINDOW = 4


# --------------------------------------------------------------------------- synthetic sample streams
class LastSample:
    """A stand-in model whose decision value is the window's last sample of its (single) feature."""

    def decision_function(self, X: np.ndarray) -> np.ndarray:
        return np.asarray(X)[:, -1]


STUB = MulticlassDetector(LastSample(), LastSample(), LastSample(), ("id",), ("a",), ("i",))
POOL = ("id", "a", "i")


def stream_windows(streams: dict[str, np.ndarray], onset: float = 0.0) -> tuple:
    """Windows over one trajectory whose per-sample columns are ``id, a, i``, and its trajectories row."""
    n = len(streams["id"])
    t = np.arange(n) * PERIOD
    samples = pd.DataFrame({"trajectory_id": 0, "t": t, **streams})
    traj = pd.DataFrame({"trajectory_id": [0], "fault_type": ["abrupt"], "fell": [True], "t_fall": [t[-1] + 1.0],
                         "onset": [onset], "duration": [0.075]})
    return make_windows(samples, POOL, N_WINDOW), traj, samples[list(POOL)].to_numpy()


def run_online(samples: np.ndarray, n_monitor: int = 1, model: MulticlassDetector = STUB,
               pool: tuple[str, ...] = POOL) -> MulticlassOnlineDetector:
    online = MulticlassOnlineDetector(model, pool, N_WINDOW, n_monitor)
    for x in samples:
        online.update(x)
    return online


def offline_declaration(windows, n_monitor: int = 1, model: MulticlassDetector = STUB) -> int:
    """Sample index of the offline declaration (-1: none)."""
    idx = declaration_index(faulty_from_decision(model.decision_function(windows)), n_monitor)
    return idx + N_WINDOW - 1 if idx >= 0 else -1


def test_switch_latches_and_uses_the_abrupt_detector_only_after_it():
    n = 30
    ident = np.full(n, -1.0)
    ident[12] = 1.0  # one abrupt window, then the identifier goes quiet again
    a = np.full(n, 1.0)
    a[5] = -1.0  # before the switch: ignored (incipient detector in charge)
    a[20] = -1.0  # after the switch: declares, though the identifier says incipient by then
    i = np.full(n, 1.0)
    i[25] = -1.0  # after the switch: ignored
    windows, _, samples = stream_windows({"id": ident, "a": a, "i": i})
    online = run_online(samples)
    assert online.switched and online.switched_at == 12
    assert online.declared and online.declared_at == 20
    assert offline_declaration(windows) == 20
    assert np.array_equal(STUB.switched(windows), np.arange(N_WINDOW - 1, n) >= 12)


def test_incipient_output_by_default():
    n = 30
    i = np.full(n, 1.0)
    i[17] = -1.0
    windows, _, samples = stream_windows({"id": np.full(n, -1.0), "a": np.full(n, -1.0), "i": i})
    online = run_online(samples)
    assert not online.switched and online.declared_at == 17 == offline_declaration(windows)


def test_reset_forgets_switch_and_declaration():
    n = 20
    ident = np.where(np.arange(n) == 8, 1.0, -1.0)
    a = np.where(np.arange(n) >= 10, -1.0, 1.0)
    _, _, samples = stream_windows({"id": ident, "a": a, "i": np.ones(n)})
    online = run_online(samples)
    assert online.declared and online.switched
    online.reset()
    assert not online.declared and not online.switched and online.declared_at is None and online.switched_at is None
    # A quiet identifier now: the same abrupt-detector output no longer counts.
    _, _, quiet = stream_windows({"id": -np.ones(n), "a": a, "i": np.ones(n)})
    for x in quiet:
        assert not online.update(x)
    # Nothing is scored before a full window after reset.
    online.reset()
    for x in samples[: N_WINDOW - 1]:
        online.update(x)
    assert np.isnan(online.last_decision)


def test_late_identification_delays_the_abrupt_declaration():
    """The abrupt detector is faulty from the push (sample 10), the identifier says abrupt only at 14."""
    n = 30
    k = np.arange(n)
    for late in (10, 14):
        windows, traj, samples = stream_windows(
            {"id": np.where(k == late, 1.0, -1.0), "a": np.where(k >= 10, -1.0, 1.0), "i": np.ones(n)},
            onset=10 * PERIOD - 0.01)
        online = run_online(samples)
        assert online.declared_at == late == offline_declaration(windows)
        report = identifier_report(windows, STUB.identifier.decision_function(select_features(windows, ("id",)).X),
                                   traj, PERIOD)
        assert report["delay_max_samples"] == late - 10 + 1
        assert report["delay_mean_s"] == pytest.approx(late * PERIOD - (10 * PERIOD - 0.01))


def test_monitor_run_straddles_the_switch():
    n = 30
    k = np.arange(n)
    # Incipient faulty at 10-11, switch at 12, abrupt faulty at 12-13: a run of 4 with n_monitor 4.
    streams = {"id": np.where(k == 12, 1.0, -1.0), "a": np.where((k >= 12) & (k <= 13), -1.0, 1.0),
               "i": np.where((k >= 10) & (k <= 11), -1.0, 1.0)}
    windows, _, samples = stream_windows(streams)
    assert run_online(samples, n_monitor=4).declared_at == 13 == offline_declaration(windows, 4)
    assert not run_online(samples, n_monitor=5).declared and offline_declaration(windows, 5) == -1


def test_delay_accounting_and_labels():
    """Labels around the push; delay in s and samples from the first sample after the onset."""
    n = 40
    onset = 15 * PERIOD - 0.005  # just before sample 15
    windows, traj, _ = stream_windows({"id": np.where(np.arange(n) == 17, 1.0, -1.0), "a": np.ones(n),
                                       "i": np.ones(n)}, onset=onset)
    labels = identifier_labels(windows, traj)
    t0, t1 = windows.t_start, windows.t_end
    assert np.array_equal(labels == ABRUPT, (t1 > onset) & (t0 < onset + 0.075))
    assert np.array_equal(labels == UNLABELLED, t0 >= onset + 0.075)
    assert (labels[t1 <= onset] == INCIPIENT).all()
    decision = select_features(windows, ("id",)).X[:, -1]
    report = identifier_report(windows, decision, traj, PERIOD)
    assert report["delay_mean_samples"] == 3  # samples 15, 16, 17
    assert report["delay_max_s"] == pytest.approx(17 * PERIOD - onset)
    assert report["n_abrupt_identified"] == 1 and report["n_abrupt_early"] == 0
    assert identification_times(windows, decision).loc[0] == pytest.approx(17 * PERIOD)
    early = identifier_report(windows, np.where(t1 < onset, 1.0, -1.0), traj, PERIOD)
    assert early["n_abrupt_early"] == 1 and early["n_abrupt_identified"] == 0


def test_online_rejects_features_outside_the_pool():
    with pytest.raises(ConfigError, match="not in the feature pool"):
        MulticlassOnlineDetector(STUB, ("id", "a"), N_WINDOW)


# --------------------------------------------------------------------------- real models on synthetic data
CFG = EvalConfig(n_folds=3, tlt_step=0.3)
MC_FEATURES = MulticlassFeatures(identifier=("v_com_x", "p_com_x"), abrupt=FEATURES, incipient=FEATURES[:3])


@pytest.fixture(scope="module")
def data():
    feats, traj = make_dataset(18, fault_types=("abrupt", "incipient"), seed=5)
    windows = prepare_windows(feats, traj, CFG, feature_names=FEATURES, n_window=10)
    return windows, traj, split_folds(traj, CFG.n_folds, seed=CFG.seed)


def evaluate(windows, traj, folds, detector):
    return evaluate_multiclass("mc", detector, FaultTypeIdentifier(10), windows, traj, CFG, folds[:1], MC_FEATURES,
                               period=PERIOD)


@pytest.fixture(scope="module")
def evaluated(data):
    windows, traj, folds = data
    return {name: evaluate(windows, traj, folds, det) for name, det in
            (("svm", SVMDetector(C=10.0)), ("ward", WardEffortDetector(10, random_state=0)))}


def test_identifier_tells_pushes_apart(data):
    windows, traj, folds = data
    w = select_features(windows, MC_FEATURES.identifier)
    train = w.for_trajectories(folds[0].train)
    y = identifier_labels(train, traj)
    ident = FaultTypeIdentifier(10).fit(train.X[y != UNLABELLED], y[y != UNLABELLED])
    test = w.for_trajectories(folds[0].test)
    report = identifier_report(test, ident.decision_function(test.X), traj, PERIOD)
    assert report["accuracy"] > 0.9
    assert report["n_abrupt_identified"] >= 0.8 * report["n_abrupt"] and report["delay_max_samples"] <= 3
    z = test.X[:50]
    online = ident.online_scorer()
    np.testing.assert_allclose([online(x.reshape(10, -1)) for x in z], ident.decision_function(z), atol=1e-9)


@pytest.mark.parametrize("name", ["svm", "ward"])
def test_evaluation_structure(evaluated, name):
    ev = evaluated[name]
    fold = ev.folds[0]
    entry = fold.to_dict()
    assert {"fold", "training_lead_time", "fpr", "fnr", "mean_lead_time", "training_lead_time_abrupt",
            "training_lead_time_incipient", "identifier"} <= set(entry)
    assert entry["training_lead_time"] == entry["training_lead_time_incipient"]
    assert fold.composite.abrupt.n_features_in_ == 10 * len(MC_FEATURES.abrupt)
    assert fold.composite.incipient.n_features_in_ == 10 * len(MC_FEATURES.incipient)
    assert len(ev.predictions) == len(fold.outcomes) and set(ev.to_dict()) == {"folds", "summary", "config"}


@pytest.mark.parametrize("name", ["svm", "ward"])
def test_online_composite_matches_offline_on_full_trajectories(data, evaluated, name):
    windows, traj, folds = data
    model = evaluated[name].folds[0].composite
    pool = windows.feature_names
    online = MulticlassOnlineDetector(model, pool, 10)
    n_declared = n_switched = 0
    for tid in folds[0].test:
        w = windows.for_trajectories([tid])
        samples = np.r_[w.X[0].reshape(10, -1), w.X[1:, -len(pool):]]
        online.reset()
        flags = [online.update(x) for x in samples]
        decision = model.decision_function(w)
        idx = declaration_index(faulty_from_decision(decision), 1)
        sw = np.flatnonzero(model.switched(w))
        assert online.switched_at == (sw[0] + 9 if sw.size else None)
        assert online.declared_at == (idx + 9 if idx >= 0 else None)
        assert not any(flags[: (idx + 9 if idx >= 0 else len(flags))])
        n_declared += idx >= 0
        n_switched += bool(sw.size)
    assert n_declared > 0 and n_switched > 0


@pytest.mark.parametrize("name,detector", [("svm", SVMDetector(C=10.0)), ("ward", WardEffortDetector(10))])
def test_no_test_trajectory_reaches_training(data, evaluated, name, detector):
    """Test windows replaced by noise: the identifier, both detectors and their TLTs are the same."""
    windows, traj, folds = data
    test_rows = windows.mask(folds[0].test)
    noisy_x = windows.X.copy()
    noisy_x[test_rows] = np.random.default_rng(0).normal(size=(test_rows.sum(), windows.X.shape[1]))
    noisy = type(windows)(noisy_x, windows.trajectory_id, windows.t_start, windows.t_end, windows.feature_names,
                          windows.n_window)
    ref, new = evaluated[name].folds[0], evaluate(noisy, traj, folds, detector).folds[0]
    assert (new.tlt_abrupt, new.tlt_incipient) == (ref.tlt_abrupt, ref.tlt_incipient)
    assert new.identifier_val == ref.identifier_val
    probe = windows.for_trajectories(folds[0].train)
    for part, names in (("identifier", MC_FEATURES.identifier), ("abrupt", MC_FEATURES.abrupt),
                        ("incipient", MC_FEATURES.incipient)):
        x = select_features(probe, names).X
        np.testing.assert_array_equal(getattr(new.composite, part).decision_function(x),
                                      getattr(ref.composite, part).decision_function(x))
    assert not np.array_equal(new.decisions["decision"], ref.decisions["decision"])  # the noise did reach the test


# --------------------------------------------------------------------------- the CLI, on real simulator data
def test_cli_multiclass_with_feature_selection(shared_datasets, tmp_path):
    """``+experiment=multiclass features=sfs`` on the session's shared small real data set (40 + 40 trajectories)."""
    args = ["+experiment=multiclass", "features=sfs", *SMALL, f"dataset.root={shared_datasets}",
            "features.sfs.max_trajectories=12", "features.sfs.n_abrupt=2", "features.sfs.n_incipient=1",
            "features.sfs.n_splits=2",
            "features.sfs.candidates=[p_com_x,v_com_x,toe_minus_com_x,L_com,knee]",
            f"features.sfs.cache_dir={tmp_path / 'sfs'}"]
    result = run_app(tmp_path, *args)
    assert result.returncode == 0, result.stderr[-3000:]
    run_dir = next((tmp_path / "outputs" / "multiclass").iterdir())
    r = strict_json(run_dir / "results.json")
    assert set(r["detectors"]) == {"svm", "ward", "threshold", "capture_point", "edge_time", "cop_edge",
                                   "multiclass-svm", "multiclass-ward"}  # the rules run binary only
    for entry in r["detectors"].values():
        assert [f["fold"] for f in entry["folds"]] == [1, 2]
        for fold in entry["folds"]:
            assert {"fold", "training_lead_time", "fpr", "fnr", "mean_lead_time", "n_fall", "n_safe"} <= set(fold)
    for fold in r["detectors"]["multiclass-svm"]["folds"]:
        assert len(fold["features"]["abrupt"]) == 2 and len(fold["features"]["incipient"]) == 1
        assert fold["features"]["abrupt"] == r["multiclass"]["features"][str(fold["fold"])]["abrupt"]
    ident = r["identifier"]["multiclass-svm"]
    assert 0.5 < ident["test_accuracy"] <= 1 and ident["delay_max_samples"] >= 1
    assert len(list((tmp_path / "sfs").glob("*.json"))) == 4  # 2 folds x 2 fault types, saved for reuse
    md = (run_dir / "results.md").read_text()
    assert "Table IV" in md and "Table V" in md and "Table III" in md
    assert len(list((run_dir / "models").glob("multiclass-*_fold*_*.skops"))) == 12
    assert "multiclass-svm identifier: test accuracy" in result.stdout


def test_features_group_keeps_the_defaults(compose_config):
    """The ``features`` config group: default everywhere, ``features=sfs`` only switches the selection on."""
    from omegaconf import OmegaConf

    from falldet.learn.features import FEATURES_MAIN

    for experiment in ("abrupt", "incipient", "both", "multiclass"):
        cfg = OmegaConf.to_object(compose_config(f"+experiment={experiment}"))
        assert tuple(cfg.features.names) == FEATURES_MAIN and cfg.features.n_window == 10
        assert cfg.features.selection == "none" and cfg.job == experiment
    sfs = OmegaConf.to_object(compose_config("+experiment=multiclass", "features=sfs"))
    assert sfs.features.selection == "sfs" and tuple(sfs.features.names) == FEATURES_MAIN
    assert (sfs.features.sfs.n_abrupt, sfs.features.sfs.n_incipient) == (6, 4)
