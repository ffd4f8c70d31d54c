"""The app's structured config (:class:`RunConfig`), registered with Hydra's ConfigStore.

It assembles each layer's own dataclasses (the scenario's from :mod:`falldet.sim`, the data
set's from :mod:`falldet.data`, the learning settings from :mod:`falldet.learn.config`, the
view's from :mod:`falldet.viz`, the MuJoCo source's from :mod:`falldet.mujoco.config`) and adds the
experiment-only ones (which job, ``animate``, ``tradeoff``, ``reduce``, ``detect``, ``logs``,
``transfer``).

The YAML files under conf/ pick values; these dataclasses fix the keys and types, so
a mistyped override is an error rather than a silently ignored setting. Choices are
enums (``fault.type``, ``plant.contact``, ``sim.method``, ``dataset.direction``, ``parallel.backend``,
``dataset.fault_types``): OmegaConf refuses any other value when Hydra composes the
config, naming the allowed ones, and the jobs receive the enum members.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

from falldet.checks import Checked
from falldet.data.faults import DatasetConfig
from falldet.data.variability import VariabilityConfig
from falldet.errors import ConfigError
from falldet.learn.config import (
    CapturePointConfig,
    CNNConfig,
    CopEdgeConfig,
    EdgeTimeConfig,
    EvalConfig,
    FeaturesConfig,
    MulticlassConfig,
    SVMConfig,
    ThresholdConfig,
    TTFConfig,
    WardConfig,
)
from falldet.logs.ros.topic_map import RosMapConfig, Stamps
from falldet.mujoco.config import MujocoConfig
from falldet.mujoco.humanoid.config import Humanoid3DConfig
from falldet.parallel import ParallelConfig
from falldet.sim.config import ScenarioConfig
from falldet.viz.config import VizConfig


class DetectorName(StrEnum):
    """``animate.detector``: which of a run's saved detectors to run online."""

    svm = "svm"
    ward = "ward"
    threshold = "threshold"
    cnn = "cnn"
    capture_point = "capture_point"
    edge_time = "edge_time"
    cop_edge = "cop_edge"


@dataclass
class AnimateConfig:
    """``+experiment=animate``: what to show (a data set trajectory, or the push of ``fault.*``) and which model."""

    trajectory_id: int | None = None  # a trajectory of the data set (dataset.*), re-simulated; None: fault.*
    model: str = ""  # run directory of an experiment (abrupt, incipient, both) whose models/ to use; "": none
    detector: DetectorName = DetectorName.svm
    fold: int = 1  # folds are numbered from 1 (models/<detector>_fold<k>.skops)


@dataclass
class TradeoffConfig(Checked):
    """``+experiment=tradeoff``: the FPR bounds (``eval.max_fpr`` values) to evaluate the detectors at."""

    max_fpr: list[float] = field(default_factory=lambda: [0.0, 0.01, 0.02, 0.05, 0.1])

    def check(self) -> None:
        """At least one bound, every bound a rate in [0, 1]."""
        bounds = [float(x) for x in self.max_fpr]
        if not bounds or any(not 0.0 <= b <= 1.0 for b in bounds):
            raise ConfigError(f"tradeoff.max_fpr must be a non-empty list of rates in [0, 1], got {bounds}")


@dataclass
class ReduceConfig:
    """``+experiment=reduce``: which 3D humanoid of example-robot-data to reduce, and where to write it."""

    source: str = ""  # a name of falldet.robots.reduce.humanoids.HUMANOIDS: talos, g1, icub, romeo
    output: str = ""  # directory for <source>.urdf; "": the checked-in urdf/reduced/


class FeatureScaling(StrEnum):
    """``transfer.scalings``: the features as they are, or each over its robot's scale (``features.dimensionless``)."""

    raw = "raw"
    dimensionless = "dimensionless"


class TransferMode(StrEnum):
    """``transfer.mode``: every (train, test) pair, one pool of the train robots, or each test robot held out."""

    pairs = "pairs"
    pooled = "pooled"
    hold_out = "hold_out"


@dataclass
class TransferConfig:
    """``+experiment=transfer``: detectors trained on packaged robots' data sets, each tested on the others'.

    Every pair (train, test) of distinct robots of the two lists runs; each robot is evaluated in-domain once.
    """

    #: robots of conf/robot/ whose push ranges are calibrated (conf/dataset/NAME.yaml; biped4's are the default's)
    train_robots: list[str] = field(default_factory=lambda: ["biped4"])
    test_robots: list[str] = field(default_factory=lambda: ["talos"])
    scalings: list[FeatureScaling] = field(default_factory=lambda: [FeatureScaling.raw, FeatureScaling.dimensionless])
    #: pairs: each train robot -> each test robot; pooled: the train robots' pool -> each test robot outside it;
    #: hold_out: each test robot <- the pool of the other train robots (falldet/experiments/runs/transfer_pool.py)
    mode: TransferMode = TransferMode.pairs


@dataclass
class DetectConfig:
    """``+experiment=detect``: a saved detector on logs (docs/logs.md)."""

    logs: str = ""  # a Parquet or CSV log, a ROS 2 bag (ros=NAME), or a folder of them (+ outcomes.parquet / .csv)
    model: str = ""  # run directory of a training run (abrupt, incipient, both, intermittent, all, multiclass)
    detector: str = "svm"  # one the run trained: svm, ward, threshold, cnn, capture_point, ..., multiclass-svm
    fold: int = 1  # folds are numbered from 1 (models/<detector>_fold<k>.skops)
    outcomes: str = ""  # the outcomes table; "": outcomes.parquet / .csv in the logs' folder, if any
    robot: str = ""  # the robot the logs are of (checked against the run's); "": the logs' robot column, if any
    from_onset: bool = True  # with outcomes: incipient faults from their onset, as the run's selection; false: all
    # from the transient cut, as a robot that does not know the onset
    #: what a log table's t is: publication (a data set's rows, falldet's logs) or acquisition (a robot's sensor
    #: times: the model's sensors.delay is added); bags say it in their map (ros.stamps)
    stamps: Stamps = Stamps.publication


@dataclass
class LogsConfig:
    """``+experiment=logs``: how the data set is written as logs (docs/logs.md)."""

    format: str = "parquet"  # parquet or csv
    per_trajectory: bool = True  # one file per trajectory; false: one table
    drop_rates: bool = False  # leave out the measured joint rates (detect computes them from the encoders)


class BagStorage(StrEnum):
    """``export.storage``: the rosbag2 storage the bags are written in."""

    sqlite3 = "sqlite3"
    mcap = "mcap"


@dataclass
class ExportConfig:
    """``+experiment=export``: the data set's trajectories as ROS 2 bags with the topics of ``ros=NAME``."""

    storage: BagStorage = BagStorage.mcap


@dataclass
class RunConfig(ScenarioConfig):
    """The whole app config: the scenario, data set, learning settings, and which job to run."""

    job: str = "none"  # set by +experiment=NAME
    dataset: DatasetConfig = field(default_factory=DatasetConfig)
    variability: VariabilityConfig = field(default_factory=VariabilityConfig)  # group variability=none|randomized
    features: FeaturesConfig = field(default_factory=FeaturesConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)  # the evaluation's own config, used as is
    svm: SVMConfig = field(default_factory=SVMConfig)
    ward: WardConfig = field(default_factory=WardConfig)
    threshold: ThresholdConfig = field(default_factory=ThresholdConfig)
    capture_point: CapturePointConfig = field(default_factory=CapturePointConfig)  # the model-based rules
    edge_time: EdgeTimeConfig = field(default_factory=EdgeTimeConfig)
    cop_edge: CopEdgeConfig = field(default_factory=CopEdgeConfig)
    tradeoff: TradeoffConfig = field(default_factory=TradeoffConfig)
    multiclass: MulticlassConfig = field(default_factory=MulticlassConfig)
    reduce: ReduceConfig = field(default_factory=ReduceConfig)
    #: the paper's two, the one-feature baseline and the model-based rules (docs/baselines.md); also: cnn
    detectors: list[str] = field(default_factory=lambda: ["svm", "ward", "threshold", "capture_point", "edge_time",
                                                          "cop_edge"])
    fault_types: list[str] = field(default_factory=lambda: ["abrupt", "incipient"])  # trajectories an experiment uses
    animate: AnimateConfig = field(default_factory=AnimateConfig)
    viz: VizConfig = field(default_factory=VizConfig)
    parallel: ParallelConfig = field(default_factory=ParallelConfig)  # every fan-out (falldet/parallel.py)
    detect: DetectConfig = field(default_factory=DetectConfig)  # +experiment=detect
    logs: LogsConfig = field(default_factory=LogsConfig)  # +experiment=logs
    mujoco: MujocoConfig = field(default_factory=MujocoConfig)  # +experiment=mujoco_logs|mujoco_calibrate
    humanoid3d: Humanoid3DConfig = field(default_factory=Humanoid3DConfig)  # +experiment=push3d|calibrate3d
    ttf: TTFConfig = field(default_factory=TTFConfig)  # the time-to-fall regressor (eval.ttf=true)
    cnn: CNNConfig = field(default_factory=CNNConfig)  # detectors=[..., cnn] (docs/cnn.md)
    transfer: TransferConfig = field(default_factory=TransferConfig)
    ros: RosMapConfig = field(default_factory=RosMapConfig)  # group ros=NAME: the topic map of ROS 2 bags
    export: ExportConfig = field(default_factory=ExportConfig)  # +experiment=export

    def scenario(self) -> ScenarioConfig:
        """The scenario part alone: what each trajectory is simulated with."""
        return ScenarioConfig(**{k: getattr(self, k) for k in ScenarioConfig.__dataclass_fields__})


def register_configs() -> None:
    """Register the schema with Hydra's ConfigStore (conf/config.yaml extends it)."""
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(name="falldet_schema", node=RunConfig)


__all__ = [
    "AnimateConfig",
    "BagStorage",
    "DetectConfig",
    "DetectorName",
    "ExportConfig",
    "FeatureScaling",
    "LogsConfig",
    "ReduceConfig",
    "RunConfig",
    "TradeoffConfig",
    "TransferConfig",
    "register_configs",
]
