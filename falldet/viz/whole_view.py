"""A whole 3D robot's fall as a meshcat animation: its URDF's meshes, the push from its side, the colours of the
declaration and the fall, and the fall direction the detector's run predicts.

As the planar view (:mod:`falldet.viz.meshcat_view`): the robot is drawn three times by Pinocchio's
``MeshcatVisualizer`` from the URDF's visual geometry (its own colours, amber once declared, red once fallen) and
``visible`` tracks switch between them; every copy follows the same transforms. The push is a green arrow
pointing at the trunk from the side it comes from, shown while the force acts. From the declaration a blue arrow
on the floor, from below the CoM, points where the run predicts the robot will fall. The camera looks from the
front left, above; clip time is simulation time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import meshcat.animation as ma
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
from pinocchio.visualize import MeshcatVisualizer

from falldet.robots.reduce.humanoids import robots_dir
from falldet.robots.whole import WholeBody
from falldet.viz.meshcat_view import (
    ARROW_RGB,
    COPIES,
    DECLARED_RGBA,
    FALLEN_RGBA,
    HOLD_END_S,
    _frame_of,
    _Plane,
    _text_material,
    _translation,
)

#: Colour of the predicted fall direction's arrow.
PREDICTED_RGB = 0x2050E0


@dataclass(frozen=True)
class WholeRecording:
    """What the animation shows: sample times ``t``, Pinocchio configurations ``q`` (n, nq) of the body's URDF with
    a free-flyer base, the horizontal push ``push`` (n, 2) N, ``t_declare`` and ``t_fall`` (NaN: never), the
    predicted fall azimuth (degrees; NaN: none) and the CoM's ground point at the declaration, and a title."""

    t: np.ndarray
    q: np.ndarray
    push: np.ndarray
    t_declare: float
    t_fall: float
    predicted_azimuth: float
    predicted_from: tuple[float, float]
    title: str


def whole_model(body: WholeBody) -> tuple[pin.Model, pin.GeometryModel, pin.GeometryModel]:
    """The body's URDF with a free-flyer base and its collision and visual geometry (meshes from
    example-robot-data's installed share folder)."""
    share = robots_dir().parent.parent
    return pin.buildModelsFromUrdf(str(body.urdf), [str(share)], pin.JointModelFreeFlyer())


def _arrow(vis, path: str, colour: int, length: float, radius: float) -> None:
    """A shaft and a cone along the node's local y axis (meshcat's cylinder axis), from 0 to ``length``."""
    material = mg.MeshLambertMaterial(color=colour)
    vis[f"{path}/shaft"].set_object(mg.Cylinder(0.78 * length, radius), material)
    vis[f"{path}/shaft"].set_transform(_translation(0.0, 0.39 * length, 0.0))
    vis[f"{path}/head"].set_object(mg.Cylinder(0.22 * length, radiusTop=0.0, radiusBottom=2.5 * radius), material)
    vis[f"{path}/head"].set_transform(_translation(0.0, 0.89 * length, 0.0))


def _along(azimuth_deg: float, tail: np.ndarray) -> np.ndarray:
    """The transform putting a +y arrow at ``tail`` pointing horizontally along ``azimuth_deg``."""
    return pin.SE3(pin.utils.rotate("z", math.radians(azimuth_deg) - math.pi / 2), tail).homogeneous


class WholeFallAnimation:
    """Builds the scene of a whole robot in a meshcat visualizer and the animation of one recording."""

    def __init__(self, visualizer, body: WholeBody) -> None:
        self.vis = visualizer
        model, collision, visual = whole_model(body)
        self.model, self.visual, self.data = model, visual, model.createData()
        self.visual_data = pin.GeometryData(visual)
        self.trunk = model.getFrameId(body.trunk_link)
        for copy, colour in zip(COPIES, (None, DECLARED_RGBA, FALLEN_RGBA), strict=True):
            viewer = MeshcatVisualizer(model, collision, visual)
            viewer.initViewer(viewer=visualizer)
            viewer.loadViewerModel(rootNodeName=f"robot/{copy}", visual_color=None if colour is None else list(colour))
        self.paths = [f"robot/{{copy}}/visuals/{obj.name}" for obj in visual.geometryObjects]
        _arrow(visualizer, "push/arrow", ARROW_RGB, 0.45, 0.02)
        _arrow(visualizer, "predicted/arrow", PREDICTED_RGB, 0.6, 0.015)
        visualizer["ground"].set_object(mg.Box([3.0, 3.0, 0.01]), mg.MeshLambertMaterial(color=0xB0B0B0))
        visualizer["ground"].set_transform(_translation(0.0, 0.0, -0.005))
        for node in ("/Grid", "/Axes"):
            visualizer[node].set_property("visible", False)
        visualizer["/Background"].set_property("top_color", [1.0, 1.0, 1.0])
        visualizer["/Background"].set_property("bottom_color", [0.88, 0.88, 0.88])
        height = float(np.max([p.translation[2] for p in self._placements(pin.neutral(model))])) or 1.0
        # The camera orbits the origin: the scene is lowered by half the robot; the camera at the front left, above.
        self.height = height
        visualizer.set_transform(_translation(0.0, 0.0, -0.45 * height))
        visualizer["/Cameras/default"].set_transform(np.eye(4))
        distance = 3.2 * max(height, 0.8)
        visualizer["/Cameras/default/rotated/<object>"].set_property(
            "position", [0.5 * distance, 0.3 * distance, 0.8 * distance])  # three.js: y up, z toward the viewer

    def _placements(self, q: np.ndarray) -> list[pin.SE3]:
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        pin.updateGeometryPlacements(self.model, self.data, self.visual, self.visual_data)
        return list(self.visual_data.oMg)

    def animation(self, rec: WholeRecording, period: float):
        """The meshcat Animation of ``rec`` (one clip frame per sample of spacing ``period``)."""
        anim = ma.Animation(default_framerate=1.0 / period)
        t_end = float(rec.t_fall) if math.isfinite(rec.t_fall) else float(rec.t[-1])
        frames = [(float(ti), k) for k, ti in enumerate(rec.t) if ti <= t_end + 1e-9]
        frames.append((t_end + HOLD_END_S, frames[-1][1]))
        pushing_before = None
        for ti, k in frames:
            placements = self._placements(rec.q[k])
            with anim.at_frame(self.vis, _frame_of(ti, period)) as f:
                for path, placement in zip(self.paths, placements, strict=True):
                    for copy in COPIES:
                        f[path.format(copy=copy)].set_transform(placement.homogeneous)
                force = rec.push[k] if ti <= rec.t[-1] + 1e-9 else np.zeros(2)
                pushing = bool(np.any(force != 0.0))
                if pushing:
                    azimuth = math.degrees(math.atan2(force[1], force[0]))
                    point = self.data.oMf[self.trunk].translation
                    direction = np.array([math.cos(math.radians(azimuth)), math.sin(math.radians(azimuth)), 0.0])
                    f["push"].set_transform(_along(azimuth, point - 0.5 * direction))
                if pushing != pushing_before:
                    f["push"].set_property("visible", "boolean", pushing)
                    pushing_before = pushing
        self._switches(anim, rec, period, t_end)
        return anim

    def _switches(self, anim, rec: WholeRecording, period: float, t_end: float) -> None:
        """``visible`` keys: normal copy until the declaration, amber until the fall, red after; the prediction's
        arrow and the labels from the declaration."""
        declared = math.isfinite(rec.t_declare) and (not math.isfinite(rec.t_fall) or rec.t_declare < rec.t_fall)
        changes = [(0.0, "normal")] + ([(rec.t_declare, "declared")] if declared else [])
        if math.isfinite(rec.t_fall):
            changes.append((rec.t_fall, "fallen"))
        predicted = declared and math.isfinite(rec.predicted_azimuth)
        for t, shown in changes:
            with anim.at_frame(self.vis, _frame_of(t, period)) as f:
                for copy in COPIES:
                    f[f"robot/{copy}"].set_property("visible", "boolean", copy == shown)
                f["predicted"].set_property("visible", "boolean", predicted and shown != "normal")
                f["labels/declared"].set_property("visible", "boolean", declared and shown != "normal")
                f["labels/fell"].set_property("visible", "boolean", shown == "fallen")
        with anim.at_frame(self.vis, _frame_of(t_end + HOLD_END_S, period)) as f:
            f["predicted"].set_property("visible", "boolean", predicted)

    def _label(self, name: str, text: str, z: float, visible: bool) -> None:
        self.vis[f"labels/{name}"].set_object(_Plane(1.2, 1.2), _text_material(text))
        # the plane faces +z; turned to face the camera at the front left
        rotation = pin.utils.rotate("z", math.radians(50.0)) @ pin.utils.rotate("x", math.pi / 2)
        self.vis[f"labels/{name}"].set_transform(pin.SE3(rotation, np.array([-0.9, 0.9, z])).homogeneous)
        self.vis[f"labels/{name}"].set_property("visible", visible)

    def show(self, rec: WholeRecording, period: float, *, play: bool = True) -> None:
        """Put the labels, the prediction's arrow and the animation of ``rec`` into the visualizer."""
        for copy in COPIES:
            self.vis[f"robot/{copy}"].set_property("visible", copy == "normal")
        self.vis["push"].set_property("visible", False)
        self.vis["predicted"].set_property("visible", False)
        if math.isfinite(rec.predicted_azimuth):
            tail = np.array([*rec.predicted_from, 0.01])
            self.vis["predicted"].set_transform(_along(rec.predicted_azimuth, tail))
        self._label("title", rec.title, self.height + 0.45, True)
        predicted = (f", falls toward {rec.predicted_azimuth:.0f} deg" if math.isfinite(rec.predicted_azimuth)
                     else "")
        self._label("declared", f"declared at {rec.t_declare:.2f} s{predicted}", self.height + 0.25, False)
        self._label("fell", f"fell at {rec.t_fall:.2f} s", self.height + 0.05, False)
        self.vis.set_animation(self.animation(rec, period), play=play, repetitions=1)


def whole_animation_html(rec: WholeRecording, body: WholeBody, period: float) -> str:
    """The self-contained HTML of the animation (a meshcat server runs only while it is built)."""
    from falldet.viz.server import MeshcatServer

    with MeshcatServer() as server:
        WholeFallAnimation(server.visualizer, body).show(rec, period)
        return server.visualizer.static_html()


__all__ = ["PREDICTED_RGB", "WholeFallAnimation", "WholeRecording", "whole_animation_html", "whole_model"]
