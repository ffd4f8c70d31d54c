"""MuJoCo as a second, independent simulator: the same robot and scenarios, written as logs (docs/mujoco.md).

Needs the optional extra ``falldet[mujoco]``. This layer may import ``falldet.data`` and
``falldet.sim`` (it reuses their fault draws, controller law, sensor models and fall check).
"""
