"""The planar reductions of example-robot-data's humanoids (falldet/robots/reduce/reduction.py), against "
                                                            "Pinocchio on the 3D model.

Every check compares the checked-in reduced URDF, loaded as falldet loads a robot, with Pinocchio's own
quantities on the 3D model in its standing posture (total mass, centre of mass, subtree masses and CoMs),
never with the reduction's sums; and the checked-in files with a fresh reduction, so they cannot go stale.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from falldet.errors import ConfigError
from falldet.robots.model import Robot
from falldet.robots.reduce.humanoids import HUMANOIDS, Standing, humanoid_spec, standing
from falldet.robots.reduce.reduction import REDUCED_DIR, reduce_humanoid
from falldet.robots.reduce.urdf_writer import urdf_text

NAMES = sorted(HUMANOIDS)
#: Total masses (kg) of the 3D models with a free-flyer root, read off by hand from Pinocchio 4.1 at the neutral
#: pose; issue 17 states 93.3, 33.3, 28.4 and 40.5 (its iCub figure is 28.347 rounded up).
HAND_MASSES = {"talos": 93.336, "g1": 33.341, "icub": 28.347, "romeo": 40.529}


@pytest.fixture(scope="module", params=NAMES)
def pair(request: pytest.FixtureRequest) -> tuple[Standing, Robot]:
    """The 3D model standing, and the checked-in reduced URDF loaded by falldet."""
    return standing(HUMANOIDS[request.param]), Robot.from_urdf(REDUCED_DIR / f"{request.param}.urdf")


def reduced_at_zero(robot: Robot) -> tuple[np.ndarray, pin.Data]:
    q = np.zeros(robot.model.nq)
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    pin.updateFramePlacements(robot.model, data)
    return q, data


def test_total_mass_equals_the_3d_models(pair: tuple[Standing, Robot]) -> None:
    st, robot = pair
    assert robot.mass == pytest.approx(pin.computeTotalMass(st.model), rel=1e-6)


def test_com_at_q0_equals_the_3d_sagittal_com(pair: tuple[Standing, Robot]) -> None:
    st, robot = pair
    q, _ = reduced_at_zero(robot)
    com_3d = pin.centerOfMass(st.model, st.data, st.q)[[0, 2]]
    np.testing.assert_allclose(robot.com(q)[0], com_3d, rtol=0, atol=1e-6)


def test_ankle_gravity_torque_equals_the_3d_models_over_both_ankles(pair: tuple[Standing, Robot]) -> None:
    """Planar: dV/d(ankle) = -g sum m (x - x_ankle) over the bodies above it. 3D: everything but the two
    feet (Pinocchio's subtree masses and CoMs of the ankle pitch joints), weight times CoM x from the ankle axis."""
    st, robot = pair
    q, data = reduced_at_zero(robot)
    ankle_v = robot.model.joints[robot.model.getJointId("ankle")].idx_v
    torque = pin.computeGeneralizedGravity(robot.model, data, q)[ankle_v]
    d3 = st.model.createData()
    pin.centerOfMass(st.model, d3, st.q, True)  # subtree masses and CoMs in d3.mass, d3.com
    pin.forwardKinematics(st.model, d3, st.q)

    def subtree_com(joint: int) -> np.ndarray:  # d3.com[j > 0] is in joint j's frame (Pinocchio 3 and 4)
        return d3.oMi[joint].act(d3.com[joint])

    np.testing.assert_allclose(subtree_com(1), d3.com[0], atol=1e-12)  # the root's subtree is the whole robot
    ankles = st.pair("ankle")
    moment = d3.mass[0] * d3.com[0][0] - sum(d3.mass[j] * subtree_com(j)[0] for j in ankles)
    rest = d3.mass[0] - sum(d3.mass[j] for j in ankles)
    ankle_x = np.mean([d3.oMi[j].translation[0] for j in ankles])
    gravity = -st.model.gravity.linear[2]
    expected = -gravity * (moment - rest * ankle_x)
    assert abs(expected) > 1.0  # the CoM is not over the ankle: a relative check means something
    assert torque == pytest.approx(expected, rel=1e-6)


def test_q0_is_the_standing_posture(pair: tuple[Standing, Robot]) -> None:
    """At q = 0 the sole is on z = 0 and the planar joints are at the mean 3D pitch joints."""
    st, robot = pair
    _, data = reduced_at_zero(robot)
    for point in ("heel", "toe"):
        assert data.oMf[robot.frame_ids[point]].translation[2] == pytest.approx(0.0, abs=1e-12)
    for kind in ("ankle", "knee", "hip"):
        mean_3d = np.mean([st.data.oMi[j].translation[[0, 2]] for j in st.pair(kind)], axis=0)
        np.testing.assert_allclose(data.oMf[robot.frame_ids[kind]].translation[[0, 2]], mean_3d, atol=1e-9)
    assert data.oMf[robot.frame_ids["head"]].translation[2] > data.oMf[robot.frame_ids["hip"]].translation[2]


def test_masses_as_read_by_hand() -> None:
    """A sanity fact by hand: the reduced robots weigh what the 3D models weigh (issue 17's figures, 0.06 kg)."""
    for name, mass in HAND_MASSES.items():
        assert round(Robot.from_urdf(REDUCED_DIR / f"{name}.urdf").mass, 3) == mass


def test_checked_in_files_are_a_fresh_reduction() -> None:
    assert sorted(path.stem for path in REDUCED_DIR.glob("*.urdf")) == NAMES
    for name in NAMES:
        assert (REDUCED_DIR / f"{name}.urdf").read_text() == urdf_text(reduce_humanoid(name)), (
            f"urdf/reduced/{name}.urdf is stale: python -m falldet.run +experiment=reduce reduce.source={name}")


def test_unknown_source_names_the_known_ones() -> None:
    with pytest.raises(ConfigError, match="unknown robot source 'h1'; known: \\['g1', 'icub', 'romeo', 'talos'\\]"):
        humanoid_spec("h1")


def test_reduce_job_writes_into_the_output_directory(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from falldet.experiments.app.config import ReduceConfig, RunConfig
    from falldet.experiments.runs.reduce import run_reduce

    run_reduce(RunConfig(job="reduce", reduce=ReduceConfig(source="g1", output=str(tmp_path))), tmp_path, "")
    assert (tmp_path / "g1.urdf").read_text() == (REDUCED_DIR / "g1.urdf").read_text()
    assert capsys.readouterr().out.startswith("g1: mass 33.341 kg, CoM height 0.6970 m, foot length 0.1800 m")
