"""The URDF contract (falldet/robots/urdf_contract.py, docs/robots.md): biped4 meets it, and each bad URDF, made by
editing biped4.urdf's text, gives exactly its one line, through ``Robot.from_urdf`` and through the CLI."""

from __future__ import annotations

from pathlib import Path

import pytest
from helpers.cli import run_app, run_main

from falldet.errors import URDFError
from falldet.robots.model import Robot
from falldet.robots.packaged import DEFAULT_URDF
from falldet.robots.urdf_contract import FRAME_JOINTS, LINK_JOINTS, SOLE_TOLERANCE, check_contract
from falldet.schema import LINK_NAMES, Q_NAMES, REQUIRED_FRAMES

BIPED4 = DEFAULT_URDF.read_text()
JOINTS = f"the URDF must have joints {list(Q_NAMES)} in that order (fixed joints aside)"
SWAPPED = ["foot_x", "foot_z", "foot_angle", "knee", "ankle", "hip"]
PUSH_LINK = ('  <link name="push"/>\n  <joint name="push_joint" type="fixed">\n'
             '    <parent link="torso"/><child link="push"/><origin xyz="0 0 0.31550"/>\n  </joint>\n')
ARM = ('<link name="arm"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>'
       '</inertial></link><joint name="wrist" type="revolute"><parent link="torso"/><child link="arm"/>'
       '<axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>')
PELVIS = ('<link name="pelvis"/><joint name="pelvis_torso" type="fixed"><parent link="pelvis"/>'
          '<child link="torso"/><origin xyz="0 0 0.01"/></joint><link name="torso">')
ANKLE_AXIS = '<axis xyz="0 1 0"/>\n    <limit lower="-0.7"'

#: name -> (text edits of biped4.urdf, each old string found exactly once; the message after "URDF PATH: ")
BAD: dict[str, tuple[list[tuple[str, str]], str]] = {
    "missing_frame": ([(PUSH_LINK, "")],
                      "frame 'push' is missing; expected a link 'push' fixed to link 'torso' (where the push acts)"),
    "joint_out_of_order": ([('<joint name="ankle"', '<joint name="TMP"'), ('<joint name="knee"', '<joint name="ankle"'),
                            ('<joint name="TMP"', '<joint name="knee"')],
                           f"joint 'knee' is out of place at position 4, where 'ankle' is expected: {JOINTS}, "
                           f"got {SWAPPED}"),
    "zero_mass": ([('<mass value="6.975"/>', '<mass value="0"/>')],
                  "link 'shank' has mass 0 kg; expected a finite mass > 0 "
                  "(<inertial><mass value=.../>, with the links fixed to it)"),
    "missing_joint": ([('<joint name="hip"', '<joint name="waist"')],
                      f"joint 'hip' is missing: {JOINTS}, got {[*Q_NAMES[:5], 'waist']}"),
    "extra_joint": ([("</robot>", ARM)],
                    f"joint 'wrist' is one too many (make it type='fixed' or remove it): {JOINTS}, "
                    f"got {[*Q_NAMES, 'wrist']}"),
    "branch": ([('<parent link="thigh"/><child link="torso"/>', '<parent link="foot"/><child link="torso"/>')],
               "joint 'hip' hangs from link 'foot'; expected from link 'thigh' "
               "(one serial chain foot_x -> foot_z -> foot_angle -> ankle -> knee -> hip)"),
    "continuous_knee": ([('<joint name="knee" type="revolute"', '<joint name="knee" type="continuous"')],
                        "joint 'knee' is continuous about y; expected revolute about y "
                        "(type='revolute', axis xyz='0 1 0')"),
    "base_axis": ([('<origin xyz="0 0 0"/><axis xyz="0 0 1"/>', '<origin xyz="0 0 0"/><axis xyz="1 0 0"/>')],
                  "joint 'foot_z' is prismatic along x; expected prismatic along z "
                  "(type='prismatic', axis xyz='0 0 1')"),
    "ankle_axis_reversed": ([(ANKLE_AXIS, ANKLE_AXIS.replace("0 1 0", "0 -1 0"))],
                            "joint 'ankle' is revolute about axis 0 -1 0; expected revolute about y "
                            "(type='revolute', axis xyz='0 1 0')"),
    "base_offset": ([('<parent link="base_x"/><child link="base_z"/>\n    <origin xyz="0 0 0"/>',
                      '<parent link="base_x"/><child link="base_z"/>\n    <origin xyz="0 0 0.1"/>')],
                    "joint 'foot_z' has origin xyz='0 0 0.1' rpy='0 0 0'; expected xyz='0 0 0' rpy='0 0 0' "
                    "(the planar base: at q = 0 the foot's frame is the world's)"),
    "not_planar": ([('<origin xyz="0 0 0.4305"/>', '<origin xyz="0 0 0.4305" rpy="0.1 0 0"/>')],
                   "joint 'knee' has origin rpy='0.1 0 0', which turns the y axis; expected a rotation about y only "
                   "(rpy='0 P 0'): the model is planar, every joint axis along the world's y"),
    "limits_swapped": ([('lower="-2.0" upper="0.1"', 'lower="0.1" upper="-2.0"')],
                       "joint 'knee' has limits lower=0.1 upper=-2 rad; expected finite lower < upper "
                       "(<limit lower=... upper=...>: the plant's mechanical stops)"),
    "missing_link": ([(f'{tag}="thigh"', f'{tag}="femur"') for tag in ("<child link", "<parent link", "<link name")],
                     "link 'thigh' is missing; expected the child link of joint 'knee'"),
    "link_not_child": ([('<child link="torso"/>', '<child link="pelvis"/>'), ('<link name="torso">', PELVIS)],
                       "link 'torso' is not the child link of joint 'hip'; "
                       "expected <joint name='hip'> with <child link='torso'/>"),
    "inertia_not_pd": ([('iyy="0.28768"', 'iyy="0"')],
                       "link 'thigh' has an inertia about its CoM that is not positive definite "
                       "(eigenvalues 0 0.03 0.28768 kg m^2); expected a positive-definite <inertia>"),
    "head_on_thigh": ([('<parent link="torso"/><child link="head"/>', '<parent link="thigh"/><child link="head"/>')],
                      "frame 'head' is on link 'thigh'; expected fixed to link 'torso' "
                      "(the fall monitor's top of the torso)"),
    "heel_on_shank": ([('<parent link="foot"/><child link="heel"/>', '<parent link="shank"/><child link="heel"/>')],
                      "frame 'heel' is on link 'shank'; expected fixed to link 'foot' "
                      "(a contact point with the ground)"),
    "heel_ahead_of_toe": ([('<origin xyz="-0.050 0 0"/>', '<origin xyz="0.300 0 0"/>')],
                          "frame 'heel' (x = 0.3 m) is not behind frame 'toe' (x = 0.216 m) in the foot's frame; "
                          "expected heel x < toe x"),
    "toe_off_the_sole": ([('<origin xyz="0.216 0 0"/>', '<origin xyz="0.216 0 0.01"/>')],
                         "frame 'toe' is at z = 0.01 m in the foot's frame; expected on the sole, z = 0 within "
                         "1e-09 m (at q = 0 the sole lies on the ground z = 0)"),
}


def bad_urdf(tmp_path: Path, name: str) -> tuple[Path, str]:
    """biped4.urdf with the edits of ``BAD[name]`` written to ``tmp_path``, and the message it must give."""
    edits, message = BAD[name]
    text = BIPED4
    for old, new in edits:
        assert text.count(old) == 1, f"the edit {old!r} does not apply once to biped4.urdf"
        text = text.replace(old, new)
    path = tmp_path / f"{name}.urdf"
    path.write_text(text)
    return path, f"URDF {path}: {message}"


def test_biped4_meets_the_contract(robot: Robot) -> None:
    assert robot.frame_ids == check_contract(robot.model, DEFAULT_URDF)
    assert set(robot.frame_ids) == set(REQUIRED_FRAMES)
    assert tuple(LINK_JOINTS) == LINK_NAMES and tuple(FRAME_JOINTS) == REQUIRED_FRAMES
    heel, toe = robot.foot_points()
    assert heel[0] < toe[0] and abs(heel[1]) <= SOLE_TOLERANCE and abs(toe[1]) <= SOLE_TOLERANCE


@pytest.mark.parametrize("name", sorted(BAD))
def test_each_bad_urdf_gives_its_one_line(tmp_path, name: str) -> None:
    path, message = bad_urdf(tmp_path, name)
    with pytest.raises(URDFError) as info:
        Robot.from_urdf(path)
    assert str(info.value) == message
    assert "\n" not in str(info.value)


def test_edits_alone_are_harmless(tmp_path) -> None:
    """The edit helper itself: the unedited text loads, so each failure above comes from its edit."""
    path = tmp_path / "copy.urdf"
    path.write_text(BIPED4)
    assert Robot.from_urdf(path).frame_ids == Robot.from_urdf().frame_ids


def test_cli_bad_urdf_is_one_line_and_exit_status_2(monkeypatch, capsys, tmp_path) -> None:
    path, message = bad_urdf(tmp_path, "zero_mass")
    status, _, err = run_main(monkeypatch, capsys, tmp_path, "+experiment=simulate", f"robot.urdf={path}")
    assert status == 2
    assert err.splitlines() == [f"error: {message}"]


@pytest.mark.parametrize("value", ["nan", "NaN", "inf", "heavy"])
def test_a_mass_that_is_not_a_number_says_so(tmp_path, capfd, value: str) -> None:
    """urdfdom drops an <inertial> whose mass is not a float (Pinocchio would read mass 0): the one line names the
    value, and urdfdom's own lines do not reach the terminal."""
    path = tmp_path / "mass.urdf"
    path.write_text(BIPED4.replace('<mass value="6.975"/>', f'<mass value="{value}"/>'))
    with pytest.raises(URDFError) as info:
        Robot.from_urdf(path)
    assert str(info.value) == (f"URDF {path}: link 'shank' has mass {value}, not a finite number; expected a finite "
                               "mass > 0 (<inertial><mass value=.../>, with the links fixed to it)")
    assert capfd.readouterr().err == ""


def test_a_malformed_urdf_is_one_line_without_urdfdoms_own(capfd, tmp_path) -> None:
    """A truncated URDF: one line with urdfdom's detail in it, and nothing of urdfdom's own on the terminal; as a
    user runs the CLI (a subprocess: urdfdom writes to file descriptor 2), one line on stderr and exit 2."""
    path = tmp_path / "cut.urdf"
    path.write_text(BIPED4[: len(BIPED4) // 2])
    with pytest.raises(URDFError, match=r"^cannot parse URDF .*cut.urdf: .* \(urdfdom: Error=XML_ERROR"):
        Robot.from_urdf(path)
    assert capfd.readouterr().err == ""
    result = run_app(tmp_path, "+experiment=simulate", f"robot.urdf={path}", f"hydra.run.dir={tmp_path / 'run'}")
    assert result.returncode == 2
    [line] = result.stderr.splitlines()
    assert line.startswith(f"error: cannot parse URDF {path}: ")
