"""Features of eq. (4) against independent computations (per-body sums, finite differences, statics)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pinocchio as pin
import pytest

from falldet.learn.features import (
    FEATURES_ALL,
    FEATURES_MAIN,
    compute_features,
    feature_relevance,
)
from falldet.robots.model import Robot, center_of_pressure
from falldet.schema import Q_NAMES, V_NAMES

Q0 = np.array([0.0, 0.0, 0.0, 0.05, -0.1, 0.1])
AMPLITUDE = np.array([0.02, 0.01, 0.2, 0.1, 0.2, 0.3])
OMEGA = np.array([1.3, 2.1, 3.0, 2.4, 1.7, 3.3])
PHASE = np.array([0.1, 0.7, 1.3, 2.0, 2.9, 4.1])


@pytest.fixture(scope="module")
def robot() -> Robot:
    return Robot.from_urdf()


def swaying_samples(n: int = 40, seed: int = 0) -> pd.DataFrame:
    """A samples table from smooth q(t) curves with exact rates, cycling through the contact modes."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 0.03
    q = Q0 + AMPLITUDE * np.sin(OMEGA * t[:, None] + PHASE)
    v = AMPLITUDE * OMEGA * np.cos(OMEGA * t[:, None] + PHASE)
    table = {"trajectory_id": 7, "t": t}
    table |= {name: q[:, j] for j, name in enumerate(Q_NAMES)}
    table |= {name: v[:, j] for j, name in enumerate(V_NAMES)}
    mode = np.arange(n) % 4
    f_heel = rng.uniform(0.0, 500.0, n)
    f_toe = rng.uniform(0.0, 500.0, n)
    f_heel[mode == 3] = f_toe[mode == 3] = 0.0
    f_heel[5::8] = f_toe[5::8] = 0.0  # unloaded samples in pivot modes: must not matter there
    f_heel[8::12] = f_toe[8::12] = 0.0  # unloaded flat samples (modes 0): contact point falls back to mid-foot
    table |= {"f_heel_z": f_heel, "f_toe_z": f_toe, "contact_mode": mode}
    table |= {"f_heel_x": 0.0, "f_toe_x": 0.0, "f_ext_x": 0.0, "f_ext_z": 0.0}
    table |= {"tau_ankle": 0.0, "tau_knee": 0.0, "tau_hip": 0.0}
    return pd.DataFrame(table)


def foot_point_world(q: np.ndarray, local_xz: np.ndarray) -> np.ndarray:
    """World (x, z) of a point of the foot: rotation about +y by foot_angle, at (foot_x, foot_z)."""
    th = q[2]
    x = local_xz[0] * np.cos(th) + local_xz[1] * np.sin(th)
    z = -local_xz[0] * np.sin(th) + local_xz[1] * np.cos(th)
    return np.array([q[0] + x, q[1] + z])


def body_coms(robot: Robot, q: np.ndarray) -> np.ndarray:
    """World (x, z) of every body's centre of mass (joint order)."""
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    return np.array([data.oMi[j].act(robot.model.inertias[j].lever)[[0, 2]] for j in range(1, robot.model.njoints)])


def reference_momenta(robot: Robot, q: np.ndarray, v: np.ndarray, point: np.ndarray | None) -> tuple:
    """(CoM, CoM velocity, angular momentum about ``point`` (CoM if None)) from per-body sums.

    L_p = sum_i m_i ((c_i - p) x v_i)_y + I_i w_i, with body CoM velocities by central finite
    differences along v and w_i the sum of the revolute rates from the foot up to body i.
    """
    h = 1e-6
    masses = np.array([robot.model.inertias[j].mass for j in range(1, robot.model.njoints)])
    inertia = np.array([robot.model.inertias[j].inertia[1, 1] for j in range(1, robot.model.njoints)])
    c = body_coms(robot, q)
    vel = (body_coms(robot, q + h * v) - body_coms(robot, q - h * v)) / (2 * h)
    omega = np.array([v[2:j].sum() if j >= 3 else 0.0 for j in range(1, robot.model.njoints)])
    com = masses @ c / masses.sum()
    vcom = masses @ vel / masses.sum()
    p = com if point is None else point
    r = c - p
    ang = float(np.sum(masses * (r[:, 1] * vel[:, 0] - r[:, 0] * vel[:, 1]) + inertia * omega))
    return com, vcom, ang


def test_features_match_independent_mechanics(robot):
    samples = swaying_samples()
    feats = compute_features(samples, robot)
    assert list(feats.index) == list(samples.index)
    assert set(FEATURES_ALL) <= set(feats.columns) and set(FEATURES_MAIN) <= set(feats.columns)
    heel_local, toe_local = np.array([-0.05, 0.0]), np.array([0.216, 0.0])  # from the URDF's comments
    np.testing.assert_allclose(robot.foot_points(), [heel_local, toe_local])
    q_all = samples[list(Q_NAMES)].to_numpy()
    v_all = samples[list(V_NAMES)].to_numpy()
    seen = set()
    for i, row in samples.iterrows():
        q, v = q_all[i], v_all[i]
        heel, toe = foot_point_world(q, heel_local), foot_point_world(q, toe_local)
        fh, ft = row.f_heel_z, row.f_toe_z
        if row.contact_mode == 1:
            point, kind = heel, "heel"
        elif row.contact_mode == 2:
            point, kind = toe, "toe"
        elif row.contact_mode == 0 and fh + ft > 0:
            point, kind = (heel * fh + toe * ft) / (fh + ft), "cop"
        else:
            point, kind = 0.5 * (heel + toe), "mid"
        seen.add(kind)
        com, vcom, l_com = reference_momenta(robot, q, v, None)
        _, _, l_cop = reference_momenta(robot, q, v, point)
        f = feats.loc[i]
        assert f.p_com_x == pytest.approx(com[0], abs=1e-12)
        assert f.p_com_z == pytest.approx(com[1], abs=1e-12)
        assert f.v_com_x == pytest.approx(vcom[0], abs=1e-7)
        assert f.v_com_z == pytest.approx(vcom[1], abs=1e-7)
        assert f.L_com == pytest.approx(l_com, abs=1e-6)
        assert f.L_cop == pytest.approx(l_cop, abs=1e-6)
        assert f.L_cop_minus_L_com == pytest.approx(l_cop - l_com, abs=1e-6)
        assert f.L_sum_signed == pytest.approx((l_cop + l_com) * np.sign(com[0] - 0.5 * (heel[0] + toe[0])), abs=1e-6)
        assert f.toe_minus_com_x == pytest.approx(toe[0] - com[0], abs=1e-12)
        assert f.heel_minus_toe_x == pytest.approx(heel[0] - toe[0], abs=1e-12)
        assert f.heel_minus_toe_z == pytest.approx(heel[1] - toe[1], abs=1e-12)
        assert f.p_contact_x == pytest.approx(point[0], abs=1e-12)
        assert f.p_contact_z == pytest.approx(point[1], abs=1e-12)
        assert f.torso_angle == pytest.approx(q[2:].sum())
    assert seen == {"heel", "toe", "cop", "mid"}
    # Over the sway the angular momentum about the contact point really differs from that about the CoM.
    assert np.abs(feats.L_cop_minus_L_com).max() > 1.0


def test_heel_and_toe_match_robot_frames(robot):
    samples = swaying_samples(6)
    feats = compute_features(samples, robot)
    for i in range(6):
        q = samples.loc[i, list(Q_NAMES)].to_numpy(float)
        np.testing.assert_allclose(feats.loc[i, ["p_heel_x", "p_heel_z"]], robot.frame_xz(q, "heel"), atol=1e-12)
        np.testing.assert_allclose(feats.loc[i, ["p_toe_x", "p_toe_z"]], robot.frame_xz(q, "toe"), atol=1e-12)


def test_static_standing_cop_under_com(robot):
    """At rest, statically consistent ground forces put the CoP under the CoM and L_cop = 0."""
    q = np.array([0.01, 0.0, 0.0, 0.03, -0.05, 0.04])
    com, _ = robot.com(q)
    heel, toe = robot.points_xz(q, ("heel", "toe"))
    weight = robot.mass * robot.gravity
    # f_h + f_t = m g and f_h x_h + f_t x_t = m g x_com (moment balance about the origin).
    f_toe = weight * (com[0] - heel[0]) / (toe[0] - heel[0])
    samples = swaying_samples(1)
    samples[list(Q_NAMES)] = q
    samples[list(V_NAMES)] = 0.0
    samples[["f_heel_z", "f_toe_z", "contact_mode"]] = [weight - f_toe, f_toe, 0]
    f = compute_features(samples, robot).iloc[0]
    assert f.cop_x == pytest.approx(com[0], abs=1e-9)
    assert f.L_cop == pytest.approx(0.0, abs=1e-12) and f.v_com_x == pytest.approx(0.0, abs=1e-12)


def test_center_of_pressure():
    heel = np.array([-0.05, -0.05, -0.05, 0.0, 0.1])
    toe = np.array([0.216, 0.216, 0.216, 0.3, 0.4])
    fh = np.array([100.0, 0.0, 0.0, -5.0, 30.0])
    ft = np.array([300.0, 50.0, 0.0, 10.0, 0.0])
    cop = center_of_pressure(heel, toe, fh, ft)
    loaded = np.isfinite(cop)
    np.testing.assert_array_equal(loaded, [True, True, False, True, True])
    # The vertical forces have no moment about the CoP (a negative, pulling force counts as 0).
    fh_c, ft_c = np.clip(fh, 0, None), np.clip(ft, 0, None)
    moment = fh_c * (heel - cop) + ft_c * (toe - cop)
    np.testing.assert_allclose(moment[loaded], 0.0, atol=1e-12)
    assert cop[1] == pytest.approx(0.216) and cop[3] == pytest.approx(0.3) and cop[4] == pytest.approx(0.1)
    assert np.all((cop[loaded] >= heel[loaded] - 1e-12) & (cop[loaded] <= toe[loaded] + 1e-12))


def test_compute_features_requires_columns(robot):
    with pytest.raises(ValueError, match="f_toe_z"):
        compute_features(swaying_samples(3).drop(columns="f_toe_z"), robot)


def test_feature_relevance_ranks_by_dependence_on_lead_time():
    rng = np.random.default_rng(1)
    rows = []
    for tid, t_fall in enumerate([3.4, 3.9, 4.4, np.nan]):
        t = np.arange(67, 160) * 0.03
        if np.isfinite(t_fall):
            t = t[t < t_fall]
        lead = (t_fall - t) if np.isfinite(t_fall) else np.zeros_like(t)
        rows.append(
            pd.DataFrame(
                {
                    "trajectory_id": tid,
                    "t": t,
                    "exact": np.exp(-2.0 * lead),  # a monotone function of the lead time
                    "noisy": np.cos(lead) + 0.3 * rng.normal(size=t.size),
                    "noise": rng.normal(size=t.size),
                    "constant": 1.0,
                }
            )
        )
    feats = pd.concat(rows, ignore_index=True)
    traj = pd.DataFrame(
        {"trajectory_id": range(4), "fell": [True, True, True, False], "t_fall": [3.4, 3.9, 4.4, np.nan]}
    )
    rel = feature_relevance(feats, traj, ["noise", "constant", "noisy", "exact"])
    assert list(rel["feature"]) == ["exact", "noisy", "noise", "constant"]
    falls = feats[feats.trajectory_id < 3].merge(traj, on="trajectory_id")
    lead = (falls.t_fall - falls.t).to_numpy()
    import dcor

    assert rel.loc[0, "dcor"] == pytest.approx(dcor.distance_correlation(falls.exact.to_numpy(), lead), rel=1e-9)
    assert rel.loc[3, "dcor"] == 0.0 and rel.loc[2, "dcor"] < 0.2
