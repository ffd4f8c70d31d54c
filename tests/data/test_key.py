"""The code part of the data set key (falldet.data.key): the modules the simulation imports, hashed without docs.

Edits are made for real, on a copy of the falldet package in a temporary folder, and the key is computed
against that copy (``package_root``): what changes the key there would change it in the checkout.
"""

from __future__ import annotations

import ast
import functools
import shutil
from pathlib import Path

import pytest

import falldet
from falldet.data.key import (
    code_version,
    engine_identity,
    imported_modules,
    module_closure,
    normalised_source,
    simulation_modules,
)
from falldet.errors import DatasetError
from falldet.robots.packaged import DEFAULT_URDF
from falldet.sim.scenario import simulate

ROOT = Path(falldet.__file__).resolve().parent


@pytest.fixture
def package_copy(tmp_path: Path) -> Path:
    """A copy of the falldet package (sources only) to edit."""
    target = tmp_path / "copy" / "falldet"
    shutil.copytree(ROOT, target, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    return target


def edit_docs(path: Path) -> None:
    """Reword the module's docstring and its first class's or function's, and add comments: code untouched."""
    text = path.read_text(encoding="utf-8")
    tree = ast.parse(text)
    first_def = next(n for n in tree.body if isinstance(n, ast.ClassDef | ast.FunctionDef) and ast.get_docstring(n))
    for node in (tree, first_def):
        doc = ast.get_docstring(node, clean=False)
        assert doc and doc in text, path
        text = text.replace(doc, doc + " Reworded for the test.", 1)
    text = "# a comment added for the test\n" + text.replace("\n\n\n", "\n\n\n# another comment\n", 1)
    path.write_text(text, encoding="utf-8")


def replace_once(path: Path, old: str, new: str) -> None:
    text = path.read_text(encoding="utf-8")
    assert old in text, f"{old!r} is no longer in {path}: pick another edit"
    path.write_text(text.replace(old, new, 1), encoding="utf-8")


def test_docstrings_and_comments_anywhere_and_code_outside_the_simulation_leave_the_key(package_copy):
    """Docstrings and comments in experiments/, learn/ and in the simulator itself (controller.py, in the closure),
    and code in learn/ (not imported by the simulation): the same key."""
    before = code_version(simulate, DEFAULT_URDF, package_copy)
    assert before == code_version(simulate, DEFAULT_URDF)  # the copy hashes as the checkout
    for name in ("experiments/runs/pipeline.py", "learn/features.py", "sim/blocks/controller.py"):
        edit_docs(package_copy / name)
    assert "falldet.sim.blocks.controller" in simulation_modules(simulate, package_copy)
    replace_once(package_copy / "learn" / "features.py", "FEATURES_MAIN", "FEATURES_FIRST")
    (package_copy / "experiments" / "runs" / "new_module.py").write_text("X = 1\n")
    assert code_version(simulate, DEFAULT_URDF, package_copy) == before


def test_a_code_change_in_a_simulator_module_changes_the_key(package_copy):
    before = code_version(simulate, DEFAULT_URDF, package_copy)
    replace_once(package_copy / "sim" / "blocks" / "controller.py", "foot_pitch_ref: float = 0.0",
                 "foot_pitch_ref: float = 0.01")
    changed = code_version(simulate, DEFAULT_URDF, package_copy)
    assert changed != before
    # wherever the simulation's code sits: a new module the scenario imports counts too
    (package_copy / "sim" / "helper.py").write_text("GAIN = 2.0\n")
    replace_once(package_copy / "sim" / "scenario.py", "from __future__ import annotations\n",
                 "from __future__ import annotations\n\nfrom falldet.sim.helper import GAIN\n")
    assert "falldet.sim.helper" in simulation_modules(simulate, package_copy)
    assert code_version(simulate, DEFAULT_URDF, package_copy) != changed


def test_a_module_the_simulation_imports_but_missing_is_an_error(package_copy):
    """A moved module whose importers were not updated cannot give a stale key."""
    (package_copy / "sim" / "contact" / "foot.py").unlink()
    with pytest.raises(DatasetError, match="falldet.sim.contact.foot"):
        code_version(simulate, DEFAULT_URDF, package_copy)


def test_the_urdf_is_in_the_key(tmp_path):
    urdf = tmp_path / "robot.urdf"
    urdf.write_bytes(DEFAULT_URDF.read_bytes() + b"\n")
    assert code_version(simulate, urdf) != code_version(simulate, DEFAULT_URDF)


def test_falldet_s_simulation_modules_are_the_simulator_s_and_the_data_rows_not_learning_or_experiments():
    modules = simulation_modules(simulate)
    for name in ("falldet.sim.scenario", "falldet.robots.model", "falldet.sim.blocks.controller",
                 "falldet.sim.contact.rigid", "falldet.sim.engine.simulator", "falldet.schema",
                 "falldet.data.faults", "falldet.data.variability", "falldet.data.draws", "falldet",
                 "falldet.sim"):
        assert name in modules, name
    # the chunking, caching and locking around the simulation shape no trajectory
    for name in ("falldet.data.generate", "falldet.data.lock", "falldet.data.store", "falldet.data.key"):
        assert name not in modules, name
    for prefix in ("falldet.learn", "falldet.experiments", "falldet.viz", "falldet.logs", "falldet.mujoco"):
        assert not [m for m in modules if m == prefix or m.startswith(prefix + ".")], prefix
    assert all(path.is_file() and path.suffix == ".py" for path in modules.values())


def test_mujoco_s_simulation_modules_are_its_closure():
    """Named by the partial's module (falldet.mujoco.simulate), without importing MuJoCo."""

    def simulate_mujoco() -> None:  # a stand-in: only the module name is read
        ...

    simulate_mujoco.__module__ = "falldet.mujoco.simulate"
    modules = simulation_modules(functools.partial(simulate_mujoco, settings=None))
    assert {"falldet.mujoco.simulate", "falldet.mujoco.model", "falldet.mujoco.config",
            "falldet.sim.scenario"} <= set(modules)
    assert not [m for m in modules if m.startswith(("falldet.experiments", "falldet.learn", "falldet.viz"))]


def test_the_normalised_source_ignores_docs_and_layout_only(tmp_path):
    a, b, c = tmp_path / "a.py", tmp_path / "b.py", tmp_path / "c.py"
    a.write_text('"""Doc."""\nimport math\n\n\ndef f(x):\n    """Doc."""\n    return math.sqrt(x)  # root\n')
    b.write_text("import math\ndef f(x): return math.sqrt(x)\n")
    c.write_text("import math\ndef f(x): return math.sqrt(x + 0)\n")
    assert normalised_source(a) == normalised_source(b) != normalised_source(c)


def test_imports_are_found_inside_functions_relative_and_not_under_type_checking():
    source = (
        "from typing import TYPE_CHECKING\n"
        "from . import config\n"
        "from ..robots.model import Robot\n"
        "if TYPE_CHECKING:\n"
        "    from falldet.learn.windows import Windows\n"
        "else:\n"
        "    import falldet.errors\n"
        "def f():\n"
        "    from falldet.sim.blocks import controller\n"
    )
    found = imported_modules("falldet.sim.scenario", ast.parse(source), False)
    assert found == {"falldet", "falldet.sim", "falldet.sim.config", "falldet.robots", "falldet.robots.model",
                     "falldet.errors", "falldet.sim.blocks", "falldet.sim.blocks.controller"}
    assert set(module_closure(["falldet.errors"])) == {"falldet", "falldet.errors"}


def test_the_engine_is_named_with_what_a_partial_binds():
    from falldet.sim.config import SimConfig

    plain = engine_identity(simulate)
    assert plain == {"function": "falldet.sim.scenario.simulate", "args": [], "keywords": {}}
    bound = engine_identity(functools.partial(simulate, controller_robot=None, extra=SimConfig()))
    assert bound["function"] == plain["function"] and bound["keywords"]["extra"]["t_final"] == SimConfig().t_final
