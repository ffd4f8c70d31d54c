"""The model-based rules: the capture point against Pinocchio by hand, declarations on simulated pushes, sklearn."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pinocchio as pin
import pytest
from sklearn.utils.estimator_checks import check_param_validation, parametrize_with_checks

from falldet.learn.chain import ChainInputs, FittedChain
from falldet.learn.config import EvalConfig
from falldet.learn.detectors import CapturePointDetector, CopEdgeDetector, EdgeTimeDetector
from falldet.learn.detectors.support_edge import TAU_CAP
from falldet.learn.features import compute_features
from falldet.learn.metrics.outcomes import outcome_metrics, trajectory_outcomes
from falldet.learn.model_selection.rule_search import rates_by_theta, search_rule_number
from falldet.robots.model import Robot
from falldet.schema import Q_NAMES, V_NAMES, ContactMode
from falldet.sim.scenario import simulate

RULES = [CapturePointDetector(), EdgeTimeDetector(), CopEdgeDetector()]
N_WINDOW = 10


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.from_urdf()


@parametrize_with_checks(RULES)
def test_sklearn_compatible(estimator, check):
    check(estimator)


@pytest.mark.parametrize("estimator", RULES, ids=["capture_point", "edge_time", "cop_edge"])
def test_parameter_constraints_cover_every_parameter(estimator):
    check_param_validation(type(estimator).__name__, estimator)


def hand_capture_point(robot: Robot, samples: pd.DataFrame) -> pd.DataFrame:
    """Per sample, from Pinocchio's CoM and CoM velocity and its heel and toe frames (no feature code): the
    capture point ``x + v / sqrt(g / h)`` (``h`` the CoM's height above the contact point: the rotation
    point, or the force-weighted heel and toe while flat) and its distance past the foot's edge in foot
    lengths."""
    model, data = robot.model, robot.model.createData()
    rows = []
    for _, s in samples.iterrows():
        q, v = s[list(Q_NAMES)].to_numpy(float), s[list(V_NAMES)].to_numpy(float)
        com = pin.centerOfMass(model, data, q, v)
        vcom = data.vcom[0]
        pin.updateFramePlacements(model, data)
        heel = data.oMf[robot.frame_ids["heel"]].translation
        toe = data.oMf[robot.frame_ids["toe"]].translation
        mode = int(s["contact_mode"])
        fh, ft = max(s["f_heel_z"], 0.0), max(s["f_toe_z"], 0.0)
        if mode == ContactMode.HEEL:
            z_contact = heel[2]
        elif mode == ContactMode.TOE:
            z_contact = toe[2]
        elif mode == ContactMode.FLAT and fh + ft > 1e-6:
            z_contact = (fh * heel[2] + ft * toe[2]) / (fh + ft)
        else:
            z_contact = 0.5 * (heel[2] + toe[2])
        xi = com[0] + vcom[0] / np.sqrt(robot.gravity / (com[2] - z_contact))
        length = np.linalg.norm(toe - heel)
        rows.append({"t": s["t"], "xi": xi, "past_edge": max(xi - toe[0], heel[0] - xi) / length})
    return pd.DataFrame(rows)


def pushed(robot: Robot, make_cfg, magnitude: float, t_final: float = 6.0):
    """One abrupt push at 3 s of ``magnitude`` N (forward > 0) on biped4, simulated."""
    cfg = make_cfg(**{"fault.type": "abrupt", "fault.magnitude": magnitude, "fault.onset": 3.0,
                      "sim.t_final": t_final})
    return simulate(cfg, robot)


def test_capture_point_feature_is_pinocchios_com_extrapolated(robot, make_cfg):
    """The feature of a pushed, falling trajectory, sample for sample, against the hand computation."""
    traj = pushed(robot, make_cfg, 800.0)
    assert traj.fell
    samples = traj.samples.assign(trajectory_id=0)
    features = compute_features(samples, robot)
    hand = hand_capture_point(robot, samples)
    rotating = (samples["contact_mode"] == ContactMode.TOE).to_numpy()
    assert rotating.any()  # the sample set covers a foot on its toe, not only flat
    np.testing.assert_allclose(features["xcom_x"], hand["xi"], atol=1e-12, rtol=0)
    np.testing.assert_allclose(features["xcom_past_edge"], hand["past_edge"], atol=1e-12, rtol=0)
    assert hand["past_edge"].max() > 0 > hand["past_edge"].iloc[0]  # inside the foot standing, past it falling


def declaration_time(robot: Robot, samples: pd.DataFrame, margin: float) -> float:
    """The capture-point chain's declaration (NaN: none) with a fixed margin, fed from t = 2 s."""
    model = CapturePointDetector(n_window=N_WINDOW, margin=margin)
    model.fit(np.array([[-0.5] * N_WINDOW, [0.5] * N_WINDOW]), np.array([1, -1]))  # a fixed margin: no tuning
    assert model.margin_ == margin
    chain = FittedChain(ChainInputs(("xcom_past_edge",), robot), model, n_window=N_WINDOW, t_transient=2.0)
    table = chain.inputs.table(samples)
    fed = chain.fed_samples(table, pd.Series({0: 2.0}))
    return float(chain.declarations(fed)["t_declare"].iloc[-1])


@pytest.mark.parametrize("magnitude", [800.0, -700.0], ids=["forward", "backward"])
def test_capture_point_declares_at_the_first_sample_past_the_margin(robot, make_cfg, magnitude):
    traj = pushed(robot, make_cfg, magnitude)
    assert traj.fell
    samples = traj.samples.assign(trajectory_id=0)
    hand = hand_capture_point(robot, samples)
    margin = 0.1
    fed = hand[hand["t"] >= 2.0 - 1e-9].iloc[N_WINDOW - 1:]  # the first full window ends at its 10th sample
    first = fed.loc[fed["past_edge"] > margin, "t"]
    assert len(first)  # the fall takes the capture point past the margin
    assert declaration_time(robot, samples, margin) == pytest.approx(first.iloc[0], abs=1e-12)


def test_capture_point_inside_the_foot_declares_nothing(robot, make_cfg):
    traj = pushed(robot, make_cfg, 300.0)
    assert not traj.fell
    samples = traj.samples.assign(trajectory_id=0)
    hand = hand_capture_point(robot, samples)
    assert hand["past_edge"].max() < 0  # the capture point stays within the foot
    assert np.isnan(declaration_time(robot, samples, 0.0))


def test_tuned_parameters_sit_at_the_safe_training_extreme():
    rng = np.random.default_rng(0)
    safe = rng.uniform(-0.6, -0.2, size=(50, N_WINDOW))
    faulty = rng.uniform(-0.1, 0.4, size=(50, N_WINDOW))
    X, y = np.vstack([safe, faulty]), np.r_[np.ones(50), -np.ones(50)]
    cp = CapturePointDetector(n_window=N_WINDOW).fit(X, y)
    assert cp.margin_ == 0.0  # the safe capture points never leave the foot: the margin is not negative
    assert (cp.decision_function(safe) > 0).all()
    X2 = np.vstack([safe, [[0.0] * (N_WINDOW - 1) + [0.05]], faulty])
    y2 = np.r_[np.ones(51), -np.ones(50)]
    assert CapturePointDetector(n_window=N_WINDOW).fit(X2, y2).margin_ == pytest.approx(0.05)
    cop = CopEdgeDetector(n_window=N_WINDOW, dwell=3).fit(np.abs(X), y)  # distances to the edge, >= 0
    expected = np.abs(safe)[:, -3:].max(axis=1).min()
    assert cop.distance_ == pytest.approx(expected)
    assert (cop.decision_function(np.abs(safe)) > 0).all()


def test_edge_time_is_distance_over_approach_speed():
    """tau = -d / d' for an approaching capture point, 0 past the edge, the cap when receding."""
    period = 0.03
    model = EdgeTimeDetector(n_window=2, bound=0.2, period=period)
    model.fit(np.array([[-0.5, -0.5], [-0.1, 0.1]]), np.array([1, -1]))
    windows = np.array([[-0.30, -0.28], [-0.2, -0.26], [0.0, 0.05], [-0.05, -0.04]])
    tau = np.array([0.28 / (0.02 / period), TAU_CAP, 0.0, 0.04 / (0.01 / period)])
    np.testing.assert_allclose(model.decision_function(windows), tau - 0.2, atol=1e-12)
    assert list(model.predict(windows)) == [1, 1, -1, -1]


# --------------------------------------------------------------------------- the number's search
def synthetic_windows():
    """Windows of ``xcom_past_edge`` of the synthetic pendulum data set (helpers.learning): its capture point."""
    from helpers.learning import make_dataset

    from falldet.learn.evaluation import prepare_windows

    features, trajectories = make_dataset(30, noise=0.0)
    xi = features["p_com_x"] + features["v_com_x"] / np.sqrt(9.81 / 1.0)
    features = features.assign(xcom_past_edge=np.maximum(xi - 0.216, -0.05 - xi) / 0.266)
    windows = prepare_windows(features, trajectories, EvalConfig(), feature_names=("xcom_past_edge",),
                              n_window=N_WINDOW)
    return windows, trajectories


@pytest.mark.parametrize("n_monitor", [1, 3])
def test_rates_by_theta_match_the_outcomes_of_scoring_every_window(n_monitor):
    """The record-interval sums give, at every theta, the rates of declaring and classifying trajectory by
    trajectory (trajectory_outcomes + outcome_metrics, the evaluation's own path)."""
    windows, trajectories = synthetic_windows()
    rule = CapturePointDetector(n_window=N_WINDOW)
    risk = rule.risk(windows.X)
    ids = np.unique(windows.trajectory_id)
    thetas = np.r_[np.quantile(risk, np.linspace(0, 1, 23)), np.unique(risk)[::97]]
    thetas = np.unique(thetas)
    table = rates_by_theta(risk, windows, trajectories, ids, n_monitor, thetas)
    for row in table.itertuples():
        outcomes = trajectory_outcomes(windows, risk > row.theta, trajectories, ids, n_monitor=n_monitor)
        m = outcome_metrics(outcomes)
        assert row.fpr == pytest.approx(m.fpr, nan_ok=True, abs=1e-12)
        assert row.fnr == pytest.approx(m.fnr, nan_ok=True, abs=1e-12)
        assert row.mean_lead_time == pytest.approx(m.mean_lead_time, nan_ok=True, abs=1e-9)
    assert table["fpr"].iloc[0] > 0 and table["fpr"].iloc[-1] == 0  # the sweep spans both ends


def test_search_takes_the_smallest_margin_that_meets_the_bounds():
    windows, trajectories = synthetic_windows()
    ids = np.unique(windows.trajectory_id)
    cfg = EvalConfig(max_fpr=0.0, max_fnr=0.0)
    found = search_rule_number(CapturePointDetector(n_window=N_WINDOW), windows, trajectories, ids, cfg, windows)
    assert found.feasible and found.model.margin_ == found.number >= 0
    outcomes = trajectory_outcomes(windows, found.model.predict(windows.X) == -1, trajectories, ids)
    assert outcome_metrics(outcomes).meets(0.0, 0.0)
    # any smaller margin (the next candidate down) breaks a bound
    smaller = found.table[found.table["number"] < found.number]
    assert not smaller["feasible"].any()
