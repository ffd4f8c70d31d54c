"""The import rule (docs/ARCHITECTURE.md): experiments -> learn, logs, data, viz, mujoco; logs -> learn;
mujoco -> sim; data -> sim; sim, learn, viz -> robots; every layer -> the shared base (falldet/__init__,
errors, checks, schema, parallel); the base imports no layer.

Checked statically: every module under falldet/ is parsed with ``ast`` and every ``import`` and
``from ... import`` in it (absolute or relative, at module level or inside a function, a class, a
``try`` or an ``if TYPE_CHECKING:`` block) is an edge that must follow the rule. Imports under
``TYPE_CHECKING`` count: an annotation naming a higher layer's type is still a dependency upward.
The rule is transitive (experiments reaches sim through data). So a detector is usable on a real
robot's logs without the simulator. What the AST cannot see, that the CLI starts without
scikit-learn and Dask, is checked at run time in a fresh interpreter.
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from collections.abc import Set
from pathlib import Path

import pytest

import falldet

ROOT = Path(falldet.__file__).resolve().parent
#: The shared base, importable by every layer and importing no layer (one line per module).
BASE: frozenset[str] = frozenset({
    "falldet",
    "falldet.errors",
    "falldet.checks",
    "falldet.schema",
    "falldet.parallel",
})
#: Layer -> the layers it may import directly (besides BASE and itself); what those may import, it may too.
LAYERS: dict[str, tuple[str, ...]] = {
    "falldet.experiments": ("falldet.learn", "falldet.logs", "falldet.data", "falldet.viz", "falldet.mujoco"),
    "falldet.logs": ("falldet.learn",),
    "falldet.mujoco": ("falldet.sim",),
    "falldet.data": ("falldet.sim",),
    "falldet.sim": ("falldet.robots",),
    "falldet.learn": ("falldet.robots",),
    "falldet.viz": ("falldet.robots",),
    "falldet.robots": (),
}
#: Entry points above every layer: they may import anything.
ENTRY_POINTS: frozenset[str] = frozenset({"falldet.run"})


def module_name(path: Path) -> str:
    """``falldet/learn/detectors/__init__.py`` -> ``falldet.learn.detectors``."""
    parts = path.relative_to(ROOT.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def all_modules() -> dict[str, Path]:
    """Every falldet module found on disk (nothing imported), by dotted name."""
    return {module_name(path): path for path in sorted(ROOT.rglob("*.py"))}


MODULES = all_modules()


def imported_modules(source: str, module: str, is_package: bool, known: Set[str] = frozenset()) -> set[str]:
    """The falldet modules ``source`` (the text of ``module``) imports anywhere in its body.

    ``from X import y`` counts as an import of ``X.y`` when that is a module in ``known``, else of ``X``.
    """
    package = module if is_package else module.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            for alias in node.names:
                found.add(f"{target}.{alias.name}" if f"{target}.{alias.name}" in known else target)
    return {m for m in found if m == "falldet" or m.startswith("falldet.")}


def in_package(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


def layer_of(module: str) -> str | None:
    """The layer a module belongs to, "base", "entry point", or None when the rule does not place it."""
    if module in BASE:
        return "base"
    if module in ENTRY_POINTS:
        return "entry point"
    return next((layer for layer in LAYERS if in_package(module, layer)), None)


def reachable(layer: str) -> set[str]:
    """The layers ``layer`` may import: itself and the transitive closure of LAYERS."""
    seen, todo = {layer}, [layer]
    while todo:
        for lower in LAYERS[todo.pop()]:
            if lower not in seen:
                seen.add(lower)
                todo.append(lower)
    return seen


def violations(module: str, imports: set[str]) -> list[str]:
    """The imports of ``module`` that run upward (or sideways) against the rule."""
    layer = layer_of(module)
    if layer == "entry point":
        return []
    if layer == "base":
        return sorted(m for m in imports if m not in BASE)
    allowed = reachable(layer)
    return sorted(m for m in imports if m not in BASE and not any(in_package(m, p) for p in allowed))


def imports_of(module: str) -> set[str]:
    path = MODULES[module]
    return imported_modules(path.read_text(encoding="utf-8"), module, path.name == "__init__.py", set(MODULES))


@pytest.mark.parametrize("module", sorted(MODULES))
def test_module_imports_only_the_layers_below(module):
    assert layer_of(module) is not None, f"{module} is in no layer: add it to BASE, LAYERS or ENTRY_POINTS"
    bad = violations(module, imports_of(module))
    assert not bad, f"{module} ({layer_of(module)}) imports {bad}"


def test_every_base_module_exists():
    assert BASE <= set(MODULES) and ENTRY_POINTS <= set(MODULES)


def test_the_scan_sees_imports_inside_functions_relative_ones_and_type_checking():
    """The checker itself can fail: upward imports hidden where an import-time check would not see them."""
    source = (
        "from typing import TYPE_CHECKING\n"
        "from . import scenario\n"
        "if TYPE_CHECKING:\n"
        "    from falldet.learn.windows import Windows\n"
        "def f():\n"
        "    from ..experiments import runner\n"
        "    import falldet.viz.server\n"
        "    return runner\n"
    )
    known = {"falldet.sim.scenario", "falldet.experiments.runner"}
    found = imported_modules(source, "falldet.sim.plant", False, known)
    assert found == {"falldet.sim.scenario", "falldet.learn.windows", "falldet.experiments.runner",
                     "falldet.viz.server"}
    assert violations("falldet.sim.plant", found) == ["falldet.experiments.runner", "falldet.learn.windows",
                                                      "falldet.viz.server"]
    assert violations("falldet.errors", {"falldet.schema", "falldet.sim"}) == ["falldet.sim"]
    assert violations("falldet.experiments.runner", {"falldet.sim.scenario", "falldet.learn"}) == []
    assert violations("falldet.learn.features", {"falldet.sim.blocks.sensors", "falldet.robots.model"}) == [
        "falldet.sim.blocks.sensors"]
    assert violations("falldet.learn.features", {"falldet.logs.tables"}) == ["falldet.logs.tables"]
    assert violations("falldet.robots.model", {"falldet.sim.config"}) == ["falldet.sim.config"]
    # a package's own relative import resolves inside the package
    assert imported_modules("from .svm import SVMDetector\n", "falldet.learn.detectors", True) == {
        "falldet.learn.detectors.svm"}


def test_the_learning_layer_really_was_checked():
    """The parametrisation above covers every learn module, the detectors and the evaluation loop among them."""
    for module in ("falldet.learn.detectors", "falldet.learn.detectors.ward", "falldet.learn.evaluation",
                   "falldet.learn.metrics.outcomes", "falldet.learn.model_selection.splits",
                   "falldet.learn.model_selection.tlt_search", "falldet.learn.config"):
        assert module in MODULES and layer_of(module) == "falldet.learn"


def external_imports(module: str) -> set[str]:
    """The top-level names of every package ``module`` imports anywhere in its body (falldet's own included)."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(MODULES[module].read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            found.add(node.module.split(".")[0])
    return found


def test_learning_reads_no_recordings_robots_stand_alone_and_sim_does_not_reduce():
    """The three rules the layout is for: learn imports neither falldet.logs nor rosbags; robots imports only the
    base (falldet, errors, schema, parallel); no simulator module imports the 3D -> planar reduction."""
    for module in MODULES:
        imports = imports_of(module)
        if in_package(module, "falldet.learn"):
            assert not any(in_package(m, "falldet.logs") for m in imports), module
            assert "rosbags" not in external_imports(module), module
        if in_package(module, "falldet.robots"):
            assert all(m in BASE or in_package(m, "falldet.robots") for m in imports), (module, imports)
        if in_package(module, "falldet.sim"):
            assert not any(in_package(m, "falldet.robots.reduce") for m in imports), (module, imports)
    assert any(in_package(m, "falldet.logs") for m in MODULES) and any(in_package(m, "falldet.robots") for m in MODULES)


def loaded_by(module: str) -> list[str]:
    """Modules of falldet, scikit-learn, Pinocchio and Dask loaded by ``import module`` in a fresh interpreter."""
    code = (
        f"import json, sys, {module}; TOPS = ('falldet', 'sklearn', 'pinocchio', 'dask', 'distributed'); "
        "print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] in TOPS)))"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    return json.loads(result.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("module", ["falldet.learn.config", "falldet.run", "falldet.parallel"])
def test_light_modules_do_not_load_scikit_learn(module):
    """The evaluation config (the Hydra ``eval`` node), the CLI entry point and the parallel back ends start
    without scikit-learn and without Dask (imported only when ``parallel.backend=dask`` is entered)."""
    loaded = loaded_by(module)
    assert not [m for m in loaded if m.startswith("sklearn")], f"import {module} loads scikit-learn"
    assert not [m for m in loaded if m.split(".")[0] in ("dask", "distributed")], f"import {module} loads Dask"
    if module == "falldet.learn.config":
        assert [m for m in loaded if m.split(".")[0] == "falldet"] == ["falldet", "falldet.checks", "falldet.errors",
                                                                         "falldet.learn", "falldet.learn.config"]
