"""Shared fixtures: the real Pinocchio robot, a quick scenario config, the app config composed in-process, and
the session's one small experiment run (its working directory and data set shared by every test that needs them).

Helpers that are not fixtures (synthetic data, settings, the CLI runner) live in ``tests/helpers``.
"""

from __future__ import annotations

import copy
import json
import re
from collections.abc import Callable
from pathlib import Path

import pytest
from helpers.cli import SMALL, run_app, strict_json
from hydra import compose, initialize_config_dir
from omegaconf import DictConfig, OmegaConf

from falldet import CONF_DIR
from falldet.data.generate import dataset_lock
from falldet.experiments.app.config import RunConfig, register_configs
from falldet.robots.model import Robot
from falldet.sim.config import ScenarioConfig

#: Overrides that shrink a run for tests: a tiny data set, a short single trajectory (a test's own overrides win).
TINY: tuple[str, ...] = ("dataset.n_per_fault=2", "dataset.chunk_size=2", "parallel.n_jobs=1", "dataset.t_final=4.5",
                         "sim.t_final=1.0")


@pytest.fixture(scope="session")
def robot() -> Robot:
    return Robot.from_urdf()


@pytest.fixture
def make_cfg():
    """A scenario config with dotted-key overrides, e.g. make_cfg(**{"fault.magnitude": 600})."""

    def make(**overrides) -> ScenarioConfig:
        cfg = copy.deepcopy(ScenarioConfig())
        for dotted, value in overrides.items():
            group, key = dotted.split(".")
            setattr(getattr(cfg, group), key, value)
        return cfg

    return make


@pytest.fixture(scope="session")
def compose_config() -> Callable[..., DictConfig]:
    """The app config of ``python -m falldet.run OVERRIDES``, composed in-process with Hydra's compose API.

    Raises what Hydra raises on a bad override (``ConfigCompositionException`` with the
    OmegaConf error as its cause), before any job runs.
    """
    register_configs()  # as importing falldet.run does

    def compose_config_(*overrides: str) -> DictConfig:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base=None):
            return compose(config_name="config", overrides=list(overrides))

    return compose_config_


@pytest.fixture
def run_config(compose_config, tmp_path: Path) -> Callable[..., RunConfig]:
    """The typed RunConfig of overrides, shrunk by :data:`TINY`, its data sets cached under ``tmp_path/datasets``."""

    def run_config_(*overrides: str) -> RunConfig:
        cfg = compose_config(*TINY, f"dataset.root={tmp_path / 'datasets'}", *overrides)
        return OmegaConf.to_object(cfg)

    return run_config_


@pytest.fixture(scope="session")
def workdir(tmp_path_factory, request) -> Path:
    """One working directory for the session, shared by pytest-xdist workers (their base temp dirs are siblings)."""
    base = tmp_path_factory.getbasetemp()
    root = base.parent if hasattr(request.config, "workerinput") else base
    path = root / "experiment"
    path.mkdir(exist_ok=True)
    return path


@pytest.fixture(scope="session")
def shared_datasets(workdir) -> Path:
    """The session's data set cache: the small run's 40 + 40 trajectories, simulated once for every test."""
    return workdir / "datasets"


@pytest.fixture(scope="session")
def small_run(workdir, shared_datasets) -> dict:
    """Run ``+experiment=abrupt`` in the small configuration once (per session, across xdist workers).

    Returns ``{"dir", "stdout", "results"}``. The data set is cached under ``shared_datasets``;
    a file lock makes the other workers wait for the first one's run and reuse it.
    """
    return cached_run(workdir, "small_run", "+experiment=abrupt", *SMALL, f"dataset.root={shared_datasets}")


@pytest.fixture(scope="session")
def ttf_run(workdir, shared_datasets) -> dict:
    """``+experiment=both eval.ttf=true`` in the small configuration, once per session (as :func:`small_run`)."""
    return cached_run(workdir, "ttf_run", "+experiment=both", "eval.ttf=true", *SMALL,
                      f"dataset.root={shared_datasets}")


@pytest.fixture(scope="session")
def rules_run(workdir, shared_datasets) -> dict:
    """``+experiment=both`` with the threshold baseline and the three model-based rules, small, once per session."""
    return cached_run(workdir, "rules_run", "+experiment=both",
                      "detectors=[threshold,capture_point,edge_time,cop_edge]", *SMALL,
                      f"dataset.root={shared_datasets}")


@pytest.fixture(scope="session")
def whole_run(workdir, shared_datasets) -> dict:
    """``+experiment=both robot=g1_3d``: the whole G1 from every direction, 16 + 16 pushes, 2 folds, once per
    session (as :func:`small_run`)."""
    return cached_run(workdir, "whole_run", "+experiment=both", "robot=g1_3d", "dataset.n_per_fault=16",
                      "eval.n_folds=2", "eval.tlt_step=0.3", "dataset.chunk_size=4",
                      "detectors=[svm,threshold,capture_point]", f"dataset.root={shared_datasets}")


#: The whole G1 measured (sensors=realistic), small: the training run, export and logs of tests/experiments/
#: test_detect_whole.py share its data set.
WHOLE_REALISTIC: tuple[str, ...] = ("robot=g1_3d", "sensors=realistic", "dataset.n_per_fault=16",
                                    "dataset.chunk_size=4")


@pytest.fixture(scope="session")
def whole_realistic_run(workdir, shared_datasets) -> dict:
    """``+experiment=both robot=g1_3d sensors=realistic``: 16 + 16 measured pushes from every direction, 2 folds,
    SVM, threshold and the capture point, once per session (as :func:`small_run`)."""
    return cached_run(workdir, "whole_realistic_run", "+experiment=both", *WHOLE_REALISTIC, "eval.n_folds=2",
                      "eval.tlt_step=0.3", "detectors=[svm,threshold,capture_point]", f"dataset.root={shared_datasets}")


def cached_run(workdir: Path, name: str, *overrides: str) -> dict:
    """One CLI run per session and name, shared by the xdist workers through a marker file under a lock:
    its run dir, stdout and results.json."""
    with dataset_lock(workdir, name):
        marker = workdir / f"{name}.json"
        if not marker.exists():
            result = run_app(workdir, *overrides)
            assert result.returncode == 0, result.stderr[-3000:]
            match = re.search(r"^run dir: (.+)$", result.stdout, re.MULTILINE)
            assert match, result.stdout
            marker.write_text(json.dumps({"dir": match.group(1), "stdout": result.stdout}))
        info = json.loads(marker.read_text())
    run_dir = Path(info["dir"])
    return {"dir": run_dir, "stdout": info["stdout"], "results": strict_json(run_dir / "results.json")}
