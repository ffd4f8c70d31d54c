"""The fitted chain: its batch declarations (a table at once) equal its streaming detector's and the online
FallDetector block's, sample for sample, for every kind of chain (features of the true state, dimensionless
features, features of the state estimate, raw true signals, raw measurements); and its widths are checked once,
at construction, with one clear error.

The trajectories are synthetic but in the data set schema (true state, ground forces, contact mode and the
measured columns), smooth, half of them drifting; an SVM is fitted on the chain's own windows to call the late
windows of the drifting ones faulty, so both declared and quiet trajectories are compared.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from helpers.blocks import feed_rows

from falldet.errors import ConfigError
from falldet.experiments.runs.online import chain_block
from falldet.learn.chain import ChainInputs, FittedChain, first_sample_time
from falldet.learn.config import EvalConfig
from falldet.learn.detectors import SVMDetector
from falldet.learn.features import FEATURES_MAIN
from falldet.learn.scaling import RobotScale
from falldet.learn.ttf import TimeToFallRegressor
from falldet.learn.windows import make_windows
from falldet.schema import CONTACT_FORCE_COLUMNS, MEASURED_COLUMNS, Q_NAMES, V_NAMES, ContactMode

N_WINDOW, PERIOD, T_START, N_MONITOR = 5, 0.03, 0.6, 2
Q_REF = (0.05, -0.1, 0.05)


def synthetic_samples(n_trajectories: int = 6, n: int = 90, seed: int = 0) -> pd.DataFrame:
    """Smooth trajectories in the data set schema; the odd ones drift forward (ankle, torso pitch) as they go."""
    rng = np.random.default_rng(seed)
    t = np.round(PERIOD * np.arange(1, n + 1), 12)
    frames = []
    for tid in range(n_trajectories):
        drift = 0.4 * (tid % 2) * np.clip(t - 1.2, 0.0, None) ** 2
        phase = rng.uniform(0, 2 * np.pi, size=6)
        wiggle = 0.01 * np.sin(3 * t[:, None] + phase)
        q = np.column_stack([0.001 * wiggle[:, 0], 0.0005 * wiggle[:, 1], 0.2 * wiggle[:, 2] + 0.5 * drift,
                             Q_REF[0] + wiggle[:, 3] + drift, Q_REF[1] + wiggle[:, 4], Q_REF[2] + wiggle[:, 5]])
        v = np.gradient(q, PERIOD, axis=0)
        forces = np.column_stack([5 * np.sin(2 * t), 400 - 300 * np.tanh(drift * 5), 3 * np.cos(t),
                                  350 + 300 * np.tanh(drift * 5)])
        measured = np.column_stack([q[:, 3:], v[:, 3:], q[:, 2] + q[:, 3:].sum(axis=1),
                                    v[:, 2] + v[:, 3:].sum(axis=1), forces])
        frame = pd.DataFrame(np.column_stack([q, v, forces, measured]),
                             columns=[*Q_NAMES, *V_NAMES, *CONTACT_FORCE_COLUMNS, *MEASURED_COLUMNS])
        frames.append(frame.assign(trajectory_id=tid, t=t, contact_mode=int(ContactMode.FLAT)))
    return pd.concat(frames, ignore_index=True)[["trajectory_id", "t", *frames[0].columns[:-3], "contact_mode"]]


def fitted(inputs: ChainInputs, samples: pd.DataFrame, **settings) -> FittedChain:
    """An SVM fitted on the chain's own windows: the drifting trajectories' windows after 1.8 s are faulty."""
    table = inputs.table(samples)
    windows = make_windows(table[table["t"] >= T_START], inputs.names, N_WINDOW)
    y = np.where((windows.trajectory_id % 2 == 1) & (windows.t_end > 1.8), -1, 1)
    model = SVMDetector(C=10.0).fit(windows.X, y)
    return FittedChain(inputs, model, n_window=N_WINDOW, n_monitor=N_MONITOR, period=PERIOD, t_transient=T_START,
                       **settings)


def through_block(chain: FittedChain, rows: pd.DataFrame):
    """One trajectory's rows fed to the chain's FallDetector block at their instants; the block's record."""
    block = chain_block(chain, t_start=chain.start_time())
    return feed_rows(block, rows)


CHAINS = {
    "features": {},
    "dimensionless": {"scale": RobotScale(length=0.9, mass=60.0, gravity=9.81)},
    "estimated": {"sensing": "realistic"},
    "raw true signals": {"raw": True, "names": ("foot_angle", "ankle", "v_ankle", "f_heel_z", "f_toe_z")},
    "raw measurements": {"raw": True, "sensing": "realistic", "names": MEASURED_COLUMNS},
}


@pytest.mark.parametrize("kind", list(CHAINS))
def test_batch_declarations_equal_the_stream_and_the_online_block(robot, kind) -> None:
    settings = dict(CHAINS[kind])
    names = settings.pop("names", FEATURES_MAIN)
    samples = synthetic_samples()
    chain = fitted(ChainInputs(names, robot, **settings), samples)
    ids = samples["trajectory_id"].unique()
    fed = chain.fed_samples(chain.inputs.table(samples), pd.Series(chain.start_time(), index=ids))
    declarations = chain.declarations(fed)
    assert declarations.groupby("trajectory_id")["t"].min().eq(T_START).all()  # fed from the selection's start
    n_declared = 0
    for tid, rows in samples.groupby("trajectory_id"):
        batch = declarations[declarations["trajectory_id"] == tid]
        record = through_block(chain, rows).table()
        np.testing.assert_array_equal(record["t"], batch["t"])
        np.testing.assert_allclose(record["decision"], batch["decision"], rtol=1e-10, atol=1e-12)
        np.testing.assert_array_equal(record["declared"], batch["declared"])
        stream = chain.new_stream()  # the streaming step alone, on the batch's own inputs
        streamed = [stream.update(x) for x in fed.loc[fed["trajectory_id"] == tid, list(chain.names)].to_numpy()]
        np.testing.assert_array_equal(streamed, batch["declared"])
        t_declare = batch["t_declare"].iat[0]
        assert (math.isnan(t_declare) and not batch["declared"].any()) or t_declare == batch.loc[
            batch["declared"], "t"].iat[0]
        n_declared += math.isfinite(t_declare)
    assert 0 < n_declared < len(ids), n_declared  # declared and quiet trajectories both compared


def test_the_time_to_fall_of_the_stream_is_the_regressors_offline(robot) -> None:
    samples = synthetic_samples()
    inputs = ChainInputs(FEATURES_MAIN, robot)
    chain = fitted(inputs, samples)
    windows = chain.windows(inputs.table(samples).query("t >= @T_START"))
    regressor = TimeToFallRegressor(max_iter=20).fit(windows.X, 3.0 - windows.t_end)
    chain = FittedChain(inputs, chain.model, n_window=N_WINDOW, n_monitor=N_MONITOR, period=PERIOD,
                        t_transient=T_START, ttf=regressor)
    for tid in np.unique(samples["trajectory_id"]):  # a trajectory the chain declares on, with samples before
        record = through_block(chain, samples[samples["trajectory_id"] == tid]).table()
        if record["declared"].any() and not record["declared"][N_WINDOW - 1]:
            break
    else:
        pytest.fail("no trajectory is declared after its first window")
    offline = regressor.predict(windows.for_trajectories([tid]).X)
    assert np.isnan(record["ttf"][: N_WINDOW - 1]).all()
    streamed, declared = record["ttf"][N_WINDOW - 1:], record["declared"][N_WINDOW - 1:]
    # the countdown belongs to a declaration: the regressor's own numbers once declared, NaN before
    np.testing.assert_allclose(streamed[declared], offline[declared], rtol=0, atol=1e-12)
    assert np.isnan(streamed[~declared]).all()


def test_widths_and_inputs_are_checked_once_with_one_clear_error(robot) -> None:
    samples = synthetic_samples(n_trajectories=2)
    chain = fitted(ChainInputs(FEATURES_MAIN, robot), samples)
    with pytest.raises(ConfigError, match=r"the model was fitted on 35 columns, not n_window \* features = 5 \* 3"):
        FittedChain(ChainInputs(FEATURES_MAIN[:3], robot), chain.model, n_window=N_WINDOW)
    with pytest.raises(ConfigError, match=r"fitted on 35 columns, not n_window \* features = 7 \* 7"):
        FittedChain(chain.inputs, chain.model, n_window=7)
    narrow = TimeToFallRegressor(max_iter=2).fit(np.zeros((20, 7)) + np.arange(20)[:, None], np.arange(20.0))
    with pytest.raises(ConfigError, match="time-to-fall regressor was fitted on 7 columns"):
        FittedChain(chain.inputs, chain.model, n_window=N_WINDOW, ttf=narrow)
    with pytest.raises(ConfigError, match=r"inputs \['p_com_y'\] are not among the features"):
        ChainInputs(("p_com_x", "p_com_y"), robot)
    with pytest.raises(ConfigError, match=r"inputs \['p_com_x'\] are not among the realistic signals"):
        ChainInputs(("p_com_x",), robot, sensing="realistic", raw=True)
    with pytest.raises(ConfigError, match="sensors.kind must be one of"):
        ChainInputs(FEATURES_MAIN, robot, sensing="perfect")
    with pytest.raises(ConfigError, match="n_monitor >= 1"):
        FittedChain(chain.inputs, chain.model, n_window=N_WINDOW, n_monitor=0)


def test_the_selection_starts_at_the_transient_cut_or_an_incipient_onset() -> None:
    ecfg = EvalConfig(t_transient=2.0)
    assert first_sample_time(ecfg, "incipient", 3.5) == 3.5 and first_sample_time(ecfg, "incipient", 1.0) == 2.0
    assert first_sample_time(ecfg, "abrupt", 3.5) == 2.0
    assert first_sample_time(EvalConfig(incipient_from_onset=False), "incipient", 3.5) == 2.0
