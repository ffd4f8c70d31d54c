"""The job table: every +experiment=NAME has a conf file and a runner of the one signature."""

from __future__ import annotations

import inspect

import pytest

from falldet import CONF_DIR
from falldet.experiments.app.jobs import JOBS, job_runner


def test_every_experiment_file_names_a_job_of_the_table() -> None:
    names = {path.stem for path in (CONF_DIR / "experiment").glob("*.yaml")}
    jobs = {line.split(":", 1)[1].strip() for path in (CONF_DIR / "experiment").glob("*.yaml")
            for line in path.read_text().splitlines() if line.startswith("job:")}
    assert jobs == set(JOBS) and names == set(JOBS)


@pytest.mark.parametrize("name", sorted(JOBS))
def test_every_job_resolves_to_a_runner_of_cfg_run_dir_config_yaml(name: str) -> None:
    runner = job_runner(name)
    assert callable(runner)
    assert list(inspect.signature(runner).parameters)[:3] == ["cfg", "run_dir", "config_yaml"], JOBS[name]


def test_an_unknown_job_is_a_key_error() -> None:
    with pytest.raises(KeyError):
        job_runner("no_such_job")
