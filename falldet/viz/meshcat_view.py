"""The fall as a meshcat animation: the URDF's visual geometry, the push as an arrow, colour changes.

The robot is drawn three times by Pinocchio's ``MeshcatVisualizer`` from the URDF's
visual geometry (``pin.buildModelsFromUrdf``): in its own colours, tinted amber
(declared) and tinted red (fallen). All three follow the same transforms; animation
tracks on the ``visible`` property of the three group nodes switch between them at
the declaration and at the fall. (meshcat 0.3.2's ``static_html()`` replays the scene
root first, so a track on a material's colour binds to nothing in a saved file, while
tracks on transforms and on ``visible`` work.) The push is an arrow made of two
cylinders (shaft and cone), shown while the force acts; text labels (a ``_text``
texture on a plane, which meshcat's viewer draws) name the push, and appear at the
declaration (with the decision value) and at the fall; a bar scaled by a ``scale`` track
shows each sample's decision value. With a predicted time to fall, a countdown under that bar:
a magenta bar whose length is the prediction, and its value to 0.1 s as text (one label per
value, switched by ``visible`` tracks). Clip time is simulation time (the viewer's time
scrubber); a changing text overlay is beyond meshcat's tracks (transforms, scale,
visibility).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import meshcat.animation as ma
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
from pinocchio.visualize import MeshcatVisualizer

from falldet.robots.model import Robot

#: Tints (RGBA) of the copies shown after the declaration and after the fall.
DECLARED_RGBA = (1.0, 0.75, 0.0, 1.0)
FALLEN_RGBA = (0.85, 0.05, 0.05, 1.0)
ARROW_RGB = 0x10A010
COPIES = ("normal", "declared", "fallen")
#: Half length (m) of the decision-value gauge.
GAUGE_HALF = 0.3
#: Colour of the countdown bar (the predicted time to fall).
COUNTDOWN_RGB = 0xD000D0
#: Length (m) of the countdown bar at the largest prediction shown.
COUNTDOWN_LENGTH = 0.6
#: Seconds the last pose is held at the end of the clip.
HOLD_END_S = 1.0


@dataclass(frozen=True)
class Recording:
    """What the animation shows: sample times ``t`` (from 0, one period apart), poses ``q`` (n, nq),
    the horizontal push ``push_x`` (N) per sample, the decision value per sample (NaN: none),
    ``t_declare`` and ``t_fall`` (NaN: never), ``q_end`` the pose at the end of the simulation, and ``ttf`` the
    predicted time to fall (s) per sample (NaN: none; None: no regressor), shown only from ``t_declare`` on."""

    t: np.ndarray
    q: np.ndarray
    push_x: np.ndarray
    decision: np.ndarray
    t_declare: float
    t_fall: float
    q_end: np.ndarray
    title: str = ""
    ttf: np.ndarray | None = None


class _Plane(mg.Geometry):
    """three.js ``PlaneGeometry`` (not wrapped by meshcat-python 0.3.2)."""

    def __init__(self, width: float, height: float) -> None:
        super().__init__()
        self.width, self.height = width, height

    def lower(self, object_data) -> dict:
        return {"uuid": self.uuid, "type": "PlaneGeometry", "width": self.width, "height": self.height}


class _TextTexture(mg.Texture):
    """meshcat's ``_text`` texture: text drawn on a canvas by the viewer."""

    def __init__(self, text: str, font_size: int = 32) -> None:
        super().__init__()
        self.text, self.font_size = text, font_size

    def lower(self, object_data) -> dict:
        return {"uuid": self.uuid, "type": "_text", "text": self.text, "font_size": self.font_size,
                "font_face": "sans-serif"}


def _text_material(text: str) -> mg.MeshBasicMaterial:
    return mg.MeshBasicMaterial(map=_TextTexture(text), transparent=True, side=2, depthWrite=False)


def _frame_of(t: float, period: float) -> float:
    return t / period


class FallAnimation:
    """Builds the scene in a meshcat visualizer and the animation of one recording."""

    def __init__(self, visualizer, robot: Robot) -> None:
        self.vis = visualizer
        self.robot = robot
        urdf = str(robot.urdf_path)
        model, collision, visual = pin.buildModelsFromUrdf(urdf, str(Path(urdf).parent))
        self.model, self.visual = model, visual
        self.data = model.createData()
        self.visual_data = pin.GeometryData(visual)
        self.viewers = {}
        for copy, color in zip(COPIES, (None, DECLARED_RGBA, FALLEN_RGBA), strict=True):
            viewer = MeshcatVisualizer(model, collision, visual)
            viewer.initViewer(viewer=visualizer)
            viewer.loadViewerModel(rootNodeName=f"robot/{copy}", visual_color=None if color is None else list(color))
            self.viewers[copy] = viewer
        self.geometry_paths = [f"robot/{{copy}}/visuals/{obj.name}" for obj in visual.geometryObjects]
        arrow = mg.MeshLambertMaterial(color=ARROW_RGB)
        # meshcat's Cylinder runs along its local y axis; the arrow's group turns it to +x (or -x).
        visualizer["push/arrow/shaft"].set_object(mg.Cylinder(0.35, 0.02), arrow)
        visualizer["push/arrow/shaft"].set_transform(pin.SE3(np.eye(3), np.array([0.0, 0.175, 0.0])).homogeneous)
        visualizer["push/arrow/head"].set_object(mg.Cylinder(0.1, radiusTop=0.0, radiusBottom=0.05), arrow)
        visualizer["push/arrow/head"].set_transform(pin.SE3(np.eye(3), np.array([0.0, 0.4, 0.0])).homogeneous)
        visualizer["ground"].set_object(mg.Box([4.0, 1.0, 0.01]), mg.MeshLambertMaterial(color=0xB0B0B0))
        visualizer["ground"].set_transform(_translation(0.6, 0.0, -0.005))
        visualizer["/Grid"].set_property("visible", False)
        visualizer["/Axes"].set_property("visible", False)
        visualizer["/Background"].set_property("top_color", [1.0, 1.0, 1.0])
        visualizer["/Background"].set_property("bottom_color", [0.88, 0.88, 0.88])
        # Side view: the sagittal x-z plane seen from -y. The viewer's camera orbits the origin, so the
        # scene is shifted to put the standing robot's middle there.
        visualizer.set_transform(_translation(-0.6, 0.0, -0.8))
        visualizer["/Cameras/default"].set_transform(np.eye(4))
        visualizer["/Cameras/default/rotated/<object>"].set_property("position", [0.0, 0.1, 2.9])

    def _label(self, name: str, text: str, x: float, z: float, visible: bool) -> None:
        self.vis[f"labels/{name}"].set_object(_Plane(1.2, 1.2), _text_material(text))
        # The plane faces +z; turned about x it faces -y (the camera), at the given place in the x-z plane.
        rot = pin.utils.rotate("x", math.pi / 2)
        self.vis[f"labels/{name}"].set_transform(pin.SE3(rot, np.array([x, -0.3, z])).homogeneous)
        self.vis[f"labels/{name}"].set_property("visible", visible)

    def animation(self, rec: Recording, period: float):
        """The meshcat Animation of ``rec`` (``period``: the samples' spacing, one clip frame per sample)."""
        anim = ma.Animation(default_framerate=1.0 / period)
        poses = [(float(ti), qi) for ti, qi in zip(rec.t, rec.q, strict=True)]
        t_end = float(rec.t_fall) if math.isfinite(rec.t_fall) else float(rec.t[-1])
        if t_end > rec.t[-1]:
            poses.append((t_end, rec.q_end))
        poses.append((t_end + HOLD_END_S, poses[-1][1]))
        push_id = self.model.getFrameId("push")
        pushing_before = None
        for ti, qi in poses:
            frame = _frame_of(ti, period)
            pin.forwardKinematics(self.model, self.data, qi)
            pin.updateGeometryPlacements(self.model, self.data, self.visual, self.visual_data)
            pin.updateFramePlacements(self.model, self.data)
            with anim.at_frame(self.vis, frame) as f:
                for path, placement in zip(self.geometry_paths, self.visual_data.oMg, strict=True):
                    for copy in COPIES:
                        f[path.format(copy=copy)].set_transform(placement.homogeneous)
                k = min(int(round(ti / period)), len(rec.push_x) - 1)
                force = float(rec.push_x[k]) if ti <= rec.t[-1] + 1e-9 else 0.0
                point = self.data.oMf[push_id].translation
                # The arrow ends at the push point, pointing along the force.
                rot = pin.utils.rotate("z", -math.pi / 2 if force >= 0 else math.pi / 2)
                tail = point - np.array([0.45 * (1 if force >= 0 else -1), 0.0, 0.0])
                f["push"].set_transform(pin.SE3(rot, tail).homogeneous)
                pushing = force != 0.0
                if pushing != pushing_before:
                    f["push"].set_property("visible", "boolean", pushing)
                    pushing_before = pushing
        self._switches(anim, rec, period)
        self._gauge(anim, rec, period)
        self._countdown(anim, rec, period)
        return anim

    @staticmethod
    def countdown(rec: Recording) -> np.ndarray | None:
        """The predicted time to fall shown per sample: ``rec.ttf`` from the declaration on, NaN before and without
        one (the countdown belongs to a declaration: no "falls in X s" over a robot the detector does not call
        falling); None without a regressor."""
        if rec.ttf is None:
            return None
        declared = np.asarray(rec.t, dtype=float) >= rec.t_declare  # False throughout when never declared (NaN)
        return np.where(declared, np.asarray(rec.ttf, dtype=float), np.nan)

    @classmethod
    def _countdown_labels(cls, rec: Recording) -> list[int]:
        """The predictions shown, in tenths of a second (one text label each)."""
        ttf = cls.countdown(rec)
        if ttf is None or not np.isfinite(ttf).any():
            return []
        return sorted({int(round(v * 10)) for v in ttf[np.isfinite(ttf)]})

    def _countdown(self, anim, rec: Recording, period: float) -> None:
        """The predicted time to fall: the bar's length and the label of its value, per sample.

        Every label gets a key at the first frame and at the clip's last: three.js holds a track's
        first value before its first key, and a finished clip drops its track's value.
        """
        tenths, ttf = self._countdown_labels(rec), self.countdown(rec)
        if not tenths or ttf is None:
            return
        full = float(np.nanmax(ttf)) or 1.0
        shown_bar, shown_label = None, None
        for k, (ti, value) in enumerate(zip(rec.t, ttf, strict=True)):
            finite = bool(np.isfinite(value))
            label = int(round(value * 10)) if finite else None
            with anim.at_frame(self.vis, _frame_of(float(ti), period)) as f:
                if k == 0:
                    for tenth in tenths:
                        f[f"labels/ttf_{tenth}"].set_property("visible", "boolean", False)
                if finite != shown_bar:
                    f["countdown/bar"].set_property("visible", "boolean", finite)
                    shown_bar = finite
                if finite or k == 0:
                    length = max(float(value) / full, 1e-3) * COUNTDOWN_LENGTH if finite else 1e-3
                    f["countdown/bar"].set_transform(_translation(length / 2, 0.0, 0.0))
                    f["countdown/bar"].set_property("scale", "vector3", [length, 1.0, 1.0])
                if label != shown_label:
                    if shown_label is not None:
                        f[f"labels/ttf_{shown_label}"].set_property("visible", "boolean", False)
                    if label is not None:
                        f[f"labels/ttf_{label}"].set_property("visible", "boolean", True)
                    shown_label = label
        t_end = float(rec.t_fall) if math.isfinite(rec.t_fall) else float(rec.t[-1])
        with anim.at_frame(self.vis, _frame_of(max(t_end, float(rec.t[-1])) + HOLD_END_S, period)) as f:
            f["countdown/bar"].set_property("visible", "boolean", bool(shown_bar))
            for tenth in tenths:
                f[f"labels/ttf_{tenth}"].set_property("visible", "boolean", tenth == shown_label)

    def _gauge(self, anim, rec: Recording, period: float) -> None:
        """A bar for the decision value: right of the zero tick is safe, left is faulty (scale: the largest |value|)."""
        finite = np.isfinite(rec.decision)
        if not finite.any():
            return
        full = float(np.abs(rec.decision[finite]).max()) or 1.0
        shown = None
        for k, (ti, value) in enumerate(zip(rec.t, rec.decision, strict=True)):
            visible = bool(np.isfinite(value))
            with anim.at_frame(self.vis, _frame_of(float(ti), period)) as f:
                if visible != shown:
                    f["gauge/bar"].set_property("visible", "boolean", visible)
                    shown = visible
                if visible or k == 0:
                    length = max(abs(float(value)) / full, 1e-3) * GAUGE_HALF if visible else 1e-3
                    x = length / 2 if (visible and value > 0) else -length / 2
                    f["gauge/bar"].set_transform(_translation(x, 0.0, 0.0))
                    f["gauge/bar"].set_property("scale", "vector3", [length, 1.0, 1.0])

    def _switches(self, anim, rec: Recording, period: float) -> None:
        """``visible`` keys: normal copy until the declaration, amber until the fall, red after; the labels."""
        changes = [(0.0, "normal")]
        if math.isfinite(rec.t_declare) and (not math.isfinite(rec.t_fall) or rec.t_declare < rec.t_fall):
            changes.append((rec.t_declare, "declared"))
        if math.isfinite(rec.t_fall):
            changes.append((rec.t_fall, "fallen"))
        for t, shown in changes:
            with anim.at_frame(self.vis, _frame_of(t, period)) as f:
                for copy in COPIES:
                    f[f"robot/{copy}"].set_property("visible", "boolean", copy == shown)
                f["labels/declared"].set_property("visible", "boolean", shown != "normal" and len(changes) > 1
                                                  and changes[1][1] == "declared")
                f["labels/fell"].set_property("visible", "boolean", shown == "fallen")

    def show(self, rec: Recording, period: float, *, play: bool = True) -> None:
        """Put the labels and the animation of ``rec`` into the visualizer."""
        for copy in COPIES:
            self.vis[f"robot/{copy}"].set_property("visible", copy == "normal")
        self.vis["push"].set_property("visible", False)
        self._label("title", rec.title, 0.6, 2.0, True)
        decision = ""
        if math.isfinite(rec.t_declare):
            k = int(np.argmin(np.abs(rec.t - rec.t_declare)))
            if math.isfinite(rec.decision[k]):
                decision = f", decision {rec.decision[k]:+.2f}"
        self._label("declared", f"declared at {rec.t_declare:.2f} s{decision}", 0.6, 1.8, False)
        self._label("fell", f"fell at {rec.t_fall:.2f} s", 0.6, 1.6, False)
        if np.isfinite(rec.decision).any():
            # The gauge: a unit box scaled along x by the animation, a zero tick, and its caption.
            self.vis["gauge"].set_transform(_translation(-0.7, -0.3, 1.3))
            self.vis["gauge/bar"].set_object(mg.Box([1.0, 0.01, 0.05]), mg.MeshBasicMaterial(color=0x303030))
            self.vis["gauge/bar"].set_property("visible", False)
            self.vis["gauge/zero"].set_object(mg.Box([0.008, 0.01, 0.12]), mg.MeshBasicMaterial(color=0x000000))
            self._label("gauge_caption", "faulty < decision > safe", -0.7, 1.4, True)
        tenths = self._countdown_labels(rec)
        if tenths:
            # The countdown: a unit box scaled along x from the gauge's zero, and one text label per value.
            self.vis["countdown"].set_transform(_translation(-0.7, -0.3, 1.2))
            self.vis["countdown/bar"].set_object(mg.Box([1.0, 0.01, 0.05]), mg.MeshBasicMaterial(color=COUNTDOWN_RGB))
            self.vis["countdown/bar"].set_property("visible", False)
            for tenth in tenths:
                self._label(f"ttf_{tenth}", f"falls in {tenth / 10:.1f} s", -0.7, 1.05, False)
        self.vis.set_animation(self.animation(rec, period), play=play, repetitions=1)


def _translation(x: float, y: float, z: float) -> np.ndarray:
    out = np.eye(4)
    out[:3, 3] = (x, y, z)
    return out


def animation_html(rec: Recording, robot: Robot, period: float) -> str:
    """The self-contained HTML of the animation of ``rec`` (a meshcat server runs only while it is built)."""
    from falldet.viz.server import MeshcatServer

    with MeshcatServer() as server:
        FallAnimation(server.visualizer, robot).show(rec, period)
        return server.visualizer.static_html()


def notebook_iframe(html: str, height: int = 450) -> str:
    """An ``<iframe srcdoc=...>`` that shows a saved animation inline in a notebook."""
    escaped = html.replace("&", "&amp;").replace('"', "&quot;")
    return f'<iframe srcdoc="{escaped}" style="width: 100%; height: {height}px; border: none"></iframe>'
