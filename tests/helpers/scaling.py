"""A geometrically and dynamically scaled copy of biped4: its URDF and the scenario that moves it like biped4.

Every length times lam and every mass times mu; pushed by mu times the force for sqrt(lam) times
as long, with the gains of :func:`falldet.robots.gains.similar_gains`, it moves as biped4 does on a
clock slowed by sqrt(lam) (``tests/robots/test_gains.py`` checks it; ``tests/experiments/test_transfer.py`` uses it
for the dimensionless features).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import replace
from pathlib import Path

import numpy as np

from falldet.robots.gains import Gains, similar_gains
from falldet.robots.model import Robot, standing_state
from falldet.sim.config import ScenarioConfig

LAM, MU = 0.5, 0.2  # a 0.875 m, 15 kg biped4


def scaled_urdf(source: Path, target: Path, lam: float, mu: float) -> Path:
    """biped4 with lengths times lam, masses times mu (inertias times mu lam^2); angles and limits of angles kept."""
    tree = ET.parse(source)
    for element in tree.iter():
        if element.tag == "origin" and "xyz" in element.attrib:
            element.set("xyz", " ".join(str(lam * float(v)) for v in element.get("xyz").split()))
        elif element.tag == "box":
            element.set("size", " ".join(str(lam * float(v)) for v in element.get("size").split()))
        elif element.tag in ("cylinder", "sphere"):
            for key in ("radius", "length"):
                if key in element.attrib:
                    element.set(key, str(lam * float(element.get(key))))
        elif element.tag == "mass":
            element.set("value", str(mu * float(element.get("value"))))
        elif element.tag == "inertia":
            for key in element.attrib:
                element.set(key, str(mu * lam**2 * float(element.get(key))))
    tree.write(target)
    return target


def reference_config() -> ScenarioConfig:
    cfg = ScenarioConfig()
    cfg.fault = replace(cfg.fault, magnitude=650.0, onset=2.0)  # falls (threshold about 610 N)
    cfg.sim = replace(cfg.sim, t_final=5.0, record_period=0.01)
    return cfg


def scaled_config(cfg: ScenarioConfig, urdf: Path, robot: Robot, reference: Robot) -> ScenarioConfig:
    """The same scenario for the scaled robot: forces times mu, times times sqrt(lam), gains by the rule."""
    time = math.sqrt(LAM)
    c = cfg.controller
    q_ref = standing_state(reference, np.asarray(c.q_ref))
    gains = similar_gains(robot, q_ref, reference, q_ref, Gains(tuple(c.kp), tuple(c.kd), c.d_com, c.k_foot, c.d_foot))
    controller = replace(c, kp=list(gains.kp), kd=list(gains.kd), d_com=gains.d_com, k_foot=gains.k_foot,
                         d_foot=gains.d_foot, torque_limit=[MU * LAM * t for t in c.torque_limit],
                         com_x_ref=LAM * c.com_x_ref)
    return replace(
        cfg, robot=replace(cfg.robot, urdf=str(urdf)), controller=controller,
        fault=replace(cfg.fault, magnitude=MU * cfg.fault.magnitude, onset=time * cfg.fault.onset,
                      duration=time * 0.075),
        prepush=replace(cfg.prepush, magnitude=MU * cfg.prepush.magnitude, onset=time * cfg.prepush.onset,
                        duration=time * cfg.prepush.duration),
        monitor=replace(cfg.monitor, lift_height=LAM * cfg.monitor.lift_height,
                        liftoff_height=LAM * cfg.monitor.liftoff_height),
        sim=replace(cfg.sim, t_final=time * cfg.sim.t_final, record_period=time * cfg.sim.record_period,
                    max_step=time * cfg.sim.max_step, atol=LAM * cfg.sim.atol),
        plant=replace(cfg.plant, baumgarte=cfg.plant.baumgarte / time),
    )
