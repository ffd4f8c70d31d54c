"""MuJoCo as a second, independent simulator: the same robot and scenarios (docs/mujoco.md).

Needs the optional extra ``falldet[mujoco]``. The package is the MuJoCo model (``model.py``), its settings
(``config.py``) and a simulate function (``simulate.py``, a :class:`~falldet.sim.trajectory.SimulateFn`) that
reuses ``falldet.sim``'s controller law, pushes, sensor models and fall check. Data sets and log folders are
made from it by the layers above: :mod:`falldet.data.generate` takes the simulate function, and
``+experiment=mujoco_logs`` (:mod:`falldet.experiments.runs.mujoco_logs`) writes the log folder.
"""
