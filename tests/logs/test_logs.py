"""The log format (docs/logs.md): reading, the checks' one-line errors, and the causal resampling.

The tables here are written to disk as a user would (Parquet, CSV, folders); the
resampling is checked against its definition (the last sample at or before each
instant), for causality (changing the future changes nothing before it), and the
joint rates against the Sensors block of a real simulation.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from falldet.errors import DatasetError
from falldet.logs.resample import add_contact_modes, add_joint_rates, resample, sample_instants
from falldet.logs.tables import check_logs, read_logs, read_outcomes, required_columns, samples_to_logs
from falldet.schema import (
    LOG_MEASURED_COLUMNS,
    LOG_OPTIONAL_MEASURED_COLUMNS,
    LOG_OUTCOME_COLUMNS,
    LOG_TRUE_STATE_COLUMNS,
    MEASURED_COLUMNS,
    ContactMode,
)
from falldet.sim.blocks.sensors import SensorsConfig
from falldet.sim.scenario import simulate

T = 0.03


def log_table(tid: int = 0, *, rate: float = 100.0, duration: float = 3.0, seed: int = 0) -> pd.DataFrame:
    """A measured log of one trajectory at ``rate`` Hz: the values are random (the checks do not look at them)."""
    rng = np.random.default_rng([seed, tid])
    t = np.arange(round(duration * rate)) / rate
    data = {"trajectory_id": tid, "t": t}
    data |= {c: rng.normal(size=t.size) for c in LOG_MEASURED_COLUMNS}
    return pd.DataFrame(data)


def outcomes(ids, fell=False) -> pd.DataFrame:
    return pd.DataFrame({"trajectory_id": list(ids), "fault_type": "abrupt", "onset": 2.5, "fell": fell,
                         "t_fall": np.nan if not fell else 2.9})


def write(frame: pd.DataFrame, path) -> None:
    frame.to_parquet(path, index=False) if path.suffix == ".parquet" else frame.to_csv(path, index=False)


def test_a_file_or_a_folder_of_parquet_and_csv_with_outcomes_beside(tmp_path) -> None:
    folder = tmp_path / "logs"
    folder.mkdir()
    write(log_table(0), folder / "a.parquet")
    write(pd.concat([log_table(1), log_table(2)]), folder / "b.csv")
    write(outcomes([0, 1, 2]), folder / "outcomes.csv")
    logs = read_logs(folder)
    assert [p.name for p in logs.files] == ["a.parquet", "b.csv"]
    assert logs.trajectory_ids.tolist() == [0, 1, 2]
    assert logs.outcomes is not None and logs.outcomes["fell"].dtype == bool and len(logs.outcomes) == 3
    assert check_logs(logs, "realistic", T) == LOG_MEASURED_COLUMNS
    # the CSV's values read back as written
    np.testing.assert_allclose(logs.samples.loc[logs.samples.trajectory_id == 2, "meas_knee"],
                               log_table(2)["meas_knee"], rtol=1e-15)
    single = read_logs(folder / "a.parquet", folder / "outcomes.csv")
    assert single.trajectory_ids.tolist() == [0] and single.outcomes is not None
    assert read_logs(folder / "a.parquet").outcomes is None


def one_line_error(tmp_path, frame: pd.DataFrame, *, sensing: str = "realistic", name: str = "log.csv",
                   table_outcomes: pd.DataFrame | None = None) -> str:
    path = tmp_path / name
    write(frame, path)
    other = None
    if table_outcomes is not None:
        other = tmp_path / "outcomes.parquet"
        write(table_outcomes, other)
    with pytest.raises(DatasetError) as info:
        check_logs(read_logs(path, other), sensing, T)
    message = str(info.value)
    assert "\n" not in message
    return message


def test_each_bad_log_gets_one_line_naming_the_fault(tmp_path) -> None:
    good = log_table(7)
    message = one_line_error(tmp_path, good.drop(columns=["meas_imu_rate", "meas_f_toe_z"]))
    assert "['meas_imu_rate', 'meas_f_toe_z']" in message and "sensors=realistic" in message
    swapped = good.copy()
    swapped.loc[40, "t"], swapped.loc[41, "t"] = swapped.loc[41, "t"], swapped.loc[40, "t"]
    message = one_line_error(tmp_path, swapped)
    assert "trajectory 7, row 41" in message and "time goes backwards" in message
    repeated = good.copy()
    repeated.loc[12, "t"] = repeated.loc[11, "t"]
    assert "trajectory 7, row 12" in one_line_error(tmp_path, repeated)
    nan = good.copy()
    nan.loc[33, "meas_hip"] = np.nan
    message = one_line_error(tmp_path, nan, name="nan.parquet")
    assert "log nan.parquet, trajectory 7, row 33: column meas_hip" in message and "finite" in message
    inf = good.copy()
    inf.loc[5, "meas_f_heel_z"] = np.inf
    assert "row 5: column meas_f_heel_z is inf" in one_line_error(tmp_path, inf, name="inf.parquet")
    text = good.astype({"meas_knee": object})
    text.loc[9, "meas_knee"] = "broken"
    assert "row 9: column meas_knee is 'broken'" in one_line_error(tmp_path, text, name="text.csv")
    message = one_line_error(tmp_path, log_table(3, rate=25.0))
    assert "trajectory 3 is sampled at 25 Hz" in message and "33 Hz" in message
    holed = good.drop(index=range(100, 110))
    assert "a hole of 0.11 s" in one_line_error(tmp_path, holed)
    assert "has 1 sample" in one_line_error(tmp_path, good.iloc[:1])
    message = one_line_error(tmp_path, good, table_outcomes=outcomes([8]))
    assert "no row for trajectories [7]" in message


def test_reading_refuses_what_is_not_a_log(tmp_path) -> None:
    folder = tmp_path / "logs"
    folder.mkdir()
    with pytest.raises(DatasetError, match="holds no .parquet or .csv log"):
        read_logs(folder)
    with pytest.raises(DatasetError, match="no such file or folder"):
        read_logs(tmp_path / "absent")
    (tmp_path / "log.txt").write_text("t\n")
    with pytest.raises(DatasetError, match="a log is a .parquet or .csv file"):
        read_logs(tmp_path / "log.txt")
    write(log_table(0), folder / "a.parquet")
    write(log_table(0), folder / "b.parquet")
    with pytest.raises(DatasetError, match="trajectory 0 is in two logs, a.parquet and b.parquet"):
        read_logs(folder)
    write(log_table(1).drop(columns=["t"]), folder / "b.parquet")
    with pytest.raises(DatasetError, match=r"b.parquet lacks columns \['t'\]"):
        read_logs(folder)
    write(log_table(1).assign(trajectory_id="walk-1"), folder / "b.parquet")
    with pytest.raises(DatasetError, match="trajectory_id must be integers"):
        read_logs(folder)
    write(log_table(1).assign(robot="talos"), folder / "b.parquet")
    write(log_table(0).assign(robot="biped4"), folder / "a.parquet")
    with pytest.raises(DatasetError, match=r"2 robots \['biped4', 'talos'\]"):
        read_logs(folder)
    write(log_table(0), folder / "a.parquet")
    assert read_logs(folder).robot == "talos"
    interleaved = pd.concat([log_table(4), log_table(5)]).sort_values("t", kind="stable")
    write(interleaved, tmp_path / "x.parquet")
    with pytest.raises(DatasetError, match="trajectory 4: its rows are not contiguous"):
        check_logs(read_logs(tmp_path / "x.parquet"), "realistic", T)
    bad = outcomes([0]).drop(columns=["t_fall"])
    write(bad, tmp_path / "o.csv")
    with pytest.raises(DatasetError, match=r"lacks columns \['t_fall'\]"):
        read_outcomes(tmp_path / "o.csv")
    write(outcomes([0], fell=True).assign(t_fall=np.nan), tmp_path / "o.csv")
    with pytest.raises(DatasetError, match="no finite t_fall"):
        read_outcomes(tmp_path / "o.csv")
    write(outcomes([0]).assign(fault_type="slip"), tmp_path / "o.csv")
    with pytest.raises(DatasetError, match=r"fault_type must be one of \['abrupt', 'incipient', 'intermittent'\]"):
        read_outcomes(tmp_path / "o.csv")
    write(outcomes([0, 1]).assign(onset=[2.0, np.nan]), tmp_path / "o.csv")
    with pytest.raises(DatasetError, match=r"trajectories \[1\] have no finite onset"):
        read_outcomes(tmp_path / "o.csv")


def test_columns_a_model_needs_by_its_sensing(tmp_path) -> None:
    true_state = pd.DataFrame({"trajectory_id": 0, "t": np.arange(100) / 100.0}
                              | {c: 0.0 for c in LOG_TRUE_STATE_COLUMNS})
    write(true_state, tmp_path / "true.parquet")
    logs = read_logs(tmp_path / "true.parquet")
    assert required_columns(logs, "ideal") == LOG_TRUE_STATE_COLUMNS  # contact_mode is optional
    with pytest.raises(DatasetError) as info:
        required_columns(logs, "realistic")
    message = str(info.value)
    assert f"lack columns {list(LOG_MEASURED_COLUMNS)}" in message
    assert "the logs carry the columns of sensors=ideal instead" in message
    write(log_table(0), tmp_path / "measured.parquet")
    with pytest.raises(DatasetError, match=r"trained with sensors=ideal.*carry the columns of sensors=realistic"):
        required_columns(read_logs(tmp_path / "measured.parquet"), "ideal")
    true_state.loc[20, "contact_mode"] = 5
    write(true_state.assign(contact_mode=true_state["contact_mode"].fillna(0)), tmp_path / "modes.parquet")
    with pytest.raises(DatasetError, match="trajectory 0, row 20: contact_mode is 5, not one of"):
        check_logs(read_logs(tmp_path / "modes.parquet"), "ideal", T)
    write(log_table(0).assign(meas_v_knee=0.0), tmp_path / "some_rates.parquet")
    with pytest.raises(DatasetError, match=r"have \['meas_v_knee'\] but not \['meas_v_ankle', 'meas_v_hip'\]"):
        required_columns(read_logs(tmp_path / "some_rates.parquet"), "realistic")


def test_resampling_holds_the_last_sample_and_never_reads_the_future() -> None:
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.004, 0.012, 600)) + 0.017  # an irregular ~125 Hz clock
    samples = pd.DataFrame({"trajectory_id": 0, "t": t, "x": rng.normal(size=t.size)})
    out = resample(samples, T, ["x"])
    instants = out["t"].to_numpy()
    np.testing.assert_array_equal(instants, sample_instants(t, T))
    assert instants[0] >= t[0] and instants[0] - T < t[0] and instants[-1] <= t[-1] < instants[-1] + T
    np.testing.assert_array_equal(instants, np.arange(1, instants.size + 1) * T)  # multiples of T from 0.03
    for k, tk in enumerate(instants):  # by definition: the last sample at or before the instant
        j = np.flatnonzero(t <= tk)[-1]
        assert out["x"].iat[k] == samples["x"].iat[j]
    # causality: changing every sample after an instant leaves everything up to it unchanged
    cut = instants[100]
    changed = samples.assign(x=np.where(t > cut, 1e6, samples["x"]))
    again = resample(changed, T, ["x"])
    np.testing.assert_array_equal(again["x"].to_numpy()[:101], out["x"].to_numpy()[:101])
    assert again["x"].iat[101] == 1e6


def test_a_faster_log_holding_the_same_samples_resamples_to_them() -> None:
    slow = pd.concat([log_table(0, rate=1 / T, duration=4.0), log_table(1, rate=1 / T, duration=4.0)],
                     ignore_index=True)
    slow["t"] = np.round(slow["t"] / T) * T  # the logger's instants, k * T
    fast = slow.loc[slow.index.repeat(3)].copy()  # each 33 Hz sample held for three 10 ms ticks, with jitter
    fast["t"] = fast["t"] + np.tile([0.0, 0.01, 0.02], len(slow)) + np.tile([0.0, 2e-4, -3e-4], len(slow))
    columns = list(LOG_MEASURED_COLUMNS)
    pd.testing.assert_frame_equal(resample(fast.reset_index(drop=True), T, columns), resample(slow, T, columns))
    np.testing.assert_array_equal(resample(slow, T, columns)[columns].to_numpy(), slow[columns].to_numpy())


def test_missing_joint_rates_are_the_sensors_rates_and_the_contact_mode_the_simulators(make_cfg, robot) -> None:
    """A real simulation with the Sensors block (noise on): rates recomputed from the logged encoders equal the
    block's, bit for bit; the contact mode derived from the true forces equals the simulator's."""
    cfg = make_cfg(**{"fault.magnitude": 750.0, "fault.onset": 1.0, "sim.t_final": 3.0})
    cfg.sensors = SensorsConfig(kind="realistic", seed=[1, 2, 2])
    samples = simulate(cfg, robot).samples.assign(trajectory_id=0)
    assert set(samples["contact_mode"]) >= {ContactMode.FLAT, ContactMode.TOE}  # the push lifts the heel
    log = samples_to_logs(samples, "realistic").drop(columns=list(LOG_OPTIONAL_MEASURED_COLUMNS))
    held = add_joint_rates(resample(log, T, LOG_MEASURED_COLUMNS), T, cfg.sensors.velocity_cutoff)
    measured = samples[np.isfinite(samples["meas_ankle"])]
    np.testing.assert_array_equal(held[list(MEASURED_COLUMNS)].to_numpy(), measured[list(MEASURED_COLUMNS)].to_numpy())
    assert np.abs(held["meas_v_knee"]).max() > 0.1
    derived = add_contact_modes(samples.drop(columns=["contact_mode"]))
    np.testing.assert_array_equal(derived["contact_mode"], samples["contact_mode"])


def test_samples_to_logs_is_a_log(tmp_path, make_cfg, robot) -> None:
    cfg = make_cfg(**{"sim.t_final": 1.0})
    cfg.sensors = SensorsConfig(kind="realistic")
    samples = simulate(cfg, robot).samples.assign(trajectory_id=3)
    measured = samples_to_logs(samples, "realistic", robot="biped4")
    assert list(measured.columns) == ["trajectory_id", "t", *LOG_MEASURED_COLUMNS, *LOG_OPTIONAL_MEASURED_COLUMNS,
                                      "robot"]
    assert measured["t"].iat[0] == pytest.approx(T)  # the first row carries no measurement yet
    ideal = samples_to_logs(samples, "ideal")
    assert list(ideal.columns) == ["trajectory_id", "t", *LOG_TRUE_STATE_COLUMNS, "contact_mode"]
    write(measured, tmp_path / "log.parquet")
    logs = read_logs(tmp_path / "log.parquet")
    assert logs.robot == "biped4" and check_logs(logs, "realistic", T)
    with pytest.raises(DatasetError, match="sensing must be one of"):
        samples_to_logs(samples, "perfect")
    assert list(LOG_OUTCOME_COLUMNS) == ["trajectory_id", "fault_type", "onset", "fell", "t_fall"]
