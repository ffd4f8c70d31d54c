"""The code part of a data set's key: the source of every falldet module a simulation runs, and the URDF.

A data set is only as current as the code that simulated it. Which code that is follows from the import
graph: the simulate function's module (falldet's :func:`~falldet.sim.scenario.simulate`, MuJoCo's
``falldet.mujoco.simulate.simulate_mujoco``, or any other :class:`~falldet.sim.trajectory.SimulateFn`) and the
data modules that shape a trajectory (:data:`TRAJECTORY_MODULES`: the fault draws, the robot variation and
:mod:`falldet.data.draws`, a draw's scenario and row; not generate's chunking, caching and locking), and every
falldet module they import, transitively. The modules are found by parsing their
source with :mod:`ast` (nothing is imported): every ``import`` and ``from ... import`` anywhere in a module's
body (inside functions too, as those run during a simulation; not under ``if TYPE_CHECKING:``, which never
runs), relative ones resolved, and the parent packages of each module found (their ``__init__`` runs first).

Each module is hashed in a normalised form, its syntax tree without docstrings (comments are not in the
tree), so documenting the simulator keeps every cached data set; editing code in any module the simulation
imports gives a new key, wherever that module sits. Code the simulation does not import (learning,
experiments, the viewer) never enters the key.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import sys
from collections.abc import Iterable
from dataclasses import asdict, is_dataclass
from pathlib import Path
from typing import Any

from falldet import PACKAGE_DIR
from falldet.errors import DatasetError

PACKAGE = "falldet"
#: The data modules that shape a trajectory besides the engine: the fault draws, the robot variation and
#: :mod:`falldet.data.generate`'s scenario of a draw, its row and its chunk files.
TRAJECTORY_MODULES: tuple[str, ...] = ("falldet.data.faults", "falldet.data.variability", "falldet.data.draws")


def simulate_function(simulate_fn: Any) -> Any:
    """The function under any :func:`functools.partial` layers (what names the engine)."""
    while isinstance(simulate_fn, functools.partial):
        simulate_fn = simulate_fn.func
    return simulate_fn


def _jsonable(value: Any) -> Any:
    """A partial's argument as the key records it: a config dataclass by its fields, anything else as it is."""
    return asdict(value) if is_dataclass(value) and not isinstance(value, type) else value


def engine_identity(simulate_fn: Any) -> dict[str, Any]:
    """The simulate function's qualified name and the arguments a partial binds (e.g. MuJoCo's ``settings``)."""
    function = simulate_function(simulate_fn)
    name = getattr(function, "__qualname__", type(function).__qualname__)
    args: list[Any] = []
    keywords: dict[str, Any] = {}
    layers = []
    while isinstance(simulate_fn, functools.partial):
        layers.append(simulate_fn)
        simulate_fn = simulate_fn.func
    for layer in reversed(layers):  # the innermost partial's arguments come first, outer keywords override
        args.extend(_jsonable(a) for a in layer.args)
        keywords.update({k: _jsonable(v) for k, v in layer.keywords.items()})
    return {"function": f"{function.__module__}.{name}", "args": args, "keywords": keywords}


def module_file(name: str, package_root: Path = PACKAGE_DIR) -> Path | None:
    """The source file of module ``name`` (a package's ``__init__.py``); falldet's are looked up under
    ``package_root`` (the ``falldet`` folder), another package's module by its loaded ``__file__``."""
    if in_falldet(name):
        base = Path(package_root).joinpath(*name.split(".")[1:])
        for path in (base / "__init__.py", base.with_suffix(".py")):
            if path.is_file():
                return path
        return None
    file = getattr(sys.modules.get(name), "__file__", None)
    return Path(file) if file and file.endswith(".py") else None


def _is_type_checking(node: ast.AST) -> bool:
    """``if TYPE_CHECKING:`` or ``if typing.TYPE_CHECKING:`` (a block that never runs)."""
    test = node.test if isinstance(node, ast.If) else None
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _import_nodes(nodes: Iterable[ast.AST]) -> Iterable[ast.Import | ast.ImportFrom]:
    """Every import statement in or under ``nodes``, skipping the bodies of ``if TYPE_CHECKING:`` (not their
    ``else``)."""
    for node in nodes:
        if isinstance(node, ast.Import | ast.ImportFrom):
            yield node
        elif _is_type_checking(node):
            yield from _import_nodes(node.orelse)
        else:
            yield from _import_nodes(ast.iter_child_nodes(node))


def in_falldet(name: str) -> bool:
    """Whether ``name`` is falldet or one of its modules."""
    return name == PACKAGE or name.startswith(PACKAGE + ".")


def _with_parents(name: str) -> set[str]:
    """``a.b.c`` -> ``{a, a.b, a.b.c}``: importing a module runs its parent packages first."""
    parts = name.split(".")
    return {".".join(parts[: i + 1]) for i in range(len(parts))}


def imported_modules(name: str, tree: ast.Module, is_package: bool, package_root: Path = PACKAGE_DIR) -> set[str]:
    """The falldet modules module ``name`` (parsed as ``tree``) imports, with their parent packages.

    ``from X import y`` imports ``X.y`` when that is a module, else the name ``y`` of ``X``.
    """
    package = name if is_package else name.rpartition(".")[0]
    found: set[str] = set()
    for node in _import_nodes(tree.body):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        else:
            if node.level:
                base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            targets = [source] + [f"{source}.{alias.name}" for alias in node.names
                                  if module_file(f"{source}.{alias.name}", package_root) is not None]
        for target in targets:
            if in_falldet(target):
                found |= _with_parents(target)
    return found


def module_closure(roots: Iterable[str], package_root: Path = PACKAGE_DIR) -> dict[str, Path]:
    """Every module the ``roots`` import, transitively, with the roots and all their parent packages: name -> file.

    A falldet module named by an import but missing under ``package_root`` is a DatasetError (a stale key
    would be worse than none); a root outside falldet contributes its own file and the falldet modules it imports.
    """
    found: dict[str, Path] = {}
    todo = sorted(set().union(*(_with_parents(r) if in_falldet(r) else {r} for r in roots)))
    while todo:
        name = todo.pop()
        if name in found:
            continue
        path = module_file(name, package_root)
        if path is None:
            if in_falldet(name):
                raise DatasetError(f"the data set key needs module {name}, which is not under {package_root}")
            continue  # a package outside falldet that is not loaded from source: nothing to hash
        found[name] = path
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        todo.extend(m for m in imported_modules(name, tree, path.name == "__init__.py", package_root)
                    if m not in found)
    return dict(sorted(found.items()))


def _strip_docstrings(tree: ast.Module) -> ast.Module:
    """The tree without the docstrings of the module, its classes and functions (in place)."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) and isinstance(
                    first.value.value, str):
                node.body = node.body[1:]
    return tree


def _canonical(node: Any) -> str:
    """A syntax tree as text: node types and fields, no positions, unset fields left out (so the text does not
    follow :func:`ast.dump`'s formatting, which changed across Python versions)."""
    if isinstance(node, ast.AST):
        fields = ",".join(f"{key}={_canonical(value)}" for key, value in ast.iter_fields(node)
                          if value is not None and not (isinstance(value, list) and not value))
        return f"{type(node).__name__}({fields})"
    if isinstance(node, list):
        return "[" + ",".join(_canonical(item) for item in node) + "]"
    return repr(node)


def normalised_source(path: Path) -> str:
    """The module at ``path`` as hashed: its syntax tree without docstrings; comments and layout do not count."""
    return _canonical(_strip_docstrings(ast.parse(Path(path).read_text(encoding="utf-8"), filename=str(path))))


def simulation_modules(simulate_fn: Any, package_root: Path = PACKAGE_DIR) -> dict[str, Path]:
    """The modules a data set of ``simulate_fn`` depends on: its module's and :data:`TRAJECTORY_MODULES`' closure."""
    return module_closure([simulate_function(simulate_fn).__module__, *TRAJECTORY_MODULES], package_root)


def code_version(simulate_fn: Any, urdf: Path, package_root: Path = PACKAGE_DIR) -> str:
    """Hash of the normalised source of :func:`simulation_modules` (each under its name) and the URDF's bytes."""
    digest = hashlib.sha256()
    for name, path in simulation_modules(simulate_fn, package_root).items():
        digest.update(f"{name}\n".encode())
        digest.update(hashlib.sha256(normalised_source(path).encode()).digest())
    digest.update(Path(urdf).read_bytes())
    return digest.hexdigest()[:16]


__all__ = ["TRAJECTORY_MODULES", "code_version", "engine_identity", "imported_modules", "in_falldet",
           "module_closure", "module_file", "normalised_source", "simulate_function", "simulation_modules"]
