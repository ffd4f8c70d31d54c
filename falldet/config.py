"""Structured configs (dataclasses) for every block, registered with Hydra's ConfigStore.

The YAML files under conf/ pick values; these dataclasses fix the keys and types, so
a mistyped override is an error rather than a silently ignored setting.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from falldet.data.faults import DatasetConfig
from falldet.features import FEATURES_MAIN

FAULT_TYPES = ("abrupt", "incipient", "none")
DEFAULT_DURATION = {"abrupt": 0.075, "incipient": 1.0, "none": 0.0}


@dataclass
class RobotConfig:
    urdf: str = ""  # empty: the packaged urdf/biped4.urdf


@dataclass
class PlantConfig:
    contact: str = "rigid"  # rigid | compliant
    friction: float = 0.8
    baumgarte: float = 20.0
    stiffness: float = 2.0e5
    damping: float = 5.0e2
    tangential_stiffness: float = 2.0e5
    tangential_damping: float = 5.0e2


@dataclass
class ControllerConfig:
    enabled: bool = True
    q_ref: list[float] = field(default_factory=lambda: [0.05, -0.10, 0.05])  # ankle, knee, hip (rad)
    kp: list[float] = field(default_factory=lambda: [800.0, 600.0, 400.0])
    kd: list[float] = field(default_factory=lambda: [30.0, 20.0, 12.0])
    torque_limit: list[float] = field(default_factory=lambda: [250.0, 300.0, 300.0])
    com_x_ref: float = 0.04  # m ahead of the ankle, inside the support polygon [-0.05, 0.216]
    k_com: float = 0.0
    d_com: float = 350.0  # N s/m: damps the whole-body sway
    k_foot: float = 200.0
    d_foot: float = 20.0
    gravity_compensation: bool = True


@dataclass
class FaultConfig:
    type: str = "abrupt"  # abrupt | incipient | none
    magnitude: float = 0.0  # N, signed along +x
    onset: float = 3.0  # s
    duration: float | None = None  # s; None: 0.075 (abrupt) or 1.0 (incipient)


@dataclass
class PrepushConfig:
    magnitude: float = 0.0
    onset: float = 0.0
    duration: float = 0.075


@dataclass
class MonitorConfig:
    lift_height: float = 1e-3  # m: heel/toe above this counts as a lift
    liftoff_height: float = 5e-3  # m: heel and toe both above this is a fall (foot left the ground)
    stop_on_fall: bool = True


@dataclass
class SimConfig:
    t_final: float = 10.0
    record_period: float = 0.03
    # against a 1e-9 reference: fall times within 1 ms, joint angles within 3e-3 rad (benchmarks/)
    rtol: float = 1e-4
    atol: float = 1e-5
    max_step: float = 0.05
    method: str = "dopri5"  # dopri5 | bosh3


@dataclass
class ScenarioConfig:
    """Everything that determines one trajectory."""

    robot: RobotConfig = field(default_factory=RobotConfig)
    plant: PlantConfig = field(default_factory=PlantConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    fault: FaultConfig = field(default_factory=FaultConfig)
    prepush: PrepushConfig = field(default_factory=PrepushConfig)
    monitor: MonitorConfig = field(default_factory=MonitorConfig)
    sim: SimConfig = field(default_factory=SimConfig)


@dataclass
class FeaturesConfig:
    n_window: int = 10
    names: list[str] = field(default_factory=lambda: list(FEATURES_MAIN))


@dataclass
class EvalSettings:
    """Folds, bounds and the training-lead-time search (Section III.C)."""

    n_folds: int = 5
    n_monitor: int = 1
    max_fpr: float = 0.0
    max_fnr: float = 0.0
    tlt_step: float = 0.03  # s, the sample period
    tlt_max: float = 2.0
    training_lead_time: float | None = None  # fix the TLT instead of searching
    search: str = "coarse_to_fine"  # top_down | grid | coarse_to_fine
    seed: int = 0
    train_stride: int = 2  # fit on every k-th window per training trajectory (1: all, the paper); docs/results.md
    n_jobs: int = 2  # folds evaluated in parallel (joblib processes; -1: all cores)


@dataclass
class SVMConfig:
    C: float = 10.0
    gamma: str = "scale"  # "scale", "auto" or a number as a string


@dataclass
class WardConfig:
    ridge: float = 1e-6
    max_dcor_samples: int = 3000


@dataclass
class RunConfig(ScenarioConfig):
    """The whole app config: the scenario, data set, learning settings, and which job to run."""

    job: str = "none"  # set by +experiment=NAME
    dataset: DatasetConfig = field(default_factory=DatasetConfig)
    features: FeaturesConfig = field(default_factory=FeaturesConfig)
    eval: EvalSettings = field(default_factory=EvalSettings)
    svm: SVMConfig = field(default_factory=SVMConfig)
    ward: WardConfig = field(default_factory=WardConfig)
    detectors: list[str] = field(default_factory=lambda: ["svm", "ward"])
    fault_types: list[str] = field(default_factory=lambda: ["abrupt", "incipient"])  # trajectories an experiment uses

    def scenario(self) -> ScenarioConfig:
        """The scenario part alone: what each trajectory is simulated with."""
        return ScenarioConfig(**{k: getattr(self, k) for k in ScenarioConfig.__dataclass_fields__})


def register_configs() -> None:
    """Register the schema with Hydra's ConfigStore (conf/config.yaml extends it)."""
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(name="falldet_schema", node=RunConfig)
