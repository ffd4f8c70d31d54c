"""The contract a planar URDF meets so that falldet can simulate it, checked at every load.

:func:`check_contract` takes the Pinocchio model of a parsed URDF and raises a
:class:`~falldet.errors.URDFError` at the first piece that is missing or wrong: one line
naming the file, the element, the problem and what is expected. Each requirement is one
the code relies on (docs/robots.md has the table: element, requirement, why, message):

- the joints of :data:`falldet.schema.Q_NAMES`, in that order, one serial chain: the
  planar base (``foot_x`` prismatic along x, ``foot_z`` along z, ``foot_angle`` revolute
  about y, all three at the world's origin) then ``ankle``, ``knee``, ``hip`` (revolute
  about y, with finite limits lower < upper: the plant's mechanical stops);
- the links of :data:`falldet.schema.LINK_NAMES`, each the child link of its joint
  (:data:`LINK_JOINTS`), with a finite mass > 0 and a positive-definite inertia;
- the frames of :data:`falldet.schema.REQUIRED_FRAMES`, each on its link
  (:data:`FRAME_JOINTS`); heel behind toe, both on the sole (z = 0 in the foot's frame,
  within :data:`SOLE_TOLERANCE`), so that at q = 0 the sole lies flat on the ground z = 0.

Only the happy path's cost matters (it runs at every :meth:`falldet.robots.model.Robot.from_urdf`):
a few comparisons per joint, link and frame, well under a millisecond.
"""

from __future__ import annotations

import math
import os
import re
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pinocchio as pin

from falldet.errors import URDFError
from falldet.schema import FIRST_ACTUATED, LINK_NAMES, Q_NAMES, REQUIRED_FRAMES

__all__ = ["FRAME_JOINTS", "JOINT_TYPES", "LINK_JOINTS", "SOLE_TOLERANCE", "captured_stderr", "check_contract",
           "parse_urdf"]

#: How far (m) heel and toe may be off the sole plane z = 0 of the foot's frame (the compliant ground's rest
#: search starts from heel and toe within this of the ground).
SOLE_TOLERANCE = 1e-9
#: Each link of LINK_NAMES and the joint whose child link it is (the joint that moves it).
LINK_JOINTS: dict[str, str] = dict(zip(LINK_NAMES, Q_NAMES[FIRST_ACTUATED - 1:], strict=True))
#: Each required frame, the joint whose link it must be fixed to, and what the code uses it for.
FRAME_JOINTS: dict[str, tuple[str, str]] = {
    "heel": ("foot_angle", "a contact point with the ground"),
    "toe": ("foot_angle", "a contact point with the ground"),
    "ankle": ("ankle", "a fall-check point of the fall monitor"),
    "knee": ("knee", "a fall-check point of the fall monitor"),
    "hip": ("hip", "a fall-check point of the fall monitor"),
    "head": ("hip", "the fall monitor's top of the torso"),
    "push": ("hip", "where the push acts"),
}
#: Each joint's Pinocchio joint model and the URDF that gives it.
JOINT_TYPES: dict[str, tuple[str, str]] = {
    "foot_x": ("JointModelPX", "prismatic along x (type='prismatic', axis xyz='1 0 0')"),
    "foot_z": ("JointModelPZ", "prismatic along z (type='prismatic', axis xyz='0 0 1')"),
    **{name: ("JointModelRY", "revolute about y (type='revolute', axis xyz='0 1 0')") for name in Q_NAMES[2:]},
}
_KINDS = {"P": "prismatic along", "R": "revolute about", "RUB": "continuous about"}
_UNALIGNED = {"RevoluteUnboundedUnaligned": "RUB", "RevoluteUnaligned": "R", "PrismaticUnaligned": "P"}
_JOINTS_RULE = f"the URDF must have joints {list(Q_NAMES)} in that order (fixed joints aside)"
_CHAIN = " -> ".join(Q_NAMES)
#: urdfdom's complaints about a link's mass (it drops the <inertial>, and Pinocchio then reads mass 0).
_MASS_NOT_A_FLOAT = re.compile(r"Inertial: mass \[(?P<value>[^\]]*)\] is not a float")
_INERTIAL_OF_LINK = re.compile(r"Could not parse inertial element for Link \[(?P<link>[^\]]*)\]")


@contextmanager
def captured_stderr() -> Iterator[list[str]]:
    """File descriptor 2 redirected while the block runs (urdfdom prints its errors there, not through Python);
    the lines it wrote, available once the block has left."""
    lines: list[str] = []
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 2)
        try:
            yield lines
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            lines.extend(sink.read().decode("utf-8", errors="replace").splitlines())


def _urdfdom_errors(lines: list[str]) -> list[str]:
    """urdfdom's ``Error:`` lines, without the prefix (its ``at line ... in link.cpp`` lines dropped)."""
    return [line.strip().removeprefix("Error:").strip() for line in lines if line.strip().startswith("Error:")]


def _urdfdom_message(errors: list[str]) -> str:
    """urdfdom's complaints as the contract's one message: a mass that is not a number names the link and value."""
    mass = next((m for m in map(_MASS_NOT_A_FLOAT.search, errors) if m), None)
    link = next((m for m in map(_INERTIAL_OF_LINK.search, errors) if m), None)
    if mass and link:
        return (f"link '{link['link']}' has mass {mass['value']}, not a finite number; expected a finite mass > 0 "
                f"(<inertial><mass value=.../>, with the links fixed to it)")
    return f"urdfdom cannot read it: {'; '.join(errors)}"


def parse_urdf(path: Path) -> pin.Model:
    """Pinocchio's model of the URDF at ``path``; urdfdom's own stderr lines go into the one-line URDFError
    instead of the terminal (an element urdfdom drops, such as a NaN mass, is an error, not a default)."""
    failure: Exception | None = None
    with captured_stderr() as lines:
        try:
            model = pin.buildModelFromUrdf(str(path))
        except Exception as exc:  # Pinocchio raises ValueError/RuntimeError on parse errors
            failure = exc
    errors = _urdfdom_errors(lines)
    if failure is not None:
        text = str(failure).strip()
        first_line = text.splitlines()[0] if text else type(failure).__name__
        detail = f" (urdfdom: {'; '.join(errors)})" if errors else ""
        raise URDFError(f"cannot parse URDF {path}: {first_line}{detail}") from failure
    if errors:
        raise _fail(path, _urdfdom_message(errors))
    return model


def check_contract(model: pin.Model, path: Path) -> dict[str, int]:
    """Check ``model`` (parsed from ``path``) against the contract; the required frames' ids by name."""
    _check_joints(model, path)
    _check_links(model, path)
    frame_ids = _check_frames(model, path)
    _check_sole(model, path, frame_ids)
    return frame_ids


def _fail(path: Path, what: str) -> URDFError:
    return URDFError(f"URDF {path}: {what}")


def _vector(values: np.ndarray) -> str:
    return " ".join(f"{float(v) + 0.0:.6g}" for v in values)  # + 0.0: no "-0"


def _body(model: pin.Model, joint: int) -> str:
    """The link a joint moves (its child link; the root link for the universe), for messages."""
    for frame in model.frames:
        if frame.type == pin.FrameType.BODY and frame.parentJoint == joint:
            return frame.name
    return model.names[joint]


def _joint_kind(joint: pin.JointModel) -> str:
    """'revolute about y', 'prismatic along 0 0.6 0.8', ... from Pinocchio's joint model, for messages."""
    short = joint.shortname().removeprefix("JointModel")
    for prefix in ("RUB", "R", "P"):
        if short[len(prefix):] in ("X", "Y", "Z") and short.startswith(prefix):
            return f"{_KINDS[prefix]} {short[-1].lower()}"
    if short in _UNALIGNED:
        return f"{_KINDS[_UNALIGNED[short]]} axis {_vector(joint.extract().axis)}"
    return f"a joint of Pinocchio type {short}"


def _check_joints(model: pin.Model, path: Path) -> None:
    """Names and order, one serial chain, types, the base at the world's origin, planar origins, limits."""
    names = tuple(model.names)[1:]
    if names != Q_NAMES:
        got = f": {_JOINTS_RULE}, got {list(names)}"
        missing = [name for name in Q_NAMES if name not in names]
        if missing:
            raise _fail(path, f"joint '{missing[0]}' is missing{got}")
        extra = [name for name in names if name not in Q_NAMES]
        if extra:
            raise _fail(path, f"joint '{extra[0]}' is one too many (make it type='fixed' or remove it){got}")
        i = next(i for i, (a, b) in enumerate(zip(names, Q_NAMES, strict=True)) if a != b)
        raise _fail(path, f"joint '{names[i]}' is out of place at position {i + 1}, where '{Q_NAMES[i]}' "
                          f"is expected{got}")
    for i, name in enumerate(Q_NAMES, start=1):
        if model.parents[i] != i - 1:
            raise _fail(path, f"joint '{name}' hangs from link '{_body(model, model.parents[i])}'; expected from "
                              f"link '{_body(model, i - 1)}' (one serial chain {_CHAIN})")
        expected, words = JOINT_TYPES[name]
        if model.joints[i].shortname() != expected:
            raise _fail(path, f"joint '{name}' is {_joint_kind(model.joints[i])}; expected {words}")
        placement = model.jointPlacements[i]
        if i < FIRST_ACTUATED + 1 and not placement.isIdentity(1e-12):
            raise _fail(path, f"joint '{name}' has origin xyz='{_vector(placement.translation)}' rpy="
                              f"'{_vector(pin.rpy.matrixToRpy(placement.rotation))}'; expected xyz='0 0 0' "
                              f"rpy='0 0 0' (the planar base: at q = 0 the foot's frame is the world's)")
        if abs(placement.rotation[1, 1] - 1.0) > 1e-12:
            raise _fail(path, f"joint '{name}' has origin rpy='{_vector(pin.rpy.matrixToRpy(placement.rotation))}', "
                              f"which turns the y axis; expected a rotation about y only (rpy='0 P 0'): "
                              f"the model is planar, every joint axis along the world's y")
    for i, name in enumerate(Q_NAMES[FIRST_ACTUATED:], start=FIRST_ACTUATED):
        lower, upper = float(model.lowerPositionLimit[i]), float(model.upperPositionLimit[i])
        if not (math.isfinite(lower) and math.isfinite(upper) and lower < upper):
            raise _fail(path, f"joint '{name}' has limits lower={lower:g} upper={upper:g} rad; expected finite "
                              f"lower < upper (<limit lower=... upper=...>: the plant's mechanical stops)")


def _check_links(model: pin.Model, path: Path) -> None:
    """Each link of LINK_NAMES is the child link of its joint, with a mass > 0 and a positive-definite inertia."""
    for link, joint_name in LINK_JOINTS.items():
        joint = Q_NAMES.index(joint_name) + 1
        if not model.existFrame(link, pin.FrameType.BODY):
            raise _fail(path, f"link '{link}' is missing; expected the child link of joint '{joint_name}'")
        frame = model.frames[model.getFrameId(link, pin.FrameType.BODY)]
        if frame.parentJoint != joint or not frame.placement.isIdentity(1e-12):
            raise _fail(path, f"link '{link}' is not the child link of joint '{joint_name}'; expected "
                              f"<joint name='{joint_name}'> with <child link='{link}'/>")
        inertia = model.inertias[joint]
        mass = float(inertia.mass)
        if not (math.isfinite(mass) and mass > 0):
            raise _fail(path, f"link '{link}' has mass {mass:g} kg; expected a finite mass > 0 "
                              f"(<inertial><mass value=.../>, with the links fixed to it)")
        rotational = inertia.inertia
        finite = bool(np.all(np.isfinite(rotational)))
        if not (finite and np.linalg.eigvalsh(rotational).min() > 0):
            eigenvalues = _vector(np.linalg.eigvalsh(rotational)) if finite else "not finite"
            raise _fail(path, f"link '{link}' has an inertia about its CoM that is not positive definite "
                              f"(eigenvalues {eigenvalues} kg m^2); expected a positive-definite <inertia>")


def _check_frames(model: pin.Model, path: Path) -> dict[str, int]:
    """Each required frame exists and is fixed to its link; their ids by name."""
    frame_ids = {}
    for name in REQUIRED_FRAMES:
        joint_name, use = FRAME_JOINTS[name]
        joint = Q_NAMES.index(joint_name) + 1
        if not model.existFrame(name):
            raise _fail(path, f"frame '{name}' is missing; expected a link '{name}' fixed to link "
                              f"'{_body(model, joint)}' ({use})")
        frame_ids[name] = model.getFrameId(name)
        parent = model.frames[frame_ids[name]].parentJoint
        if parent != joint:
            raise _fail(path, f"frame '{name}' is on link '{_body(model, parent)}'; expected fixed to link "
                              f"'{_body(model, joint)}' ({use})")
    return frame_ids


def _check_sole(model: pin.Model, path: Path, frame_ids: dict[str, int]) -> None:
    """Heel behind toe along the foot's x, both on its sole z = 0 (the ground at q = 0)."""
    heel, toe = (model.frames[frame_ids[name]].placement.translation for name in ("heel", "toe"))
    if not heel[0] < toe[0]:
        raise _fail(path, f"frame 'heel' (x = {heel[0]:g} m) is not behind frame 'toe' (x = {toe[0]:g} m) "
                          f"in the foot's frame; expected heel x < toe x")
    for name, point in (("heel", heel), ("toe", toe)):
        if abs(point[2]) > SOLE_TOLERANCE:
            raise _fail(path, f"frame '{name}' is at z = {point[2]:g} m in the foot's frame; expected on the sole, "
                              f"z = 0 within {SOLE_TOLERANCE:g} m (at q = 0 the sole lies on the ground z = 0)")
